// UDP pose source for headtrack-listen: native datagrams (docs/protocol.md sections 1-2) on a
// port, joining the multicast group when the address is one.
#include <arpa/inet.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <array>
#include <cerrno>
#include <cstring>
#include <ctime>

#include "io/udp/datagram.hpp"
#include "io/udp/endpoint.hpp"
#include "tools/listen/pose_source.hpp"

namespace headtrack {
namespace {

int64_t now_ns(clockid_t clock) {
  timespec ts{};
  clock_gettime(clock, &ts);
  return static_cast<int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

class UdpSource final : public PoseSource {
 public:
  UdpSource(int fd, std::string describe) : fd_(fd), describe_(std::move(describe)) {}
  ~UdpSource() override { ::close(fd_); }
  UdpSource(const UdpSource&) = delete;
  UdpSource& operator=(const UdpSource&) = delete;

  std::string describe() const override { return describe_; }
  SourceCounters counters() const override { return counters_; }

  Result<std::optional<ReceivedPose>> next(std::chrono::milliseconds timeout) override {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    for (;;) {
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
          deadline - std::chrono::steady_clock::now());
      pollfd pfd{fd_, POLLIN, 0};
      const int rc = ::poll(&pfd, 1, static_cast<int>(std::max<int64_t>(0, left.count())));
      if (rc < 0) {
        if (errno == EINTR) return std::optional<ReceivedPose>{};  // a signal: let the caller look
        return make_error(describe_ + ": poll(): " + std::strerror(errno));
      }
      if (rc == 0) return std::optional<ReceivedPose>{};
      // MSG_TRUNC: n is the datagram's real size, so oversized datagrams are seen as such.
      const ssize_t n = ::recv(fd_, buf_.data(), buf_.size(), MSG_DONTWAIT | MSG_TRUNC);
      if (n < 0) {
        if (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR) continue;
        return make_error(describe_ + ": recv(): " + std::strerror(errno));
      }
      ReceivedPose r;
      r.t_received_realtime_ns = now_ns(CLOCK_REALTIME);
      r.t_received_monotonic_ns = now_ns(CLOCK_MONOTONIC);
      const size_t real = static_cast<size_t>(n);
      if (real > buf_.size()) {
        bad("oversized datagram of " + std::to_string(real) + " bytes");
        continue;
      }
      const std::span<const uint8_t> bytes(buf_.data(), real);
      switch (udp::classify(bytes)) {
        case udp::DatagramKind::pose: {
          auto pose = udp::decode_pose(bytes);
          if (!pose) {
            bad(pose.error().message);
            continue;
          }
          r.pose = *pose;
          ++counters_.received;
          return std::optional<ReceivedPose>(std::move(r));
        }
        case udp::DatagramKind::event: {
          if (auto e = udp::decode_event(bytes); !e) bad(e.error().message);
          else ++counters_.events;
          continue;
        }
        case udp::DatagramKind::unknown:
          bad("datagram of " + std::to_string(real) + " bytes with unknown magic");
          continue;
      }
    }
  }

 private:
  void bad(std::string problem) {
    ++counters_.bad_input;
    counters_.last_problem = std::move(problem);
  }

  int fd_;
  std::string describe_;
  SourceCounters counters_;
  // Twice the largest datagram: anything bigger is reported oversized via MSG_TRUNC.
  std::array<uint8_t, 2 * udp::kPoseDatagramSize> buf_{};
};

}  // namespace

Result<std::unique_ptr<PoseSource>> open_udp_source(const std::string& spec) {
  auto ep = udp::parse_endpoint(spec, /*allow_port_only=*/true);
  if (!ep) return make_error("--udp: " + ep.error().message);
  const int fd = ::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  if (fd < 0) return make_error(std::string("--udp: socket(): ") + std::strerror(errno));
  const int one = 1;
  // Several listeners on one host can share a multicast group's port.
  ::setsockopt(fd, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
  const int rcvbuf = 1 << 20;  // a few thousand datagrams of slack when the terminal stalls
  ::setsockopt(fd, SOL_SOCKET, SO_RCVBUF, &rcvbuf, sizeof rcvbuf);
  if (::bind(fd, reinterpret_cast<const sockaddr*>(&ep->addr), sizeof ep->addr) != 0) {
    const std::string why = std::strerror(errno);
    ::close(fd);
    return make_error("--udp " + spec + ": bind " + udp::to_string(ep->addr) + ": " + why);
  }
  if (ep->multicast) {
    ip_mreqn m{};
    m.imr_multiaddr = ep->addr.sin_addr;
    if (::setsockopt(fd, IPPROTO_IP, IP_ADD_MEMBERSHIP, &m, sizeof m) != 0) {
      const std::string why = std::strerror(errno);
      ::close(fd);
      return make_error("--udp " + spec + ": join multicast group: " + why);
    }
  }
  sockaddr_in bound{};
  socklen_t len = sizeof bound;
  ::getsockname(fd, reinterpret_cast<sockaddr*>(&bound), &len);
  bound.sin_addr = ep->addr.sin_addr;
  return std::unique_ptr<PoseSource>(std::make_unique<UdpSource>(fd, "udp " + udp::to_string(bound)));
}

}  // namespace headtrack
