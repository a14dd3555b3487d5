// Rotating pose CSV log (docs/protocol.md section 7): every published pose appended in the pose
// CSV format (docs/pose-csv.md) by a writer thread behind a bounded queue.
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include <readerwriterqueue/readerwritercircularbuffer.h>

#include "io/outputs/outputs_config.hpp"
#include "io/outputs/output_stats.hpp"
#include "io/outputs/published_pose.hpp"
#include "io/pose_csv.hpp"
#include "pipeline/core/result.hpp"

namespace headtrack {

// PublishedPose -> pose CSV row: frame = frame_set, t_ns = t_frame_set_ns when set, else
// t_mid_exposure_realtime_ns (poses decoded from datagrams).
PoseRecord to_pose_record(const PublishedPose& pose);

class PoseLogOutput final : public PoseOutput {
 public:
  // Poses the publish thread may be ahead of the disk; beyond that they are dropped (counted).
  static constexpr size_t kQueueCapacity = 4096;

  // A relative config.path is taken relative to state_dir. A non-empty file already at the path
  // is rotated to .1 first, so that every file holds one run and starts with the header.
  static Result<std::unique_ptr<PoseLogOutput>> create(const PoseLogConfig& config,
                                                       const std::filesystem::path& state_dir);
  ~PoseLogOutput() override;  // writes everything queued, flushes, joins
  PoseLogOutput(const PoseLogOutput&) = delete;
  PoseLogOutput& operator=(const PoseLogOutput&) = delete;

  std::string name() const override { return "pose_log"; }
  void publish(const PublishedPose& pose) override;  // single producer: the publish thread
  OutputCounters counters() const override;          // sent = rows written
  const std::filesystem::path& path() const { return path_; }

 private:
  struct Item {
    PoseRecord record;
    bool end = false;  // end-of-stream marker from the destructor
  };

  explicit PoseLogOutput(const PoseLogConfig& config, std::filesystem::path path);
  Result<void> open_fresh();
  Result<void> rotate();
  void writer_loop();

  std::filesystem::path path_;
  uint64_t max_bytes_;
  std::chrono::nanoseconds max_age_;
  int max_files_;

  // Writer thread only, after create():
  std::ofstream out_;
  uint64_t bytes_ = 0;
  std::chrono::steady_clock::time_point opened_at_;

  moodycamel::BlockingReaderWriterCircularBuffer<Item> queue_{kQueueCapacity};
  std::thread writer_;
  OutputStats stats_;  // sent = rows written
};

Result<std::unique_ptr<PoseOutput>> make_pose_log_output(const PoseLogConfig& config,
                                                         const std::filesystem::path& state_dir);

}  // namespace headtrack
