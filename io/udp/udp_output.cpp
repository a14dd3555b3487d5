#include "io/udp/udp_output.hpp"

#include <cerrno>
#include <cstring>
#include <sys/socket.h>
#include <unistd.h>

#include "io/udp/datagram.hpp"

namespace headtrack {

Result<std::unique_ptr<UdpPoseOutput>> UdpPoseOutput::create(const UdpOutputConfig& config) {
  std::unique_ptr<UdpPoseOutput> out(new UdpPoseOutput());
  out->events_ = config.events;
  if (config.destinations.empty()) return make_error("udp.destinations: no destination configured");
  bool any_multicast = false;
  for (size_t i = 0; i < config.destinations.size(); ++i) {
    auto ep = udp::parse_endpoint(config.destinations[i]);
    if (!ep) return make_error("udp.destinations[" + std::to_string(i) + "]: " + ep.error().message);
    any_multicast = any_multicast || ep->multicast;
    out->destinations_.push_back(*ep);
  }
  if (config.multicast_ttl < 0 || config.multicast_ttl > 255)
    return make_error("udp.multicast_ttl: " + std::to_string(config.multicast_ttl) + " out of range 0..255");

  // Non-blocking socket: a full send buffer costs a dropped datagram, never publish-thread time.
  out->fd_ = ::socket(AF_INET, SOCK_DGRAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
  if (out->fd_ < 0) return make_error(std::string("udp: socket(): ") + std::strerror(errno));
  if (any_multicast || !config.multicast_interface.empty()) {
    auto mreq = udp::multicast_interface(config.multicast_interface);
    if (!mreq) return make_error("udp.multicast_interface: " + mreq.error().message);
    if (::setsockopt(out->fd_, IPPROTO_IP, IP_MULTICAST_IF, &*mreq, sizeof *mreq) != 0)
      return make_error("udp.multicast_interface: '" + config.multicast_interface +
                        "': " + std::strerror(errno));
    const int ttl = config.multicast_ttl;
    const int loop = config.multicast_loop ? 1 : 0;
    if (::setsockopt(out->fd_, IPPROTO_IP, IP_MULTICAST_TTL, &ttl, sizeof ttl) != 0)
      return make_error(std::string("udp.multicast_ttl: ") + std::strerror(errno));
    if (::setsockopt(out->fd_, IPPROTO_IP, IP_MULTICAST_LOOP, &loop, sizeof loop) != 0)
      return make_error(std::string("udp.multicast_loop: ") + std::strerror(errno));
  }
  return out;
}

UdpPoseOutput::~UdpPoseOutput() {
  if (fd_ >= 0) ::close(fd_);
}

void UdpPoseOutput::publish(const PublishedPose& pose) {
  const auto d = udp::encode_pose(pose);
  send_to_all(d.data(), d.size());
}

void UdpPoseOutput::publish_event(const TrackerEvent& event) {
  if (!events_) return;
  const auto d = udp::encode_event(event);
  send_to_all(d.data(), d.size());
}

void UdpPoseOutput::send_to_all(const uint8_t* data, size_t size) {
  for (const auto& dest : destinations_) {
    const ssize_t n = ::sendto(fd_, data, size, MSG_DONTWAIT | MSG_NOSIGNAL,
                               reinterpret_cast<const sockaddr*>(&dest.addr), sizeof dest.addr);
    if (n == static_cast<ssize_t>(size)) {
      stats_.sent.fetch_add(1, std::memory_order_relaxed);
    } else if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK || errno == ENOBUFS)) {
      // Socket buffer or device queue full: this datagram is lost, the next one is fresh.
      stats_.dropped.fetch_add(1, std::memory_order_relaxed);
    } else {
      stats_.errors.fetch_add(1, std::memory_order_relaxed);
      stats_.note_error(dest.text + ": " + (n < 0 ? std::strerror(errno) : "short send"));
    }
  }
}

OutputCounters UdpPoseOutput::counters() const {
  return stats_.snapshot(static_cast<uint32_t>(destinations_.size()));
}

Result<std::unique_ptr<PoseOutput>> make_udp_output(const UdpOutputConfig& config) {
  auto out = UdpPoseOutput::create(config);
  if (!out) return out.error();
  return std::unique_ptr<PoseOutput>(std::move(*out));
}

}  // namespace headtrack
