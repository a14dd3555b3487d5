// The replay driver (STYLE habit 11, Monado's euroc player): plays an ASL/EuRoC dataset through
// the CameraDriver seam as a triggered camera rig would, paced by the dataset's timestamps.
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "config/config_schema.hpp"
#include "drivers/camera_driver.hpp"
#include "io/dataset.hpp"

namespace headtrack {

struct ReplayConfig {
  std::string dataset;      // folder with camN/ (or mav0/camN/)
  double speed = 1.0;       // 1 = real time, 4 = four times faster; 0 = as fast as the sink takes
  bool loop = false;        // restart at start_s after the last frame set
  double start_s = 0;       // offset into the dataset from its first frame set, seconds
  double exposure_us = 2000;  // reported exposure duration
  double readout_us = 1000;   // exposure end -> frame complete on the host (sensor readout + link)
  int read_ahead = 8;         // frame sets decoded ahead of emission

  void register_into(ConfigSchema& schema);
};

// Emission time minus deadline, over the most recent frame sets (real-time mode only).
struct PacingStats {
  uint64_t samples = 0;
  int64_t p50_ns = 0;
  int64_t p99_ns = 0;
  int64_t max_ns = 0;
};

class ReplayDriver : public CameraDriver {
 public:
  // Loads the dataset (errors name the folder or file) and checks the configuration.
  static Result<std::unique_ptr<ReplayDriver>> open(const ReplayConfig& config);
  ~ReplayDriver() override;
  ReplayDriver(const ReplayDriver&) = delete;
  ReplayDriver& operator=(const ReplayDriver&) = delete;

  std::string name() const override;
  const Rig& rig() const override { return rig_; }
  // Starts the decode and emission threads. Playback starts over at start_s on every start().
  Result<void> start(FrameSink& sink) override;
  void stop() override;
  DriverCounters counters() const override;

  PacingStats pacing() const;
  const Dataset& dataset() const { return dataset_; }
  // Index of the first frame set played (from start_s), and the number of sets per pass.
  size_t first_set() const { return first_set_; }
  // True once end_of_stream() has been sent.
  bool finished() const { return finished_.load(std::memory_order_acquire); }

 private:
  struct Slot;  // one decoded frame set
  ReplayDriver() = default;
  void decode_loop();
  void emit_loop(FrameSink* sink);
  void decode_set(Slot& slot, size_t set_index, uint64_t loop);
  bool sleep_until(int64_t deadline_ns) const;  // false when stopped meanwhile
  void record_lateness(int64_t late_ns);

  ReplayConfig config_;
  Dataset dataset_;
  Rig rig_;
  size_t first_set_ = 0;
  int64_t loop_span_ns_ = 0;  // dataset time added per loop: played span + one frame period

  // Read-ahead ring between the decode thread and the emission thread, guarded by mutex_.
  std::vector<std::unique_ptr<Slot>> slots_;
  std::mutex mutex_;
  std::condition_variable slot_filled_, slot_freed_;
  uint64_t produced_ = 0, consumed_ = 0;  // sets handed over / taken back, guarded by mutex_
  std::vector<unsigned char> file_bytes_;  // decode thread's read buffer, reused

  std::atomic<bool> stop_{false};
  std::atomic<bool> running_{false};
  std::atomic<bool> finished_{false};
  std::thread decoder_, emitter_;

  std::atomic<uint64_t> frames_{0}, dropped_{0}, errors_{0}, loops_{0}, late_{0};
  static constexpr size_t kLatenessSamples = 4096;
  std::unique_ptr<std::atomic<int64_t>[]> lateness_;  // ring of the last kLatenessSamples
  std::atomic<uint64_t> lateness_count_{0};
};

}  // namespace headtrack
