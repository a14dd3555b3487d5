// Shared-memory pose ring writer (docs/protocol.md section 3): the PoseOutput "shm". The layout
// and the reader live in the C header io/shm/headtrack_shm.h that consumers include.
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include "io/outputs/outputs_config.hpp"
#include "io/outputs/published_pose.hpp"
#include "io/shm/headtrack_shm.h"
#include "pipeline/core/result.hpp"

namespace headtrack {

// Converts between the published pose and the fixed-width ring record.
ht_shm_pose to_shm_pose(const PublishedPose& pose);
PublishedPose from_shm_pose(const ht_shm_pose& record);

class ShmPoseOutput final : public PoseOutput {
 public:
  struct Options {
    // An existing object whose writer's heartbeat is older than this (or whose pid is gone) is
    // stale and taken over; a fresher one belongs to a live writer and is left alone.
    int64_t stale_after_ns = 2'000'000'000;
    int64_t heartbeat_period_ns = 100'000'000;  // touch() period while no pose is published
  };

  static Result<std::unique_ptr<ShmPoseOutput>> create(const ShmOutputConfig& config);
  static Result<std::unique_ptr<ShmPoseOutput>> create(const ShmOutputConfig& config, Options options);
  ~ShmPoseOutput() override;  // stops the heartbeat, marks the ring dead, unlinks the object
  ShmPoseOutput(const ShmPoseOutput&) = delete;
  ShmPoseOutput& operator=(const ShmPoseOutput&) = delete;

  std::string name() const override { return "shm"; }
  // Lock-free, allocation-free, no system call besides the vDSO clock: never blocks.
  void publish(const PublishedPose& pose) override;
  OutputCounters counters() const override;

  void touch();  // refreshes the heartbeat (the heartbeat thread calls it)
  const std::string& object_name() const { return name_; }
  bool took_over_stale_object() const { return took_over_; }
  uint32_t capacity() const { return capacity_; }

 private:
  ShmPoseOutput() = default;
  void heartbeat_loop();

  std::string name_;
  int fd_ = -1;
  void* base_ = nullptr;
  size_t size_ = 0;
  ht_shm_header* header_ = nullptr;
  ht_shm_slot* slots_ = nullptr;
  uint32_t capacity_ = 0;
  uint64_t next_index_ = 0;  // publish thread only
  bool took_over_ = false;
  Options options_;
  std::atomic<uint64_t> sent_{0};

  std::mutex stop_mutex_;
  std::condition_variable stop_cv_;
  bool stop_ = false;
  std::thread heartbeat_;
};

// The factory the output registry uses.
Result<std::unique_ptr<PoseOutput>> make_shm_output(const ShmOutputConfig& config);

}  // namespace headtrack
