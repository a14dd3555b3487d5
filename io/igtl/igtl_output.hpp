// OpenIGTLink v2 TRANSFORM/TDATA/STATUS server (docs/protocol.md section 4): the PoseOutput
// "igtl". publish() only enqueues; one I/O thread owns every socket (poll, non-blocking sends).
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include <boost/lockfree/spsc_queue.hpp>

#include "io/outputs/outputs_config.hpp"
#include "io/outputs/output_stats.hpp"
#include "io/outputs/published_pose.hpp"
#include "pipeline/core/result.hpp"

namespace headtrack {

class IgtlOutput final : public PoseOutput {
 public:
  struct Options {
    size_t client_buffer_bytes = 64 * 1024;  // per-client backlog (~600 TRANSFORMs)
    int64_t stall_timeout_ns = 1'000'000'000;  // backlog with no send progress this long: drop
    // Kernel send buffer per client. Small on purpose: megabytes of old poses queued in the
    // kernel are useless to a tracker client and would hide a stalled reader.
    int socket_send_buffer_bytes = 32 * 1024;
  };

  static Result<std::unique_ptr<IgtlOutput>> create(const IgtlOutputConfig& config);
  static Result<std::unique_ptr<IgtlOutput>> create(const IgtlOutputConfig& config, Options options);
  ~IgtlOutput() override;  // stops and joins the I/O thread, closes every socket
  IgtlOutput(const IgtlOutput&) = delete;
  IgtlOutput& operator=(const IgtlOutput&) = delete;

  std::string name() const override { return "igtl"; }
  void publish(const PublishedPose& pose) override;  // enqueue + eventfd write; never blocks
  OutputCounters counters() const override;

  int port() const { return port_; }  // the bound port (useful with port 0)
  uint64_t slow_clients_dropped() const { return slow_dropped_.load(std::memory_order_relaxed); }
  uint64_t clients_refused() const { return refused_.load(std::memory_order_relaxed); }

  // What the I/O thread needs of a pose, converted on the publish thread (plain data).
  struct QueuedPose {
    int64_t t_mid_exposure_realtime_ns;
    int64_t t_publish_monotonic_ns;
    uint32_t flags;
    uint8_t status;  // PoseStatus
    uint8_t frame;   // PoseFrame
    float m[3][4];   // rotation + translation [mm], row-major
  };

 private:
  struct Impl;
  IgtlOutput() = default;
  void run();

  std::unique_ptr<Impl> impl_;
  int port_ = 0;
  int listen_fd_ = -1;
  int wake_fd_ = -1;
  std::atomic<bool> stop_{false};
  boost::lockfree::spsc_queue<QueuedPose, boost::lockfree::capacity<512>> queue_;
  OutputStats stats_;
  std::atomic<uint32_t> clients_{0};
  std::atomic<uint64_t> slow_dropped_{0};
  std::atomic<uint64_t> refused_{0};
  std::thread thread_;
};

Result<std::unique_ptr<PoseOutput>> make_igtl_output(const IgtlOutputConfig& config);

}  // namespace headtrack
