#include "io/rtmoco/rtmoco_output.hpp"

#include <arpa/inet.h>
#include <poll.h>
#include <sys/eventfd.h>
#include <sys/socket.h>
#include <unistd.h>

#include <array>
#include <cerrno>
#include <cstring>

namespace headtrack {

Result<std::unique_ptr<RtmocoOutput>> RtmocoOutput::create(const RtmocoOutputConfig& config,
                                                           TrackerControl* control) {
  std::unique_ptr<RtmocoOutput> out(new RtmocoOutput());
  auto order = rtmoco::parse_byte_order(config.byte_order);
  if (!order) return order.error();
  out->order_ = *order;
  if (config.packet_type < 0 || config.packet_type > 3)
    return make_error("rtmoco.packet_type: " + std::to_string(config.packet_type) + " out of range 0..3");
  out->packet_type_ = config.packet_type;
  auto dest = udp::parse_endpoint(config.destination);
  if (!dest) return make_error("rtmoco.destination: " + dest.error().message);
  out->destination_ = *dest;
  if (config.listen_port < 0 || config.listen_port > 65535)
    return make_error("rtmoco.listen_port: " + std::to_string(config.listen_port) + " out of range 0..65535");
  if (config.listen_port != 0 && control == nullptr)
    return make_error("rtmoco.listen_port: set, but no tracker control to act on scanner packets");
  out->control_ = control;

  out->send_fd_ = ::socket(AF_INET, SOCK_DGRAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
  if (out->send_fd_ < 0) return make_error(std::string("rtmoco: socket(): ") + std::strerror(errno));

  if (config.listen_port != 0) {
    out->recv_fd_ = ::socket(AF_INET, SOCK_DGRAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
    if (out->recv_fd_ < 0) return make_error(std::string("rtmoco: socket(): ") + std::strerror(errno));
    sockaddr_in addr{};
    addr.sin_family = AF_INET;
    addr.sin_addr.s_addr = htonl(INADDR_ANY);
    addr.sin_port = htons(static_cast<uint16_t>(config.listen_port));
    if (::bind(out->recv_fd_, reinterpret_cast<const sockaddr*>(&addr), sizeof addr) != 0)
      return make_error("rtmoco.listen_port: bind 0.0.0.0:" + std::to_string(config.listen_port) +
                        ": " + std::strerror(errno));
    out->listen_port_ = static_cast<uint16_t>(config.listen_port);
    out->stop_fd_ = ::eventfd(0, EFD_CLOEXEC | EFD_NONBLOCK);
    if (out->stop_fd_ < 0) return make_error(std::string("rtmoco: eventfd(): ") + std::strerror(errno));
    out->receiver_ = std::thread([o = out.get()] { o->receive_loop(); });
  }
  return out;
}

RtmocoOutput::~RtmocoOutput() {
  if (receiver_.joinable()) {
    const uint64_t one = 1;
    // Cannot fail short of a bad descriptor; the thread polls stop_fd_ with no timeout.
    [[maybe_unused]] const ssize_t n = ::write(stop_fd_, &one, sizeof one);
    receiver_.join();
  }
  for (int fd : {send_fd_, recv_fd_, stop_fd_})
    if (fd >= 0) ::close(fd);
}

void RtmocoOutput::publish(const PublishedPose& pose) {
  const auto packet = rtmoco::encode_tracker_packet(
      rtmoco::make_tracker_packet(pose, packet_type_), order_);
  const ssize_t n = ::sendto(send_fd_, packet.data(), packet.size(), MSG_DONTWAIT | MSG_NOSIGNAL,
                             reinterpret_cast<const sockaddr*>(&destination_.addr), sizeof destination_.addr);
  if (n == static_cast<ssize_t>(packet.size())) {
    stats_.sent.fetch_add(1, std::memory_order_relaxed);
  } else if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK || errno == ENOBUFS)) {
    stats_.dropped.fetch_add(1, std::memory_order_relaxed);
  } else {
    stats_.errors.fetch_add(1, std::memory_order_relaxed);
    stats_.note_error(destination_.text + ": " + (n < 0 ? std::strerror(errno) : "short send"));
  }
}

void RtmocoOutput::receive_loop() {
  // One byte more than the largest valid packet would be enough to see oversize; MSG_TRUNC
  // makes recv report the real length anyway, so the buffer only needs the valid size + 1.
  std::array<uint8_t, rtmoco::kScannerPacketSize + 1> buf{};
  pollfd fds[2] = {{recv_fd_, POLLIN, 0}, {stop_fd_, POLLIN, 0}};
  for (;;) {
    const int rc = ::poll(fds, 2, -1);
    if (rc < 0) {
      if (errno == EINTR) continue;
      stats_.note_error(std::string("rtmoco: poll(): ") + std::strerror(errno));
      stats_.errors.fetch_add(1, std::memory_order_relaxed);
      return;
    }
    if (fds[1].revents != 0) return;
    if ((fds[0].revents & POLLIN) == 0) continue;
    for (;;) {  // drain everything queued before polling again
      const ssize_t n = ::recv(recv_fd_, buf.data(), buf.size(), MSG_DONTWAIT | MSG_TRUNC);
      if (n < 0) {
        if (errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR) {
          stats_.errors.fetch_add(1, std::memory_order_relaxed);
          stats_.note_error(std::string("rtmoco: recv(): ") + std::strerror(errno));
        }
        break;
      }
      const size_t real = static_cast<size_t>(n);
      handle_scanner_datagram(buf.data(), std::min(real, buf.size()), real);
    }
  }
}

void RtmocoOutput::handle_scanner_datagram(const uint8_t* data, size_t size, size_t real_size) {
  // real_size is the datagram's length as sent (MSG_TRUNC), so oversize is seen even though
  // only size bytes were copied.
  auto packet = real_size == size
                    ? rtmoco::decode_scanner_packet(std::span<const uint8_t>(data, size), order_)
                    : Result<rtmoco::ScannerPacket>(make_error(
                          "rtmoco scanner packet: " + std::to_string(real_size) + " bytes, expected 40"));
  if (!packet) {
    stats_.bad_input.fetch_add(1, std::memory_order_relaxed);
    stats_.note_error(packet.error().message);
    return;
  }
  // Edge-triggered: the scanner may repeat initial_position = 1 in every packet while the
  // operator holds the request; only the 0 -> non-zero change resets the reference once.
  const bool rising = previous_initial_position_ == 0 && packet->initial_position != 0;
  previous_initial_position_ = packet->initial_position;
  {
    std::lock_guard lock(mutex_);
    ++scanner_.packets;
    if (rising) ++scanner_.resets_requested;
    scanner_.last = *packet;
  }
  if (rising)
    control_->request_reference_reset("rtmoco: scanner set initial position (scanner frame " +
                                      std::to_string(packet->frame) + ")");
}

OutputCounters RtmocoOutput::counters() const { return stats_.snapshot(1); }

RtmocoScannerState RtmocoOutput::scanner_state() const {
  std::lock_guard lock(mutex_);
  return scanner_;
}

Result<std::unique_ptr<PoseOutput>> make_rtmoco_output(const RtmocoOutputConfig& config,
                                                       TrackerControl* control) {
  auto out = RtmocoOutput::create(config, control);
  if (!out) return out.error();
  return std::unique_ptr<PoseOutput>(std::move(*out));
}

}  // namespace headtrack
