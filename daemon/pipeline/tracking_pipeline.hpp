// The staged real-time pipeline of headtrackd (issue 4 §1):
//
//   driver threads --FrameSink--> acquire (group into frame sets)
//     --ring--> detect (one coordinator + workers, cameras in parallel)
//     --ring--> match (cross-view matching, triangulation)
//     --ring--> pose (database matching, Gauss-Newton)
//     --ring--> publish (outputs, recording, statistics)
//     --ring--> map update (off the pose's critical path) --> slot back to the pool
//
// Every hand-off is a bounded SPSC ring (StageRing) of pointers to preallocated frame-set slots;
// camera images live in a FramePool allocated at start. Shutdown is two-phase (STYLE habit 6):
// stop the driver, push an end-of-stream marker through every ring, join, then free.
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "daemon/pipeline/histogram.hpp"
#include "daemon/pipeline/pipeline_config.hpp"
#include "daemon/pipeline/stage_ring.hpp"
#include "drivers/camera_driver.hpp"
#include "drivers/frame_pool.hpp"
#include "io/outputs/published_pose.hpp"
#include "io/outputs/scanner_frame.hpp"
#include "pipeline/engine/tracker.hpp"

namespace headtrack {

// The outputs in use, swapped as a whole on reload (the publish thread keeps the old set alive
// until it finished the pose in hand).
struct OutputSet {
  std::vector<std::unique_ptr<PoseOutput>> outputs;
  // Cross-calibration (Kyme 2018 §2.2.3): poses are published in the scanner frame when set.
  std::optional<ScannerCalibration> scanner;
};

// Receives what the pipeline sees, for recording. Calls come from the detect thread (frames)
// and the publish thread (poses, events) and must not block: copy and return.
class RecordingSink {
 public:
  virtual ~RecordingSink() = default;
  // frames[c] is nullptr for a camera missing from the set.
  virtual void frame_set(int64_t frame_set, const CameraFrame* const* frames, size_t cameras) = 0;
  virtual void pose(const PublishedPose& pose) = 0;
  virtual void event(const TrackerEvent& event) = 0;
};

struct StageTimings {
  TimingHistogram detect, match, pose, publish, map;
  TimingHistogram latency;  // mid-exposure -> handed to the outputs
  TimingHistogram exposure_to_detect_start;  // queueing before detection (arrival + wait)
};

struct PipelineCounters {
  std::atomic<uint64_t> frames_in{0};         // camera frames delivered by the driver
  std::atomic<uint64_t> frame_errors{0};      // unusable frames (corrupt image), treated as missing
  std::atomic<uint64_t> frames_late{0};       // frames of a frame set already closed
  std::atomic<uint64_t> sets_in{0};           // frame sets assembled
  std::atomic<uint64_t> sets_incomplete{0};   // ... with at least one camera missing
  std::atomic<uint64_t> dropped_no_slot{0};   // frames dropped: every frame-set slot was busy
  std::atomic<uint64_t> dropped_behind{0};    // frame sets skipped by latest-frame-wins
  std::atomic<uint64_t> abandoned_at_stop{0}; // frame sets stop() left undetected / unposed
  std::atomic<uint64_t> map_updates{0};
  std::atomic<uint64_t> map_skipped{0};       // map ring full: that frame's update was skipped
  std::atomic<uint64_t> poses_out{0};
  std::atomic<uint64_t> ok{0}, suspect{0}, lost{0};
  std::atomic<uint64_t> heartbeats{0};        // lost poses published because no frames came
  std::atomic<uint64_t> events_out{0};
  std::atomic<uint64_t> events_dropped{0};
};

class TrackingPipeline final : public FrameSink {
 public:
  // The tracker is borrowed for the pipeline's lifetime; its rig defines the cameras.
  TrackingPipeline(Tracker& tracker, PipelineConfig config, RealtimeConfig realtime);
  ~TrackingPipeline() override;
  TrackingPipeline(const TrackingPipeline&) = delete;
  TrackingPipeline& operator=(const TrackingPipeline&) = delete;

  // Allocates the pools, starts the stage threads, then the driver (borrowed until stop()).
  // Warnings about real-time placement are collected in warnings().
  Result<void> start(CameraDriver& driver);
  // Stops the driver, drains the stages through the end-of-stream marker, joins. Idempotent.
  // Frame sets still queued for detection, matching or pose are abandoned (counted), not
  // computed: a stop takes about one stage's work on one set, however far behind the pipeline
  // is. A replay's own end of stream (no stop()) still processes every set.
  void stop();
  // True once an end of stream (replay finished) travelled through every stage.
  bool finished() const { return finished_.load(); }
  // Waits until finished() or the timeout; true when finished.
  bool wait_finished(std::chrono::milliseconds timeout);

  void set_outputs(std::shared_ptr<OutputSet> outputs);
  std::shared_ptr<OutputSet> outputs() const;
  void set_recording_sink(std::shared_ptr<RecordingSink> sink);
  std::shared_ptr<RecordingSink> recording() const;
  // Any thread; delivered to the outputs by the publish thread (bounded; full = dropped).
  void post_event(EventType type, int64_t value, std::string text);
  void request_reference_reset(const std::string& reason);

  const PipelineCounters& counters() const { return counters_; }
  const StageTimings& timings() const { return timings_; }
  FramePoolCounters pool_counters() const;
  std::vector<std::string> warnings() const;
  // Latest published pose (copy), for status.
  PublishedPose last_pose() const;
  // Per camera: frames delivered and unusable, last error ("" = none).
  struct CameraHealth {
    uint64_t frames = 0, errors = 0;
    bool failed = false;
    std::string last_error;
  };
  std::vector<CameraHealth> camera_health() const;

  // FrameSink (driver threads).
  CameraFrame* acquire(int camera) override;
  void deliver(CameraFrame* frame) override;
  void release(CameraFrame* frame) override;
  void camera_error(int camera, const std::string& message) override;
  void camera_recovered(int camera) override;
  void end_of_stream() override;

 private:
  struct Slot {
    int64_t frame_set = -1;
    int64_t t_dataset_ns = 0;  // device / dataset timestamp of the set (earliest member)
    std::vector<CameraFrame*> frames;
    int present = 0;
    int64_t t_mid_monotonic_ns = 0, t_mid_realtime_ns = 0;
    int64_t t_complete_monotonic_ns = 0;
    std::vector<FrameFeatures> features;
    bool keypoints = true;  // detect keypoints (Tracker::detection_due), or keep the images only
    std::vector<Track> tracks;
    FrameResult result;
    MapUpdateJob job;
    bool end_of_stream = false;
  };
  static constexpr size_t kRing = 128;  // > pipeline.frame_sets_in_flight (max 64) + marker
  using Ring = StageRing<Slot*, kRing>;

  void detect_loop();
  void detect_worker(size_t index);
  void match_loop();
  void pose_loop();
  void publish_loop();
  void map_loop();

  void close_slot_locked(Slot* slot);  // completes the set's timing and pushes it to detect
  void release_frames(Slot* slot);     // camera buffers back to the pool
  void release_slot(Slot* slot);       // frames back to the pool, slot back to the free list
  bool abandon(Slot* slot);            // during stop(): releases a queued set (true) or not
  void publish_pose(Slot* slot, OutputSet* outputs);
  void publish_heartbeat(OutputSet* outputs);
  void send(const PublishedPose& pose, OutputSet* outputs);
  void drain_events(OutputSet* outputs);

  Tracker& tracker_;
  PipelineConfig config_;
  RealtimeConfig realtime_;
  size_t cameras_ = 0;
  CameraDriver* driver_ = nullptr;
  std::unique_ptr<FramePool> pool_;
  std::vector<std::unique_ptr<Slot>> slots_;
  boost::lockfree::queue<Slot*, boost::lockfree::fixed_sized<true>> free_slots_{64};
  std::atomic<int> free_slot_count_{0};
  Slot eos_;  // the end-of-stream marker

  // Acquisition: at most two frame sets open (frames of one trigger may interleave with the
  // next one's first frames on a multi-camera rig).
  std::mutex acquire_mutex_;
  Slot* open_[2] = {nullptr, nullptr};
  int64_t newest_trigger_ = -1;
  bool eos_pushed_ = false;

  Ring to_detect_, to_match_, to_pose_, to_publish_, to_map_;

  // Detect fork-join: the coordinator hands a slot to the workers, each detects its cameras.
  std::vector<std::thread> detect_workers_;
  std::mutex fork_mutex_;
  std::condition_variable fork_cv_, join_cv_;
  uint64_t fork_generation_ = 0;
  size_t fork_remaining_ = 0;
  Slot* fork_slot_ = nullptr;
  bool fork_exit_ = false;
  size_t detect_threads_ = 1;

  std::thread detect_thread_, match_thread_, pose_thread_, publish_thread_, map_thread_;
  std::atomic<bool> running_{false};
  std::atomic<bool> abandoning_{false};  // set by stop(): queued sets are released, not computed
  std::atomic<bool> finished_{false};
  std::mutex finished_mutex_;
  std::condition_variable finished_cv_;

  mutable std::mutex outputs_mutex_;  // guards the two shared_ptrs (swapped rarely)
  std::shared_ptr<OutputSet> outputs_;
  std::shared_ptr<RecordingSink> recording_;

  mutable std::mutex events_mutex_;
  std::vector<TrackerEvent> events_;  // reserved at start; bounded
  uint64_t event_sequence_ = 0;

  // Publish-thread state.
  uint64_t sequence_ = 0;
  int64_t last_frame_set_ = -1;
  bool was_tracking_ = false;
  uint32_t last_reference_id_ = 0;
  int64_t last_pose_monotonic_ns_ = 0;
  std::atomic<int64_t> last_set_monotonic_ns_{0};  // when the newest frame set was assembled

  mutable std::mutex last_pose_mutex_;
  PublishedPose last_pose_;

  mutable std::mutex health_mutex_;
  std::vector<CameraHealth> health_;

  mutable std::mutex warnings_mutex_;
  std::vector<std::string> warnings_;

  PipelineCounters counters_;
  StageTimings timings_;
};

}  // namespace headtrack
