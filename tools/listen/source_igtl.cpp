// headtrack-listen source "igtl": receives TRANSFORM and STATUS from an OpenIGTLink server
// (docs/protocol.md section 4). Incoming sizes are checked by headtrack's own parser before any
// byte is decoded (REFERENCE.md section 3.1), so a hostile server cannot overrun us either.
#include <igtlClientSocket.h>

#include <algorithm>
#include <chrono>
#include <ctime>
#include <vector>

#include "io/igtl/igtl_wire.hpp"
#include "tools/listen/pose_source.hpp"

namespace headtrack {
namespace {

int64_t clock_ns(clockid_t id) {
  timespec ts{};
  clock_gettime(id, &ts);
  return int64_t{ts.tv_sec} * 1'000'000'000 + ts.tv_nsec;
}

class IgtlSource final : public PoseSource {
 public:
  IgtlSource(std::string spec, igtl::ClientSocket::Pointer socket) : spec_(std::move(spec)), socket_(socket) {}
  ~IgtlSource() override { socket_->CloseSocket(); }

  std::string describe() const override { return "igtl " + spec_; }
  SourceCounters counters() const override { return counters_; }

  Result<std::optional<ReceivedPose>> next(std::chrono::milliseconds timeout) override {
    const auto until = std::chrono::steady_clock::now() + timeout;
    for (;;) {
      // Decode what is already buffered before waiting for more.
      igtl_wire::Message msg;
      while (pos_ < buffer_.size()) {
        const uint8_t* p = buffer_.data() + pos_;
        const auto step = reader_.next(p, buffer_.data() + buffer_.size(), msg);
        pos_ = static_cast<size_t>(p - buffer_.data());
        if (step == igtl_wire::Reader::Step::fatal) {
          ++counters_.bad_input;
          return make_error("igtl " + spec_ + ": " + reader_.problem());
        }
        if (step == igtl_wire::Reader::Step::need_more) break;
        if (auto pose = decode(msg)) return pose;
      }
      buffer_.clear();
      pos_ = 0;
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(until - std::chrono::steady_clock::now());
      if (left.count() <= 0) return std::optional<ReceivedPose>();
      socket_->SetReceiveTimeout(static_cast<int>(std::max<int64_t>(1, left.count())));
      buffer_.resize(4096);
      const int n = socket_->Receive(buffer_.data(), static_cast<int>(buffer_.size()), 0);
      if (n <= 0) {
        buffer_.clear();
        // igtl::Socket::Receive returns -1 on timeout and 0 when the server closed.
        if (n == 0) return make_error("igtl " + spec_ + ": server closed the connection");
        continue;
      }
      buffer_.resize(static_cast<size_t>(n));
    }
  }

 private:
  std::optional<ReceivedPose> decode(const igtl_wire::Message& msg) {
    ReceivedPose r;
    r.has_sequence = false;
    r.has_publish_time = false;
    r.t_received_realtime_ns = clock_ns(CLOCK_REALTIME);
    r.t_received_monotonic_ns = clock_ns(CLOCK_MONOTONIC);
    r.pose.t_mid_exposure_realtime_ns = igtl_wire::igtl_to_realtime_ns(msg.header.timestamp);
    const std::string device = msg.header.device.data();
    r.pose.frame = device == "HeadToScanner" ? PoseFrame::scanner : PoseFrame::tracker;
    switch (msg.kind) {
      case igtl_wire::Kind::transform: {
        Eigen::Matrix3d R;
        for (int c = 0; c < 3; ++c)
          for (int row = 0; row < 3; ++row) R(row, c) = msg.matrix[static_cast<size_t>(3 * c + row)];
        r.pose.q = Eigen::Quaterniond(R).normalized();
        r.pose.t_mm = Eigen::Vector3d(msg.matrix[9], msg.matrix[10], msg.matrix[11]);
        r.pose.status = PoseStatus::ok;
        ++counters_.received;
        return r;
      }
      case igtl_wire::Kind::status:
        ++counters_.events;
        if (msg.status_code == 1) return std::nullopt;  // OK: the next TRANSFORM carries the pose
        r.pose.status = PoseStatus::lost;  // identity / zero, never the previous transform
        counters_.last_problem = "STATUS " + std::to_string(msg.status_code) + ": " + msg.status_text;
        ++counters_.received;
        return r;
      case igtl_wire::Kind::bad:
        ++counters_.bad_input;
        counters_.last_problem = msg.problem;
        return std::nullopt;
      default:
        return std::nullopt;  // TDATA, RTS_*, anything else: not a pose for us
    }
  }

  std::string spec_;
  igtl::ClientSocket::Pointer socket_;
  igtl_wire::Reader reader_;
  std::vector<uint8_t> buffer_;
  size_t pos_ = 0;
  SourceCounters counters_;
};

}  // namespace

Result<std::unique_ptr<PoseSource>> open_igtl_source(const std::string& host_port) {
  const auto colon = host_port.rfind(':');
  if (colon == std::string::npos || colon == 0) {
    return make_error("igtl source '" + host_port + "': expected HOST:PORT");
  }
  const std::string host = host_port.substr(0, colon);
  int port = 0;
  try {
    size_t used = 0;
    port = std::stoi(host_port.substr(colon + 1), &used);
    if (used != host_port.size() - colon - 1) port = -1;
  } catch (const std::exception&) {
    port = -1;
  }
  if (port < 1 || port > 65535) return make_error("igtl source '" + host_port + "': port must be 1..65535");
  auto socket = igtl::ClientSocket::New();
  if (socket->ConnectToServer(host.c_str(), port) != 0) {
    return make_error("igtl source '" + host_port + "': cannot connect");
  }
  return std::unique_ptr<PoseSource>(new IgtlSource(host_port, socket));
}

}  // namespace headtrack
