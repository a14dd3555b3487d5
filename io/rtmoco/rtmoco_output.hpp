// RTMOCO output (docs/protocol.md section 5): a 60-byte packet per pose to the scanner and,
// when rtmoco.listen_port != 0, a receive thread for the scanner's 40-byte packets.
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>

#include "io/outputs/outputs_config.hpp"
#include "io/outputs/output_stats.hpp"
#include "io/outputs/published_pose.hpp"
#include "io/rtmoco/rtmoco_packet.hpp"
#include "io/udp/endpoint.hpp"
#include "pipeline/core/result.hpp"

namespace headtrack {

struct RtmocoScannerState {
  uint64_t packets = 0;  // valid scanner packets received
  uint64_t resets_requested = 0;
  std::optional<rtmoco::ScannerPacket> last;  // includes the last table location
};

class RtmocoOutput final : public PoseOutput {
 public:
  // `control` is borrowed for the output's lifetime; required when listen_port != 0.
  static Result<std::unique_ptr<RtmocoOutput>> create(const RtmocoOutputConfig& config,
                                                      TrackerControl* control);
  ~RtmocoOutput() override;  // stops and joins the receive thread before anything is freed
  RtmocoOutput(const RtmocoOutput&) = delete;
  RtmocoOutput& operator=(const RtmocoOutput&) = delete;

  std::string name() const override { return "rtmoco"; }
  void publish(const PublishedPose& pose) override;
  OutputCounters counters() const override;
  RtmocoScannerState scanner_state() const;
  uint16_t listen_port() const { return listen_port_; }  // the bound port (0 = not listening)

 private:
  RtmocoOutput() = default;
  void receive_loop();
  void handle_scanner_datagram(const uint8_t* data, size_t size, size_t real_size);

  rtmoco::ByteOrder order_ = rtmoco::ByteOrder::little;
  int packet_type_ = 0;
  udp::Endpoint destination_;
  TrackerControl* control_ = nullptr;
  int send_fd_ = -1;
  int recv_fd_ = -1;
  int stop_fd_ = -1;  // eventfd: wakes the receive thread for shutdown
  uint16_t listen_port_ = 0;
  int32_t previous_initial_position_ = 0;  // receive thread only
  std::thread receiver_;

  OutputStats stats_;
  mutable std::mutex mutex_;  // guards scanner_; never taken by publish()'s fast path
  RtmocoScannerState scanner_;
};

Result<std::unique_ptr<PoseOutput>> make_rtmoco_output(const RtmocoOutputConfig& config,
                                                       TrackerControl* control);

}  // namespace headtrack
