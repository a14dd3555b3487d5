// TrackingPipeline: stage threads, frame-set assembly, publishing. See tracking_pipeline.hpp.
#include "daemon/pipeline/tracking_pipeline.hpp"

#include <time.h>

#include <algorithm>
#include <chrono>

#include "daemon/pipeline/realtime.hpp"

namespace headtrack {
namespace {

using namespace std::chrono_literals;

int64_t clock_ns(clockid_t id) {
  timespec ts{};
  clock_gettime(id, &ts);
  return int64_t(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}
int64_t now_monotonic_ns() { return clock_ns(CLOCK_MONOTONIC); }
int64_t now_realtime_ns() { return clock_ns(CLOCK_REALTIME); }

constexpr size_t kMaxQueuedEvents = 256;

}  // namespace

TrackingPipeline::TrackingPipeline(Tracker& tracker, PipelineConfig config, RealtimeConfig realtime)
    : tracker_(tracker), config_(std::move(config)), realtime_(std::move(realtime)) {
  eos_.end_of_stream = true;
  events_.reserve(kMaxQueuedEvents);
}

TrackingPipeline::~TrackingPipeline() { stop(); }

Result<void> TrackingPipeline::start(CameraDriver& driver) {
  if (running_) return make_error("pipeline already running");
  const Rig& rig = tracker_.rig();
  cameras_ = rig.cameras.size();
  if (cameras_ == 0) return make_error("pipeline: the rig has no cameras");
  if (driver.rig().cameras.size() != cameras_)
    return make_error("pipeline: driver '" + driver.name() + "' has " +
                      std::to_string(driver.rig().cameras.size()) + " cameras, the tracker " +
                      std::to_string(cameras_));
  const int in_flight = std::clamp(config_.frame_sets_in_flight, 2, 64);
  auto pool = FramePool::create(rig, std::max(config_.buffers_per_camera, in_flight + 2));
  if (!pool) return pool.error();
  pool_ = std::move(*pool);
  for (int i = 0; i < in_flight; ++i) {
    auto s = std::make_unique<Slot>();
    s->frames.assign(cameras_, nullptr);
    s->features.resize(cameras_);
    free_slots_.push(s.get());
    ++free_slot_count_;
    slots_.push_back(std::move(s));
  }
  {
    std::lock_guard lock(health_mutex_);
    health_.assign(cameras_, {});
  }
  if (auto w = lock_process_memory(realtime_); !w.empty()) {
    std::lock_guard lock(warnings_mutex_);
    warnings_.push_back("real-time: " + w + " (continuing without locked memory)");
  }

  const int threads = tracker_.config().threads;
  detect_threads_ = std::clamp<size_t>(threads > 0 ? size_t(threads) : cameras_, 1, cameras_);
  running_ = true;
  finished_ = false;
  for (size_t w = 1; w < detect_threads_; ++w) detect_workers_.emplace_back([this, w] { detect_worker(w); });
  detect_thread_ = std::thread([this] { detect_loop(); });
  match_thread_ = std::thread([this] { match_loop(); });
  pose_thread_ = std::thread([this] { pose_loop(); });
  publish_thread_ = std::thread([this] { publish_loop(); });
  map_thread_ = std::thread([this] { map_loop(); });

  driver_ = &driver;
  if (auto r = driver.start(*this); !r) {
    driver_ = nullptr;
    stop();
    return r.error();
  }
  return {};
}

void TrackingPipeline::stop() {
  if (!running_.exchange(false)) return;
  // Phase 1: no more frames, then the end-of-stream marker through every stage, which skip
  // the sets queued before it (a stopping daemon owes nobody those poses).
  abandoning_ = true;
  if (driver_) driver_->stop();
  driver_ = nullptr;
  end_of_stream();
  for (auto* t : {&detect_thread_, &match_thread_, &pose_thread_, &publish_thread_, &map_thread_})
    if (t->joinable()) t->join();
  {
    std::lock_guard lock(fork_mutex_);
    fork_exit_ = true;
  }
  fork_cv_.notify_all();
  for (auto& t : detect_workers_) t.join();
  detect_workers_.clear();
  // Phase 2 happens in the destructor: slots and the pool are freed with the object.
}

bool TrackingPipeline::wait_finished(std::chrono::milliseconds timeout) {
  std::unique_lock lock(finished_mutex_);
  return finished_cv_.wait_for(lock, timeout, [&] { return finished_.load(); });
}

void TrackingPipeline::set_outputs(std::shared_ptr<OutputSet> outputs) {
  std::lock_guard lock(outputs_mutex_);
  outputs_ = std::move(outputs);
}

std::shared_ptr<RecordingSink> TrackingPipeline::recording() const {
  std::lock_guard lock(outputs_mutex_);
  return recording_;
}

std::shared_ptr<OutputSet> TrackingPipeline::outputs() const {
  std::lock_guard lock(outputs_mutex_);
  return outputs_;
}

void TrackingPipeline::set_recording_sink(std::shared_ptr<RecordingSink> sink) {
  std::lock_guard lock(outputs_mutex_);
  recording_ = std::move(sink);
}

void TrackingPipeline::post_event(EventType type, int64_t value, std::string text) {
  TrackerEvent e;
  e.type = type;
  e.value = value;
  e.text = std::move(text);
  e.t_monotonic_ns = now_monotonic_ns();
  e.t_realtime_ns = now_realtime_ns();
  std::lock_guard lock(events_mutex_);
  if (events_.size() >= kMaxQueuedEvents) {
    ++counters_.events_dropped;
    return;
  }
  e.sequence = event_sequence_++;
  events_.push_back(std::move(e));
}

void TrackingPipeline::request_reference_reset(const std::string& reason) {
  tracker_.reset_reference();
  post_event(EventType::reference_reset, int64_t(tracker_.reference_id()) + 1, reason);
}

FramePoolCounters TrackingPipeline::pool_counters() const {
  return pool_ ? pool_->total() : FramePoolCounters{};
}

std::vector<std::string> TrackingPipeline::warnings() const {
  std::lock_guard lock(warnings_mutex_);
  return warnings_;
}

PublishedPose TrackingPipeline::last_pose() const {
  std::lock_guard lock(last_pose_mutex_);
  return last_pose_;
}

std::vector<TrackingPipeline::CameraHealth> TrackingPipeline::camera_health() const {
  std::lock_guard lock(health_mutex_);
  return health_;
}

// ---- acquisition (driver threads) ------------------------------------------------------------

CameraFrame* TrackingPipeline::acquire(int camera) {
  if (!pool_) return nullptr;
  // Back-pressure (every frame set is processed): a frame that would need a new frame set waits
  // in the driver (replay at maximum pace retries) instead of being dropped here. Three sets in
  // flight keep detect, match and pose busy; more would only queue and add latency.
  constexpr int kBackPressureDepth = 3;
  const int in_flight = static_cast<int>(slots_.size()) - free_slot_count_.load();
  if (!config_.latest_frame_wins && in_flight >= kBackPressureDepth) {
    std::lock_guard lock(acquire_mutex_);
    bool awaited = false;
    for (const Slot* s : open_)
      awaited |= s && camera >= 0 && size_t(camera) < cameras_ && !s->frames[size_t(camera)];
    if (!awaited) return nullptr;
  }
  return pool_->acquire(camera);
}

void TrackingPipeline::release(CameraFrame* frame) {
  if (pool_ && frame) pool_->release(frame);
}

void TrackingPipeline::deliver(CameraFrame* frame) {
  if (!frame) return;
  ++counters_.frames_in;
  const auto cam = static_cast<size_t>(frame->camera);
  if (cam >= cameras_) {
    release(frame);
    return;
  }
  {
    std::lock_guard lock(health_mutex_);
    ++health_[cam].frames;
    if (!frame->error.empty()) {
      ++health_[cam].errors;
      health_[cam].last_error = frame->error;
    }
  }
  if (!frame->error.empty()) {
    // An unusable image: that camera is missing from the set; the others still track.
    ++counters_.frame_errors;
    release(frame);
    return;
  }
  const auto trigger = static_cast<int64_t>(frame->trigger);
  std::lock_guard lock(acquire_mutex_);
  if (eos_pushed_) {
    release(frame);
    return;
  }
  Slot* slot = nullptr;
  for (Slot* s : open_)
    if (s && s->frame_set == trigger) slot = s;
  if (!slot) {
    if (trigger <= newest_trigger_) {  // its set was closed (or dropped) already
      ++counters_.frames_late;
      release(frame);
      return;
    }
    // A new trigger: the oldest open set will not complete any more.
    if (open_[0] && open_[1]) {
      close_slot_locked(open_[0]);
      open_[0] = open_[1];
      open_[1] = nullptr;
    }
    newest_trigger_ = trigger;
    if (!free_slots_.pop(slot)) {
      ++counters_.dropped_no_slot;
      release(frame);
      return;
    }
    --free_slot_count_;
    slot->frame_set = trigger;
    slot->t_dataset_ns = frame->t_dataset_ns;
    slot->present = 0;
    std::fill(slot->frames.begin(), slot->frames.end(), nullptr);
    (open_[0] ? open_[1] : open_[0]) = slot;
  }
  if (slot->frames[cam]) {  // duplicate frame of a camera for one trigger: keep the first
    ++counters_.frames_late;
    release(frame);
    return;
  }
  slot->frames[cam] = frame;
  slot->t_dataset_ns = std::min(slot->t_dataset_ns, frame->t_dataset_ns);
  if (++slot->present == static_cast<int>(cameras_)) {
    close_slot_locked(slot);
    for (auto*& s : open_)
      if (s == slot) s = nullptr;
    if (!open_[0] && open_[1]) std::swap(open_[0], open_[1]);
  }
}

void TrackingPipeline::close_slot_locked(Slot* slot) {
  // Mid-exposure of the set: mean over its cameras (hardware-triggered, so they agree closely).
  double mid = 0, real_offset = 0;
  int n = 0;
  for (const CameraFrame* f : slot->frames) {
    if (!f) continue;
    mid += double(f->t_exposure_start_ns) + 0.5 * double(f->exposure_ns);
    real_offset += double(f->t_arrival_realtime_ns - f->t_arrival_monotonic_ns);
    ++n;
  }
  slot->t_mid_monotonic_ns = n ? static_cast<int64_t>(mid / n) : now_monotonic_ns();
  slot->t_mid_realtime_ns = slot->t_mid_monotonic_ns + (n ? static_cast<int64_t>(real_offset / n) : 0);
  slot->t_complete_monotonic_ns = now_monotonic_ns();
  last_set_monotonic_ns_.store(slot->t_complete_monotonic_ns, std::memory_order_relaxed);
  slot->end_of_stream = false;
  ++counters_.sets_in;
  if (slot->present < static_cast<int>(cameras_)) ++counters_.sets_incomplete;
  to_detect_.push(slot);  // capacity exceeds the number of slots: never full
}

void TrackingPipeline::camera_error(int camera, const std::string& message) {
  if (camera >= 0 && static_cast<size_t>(camera) < cameras_) {
    std::lock_guard lock(health_mutex_);
    health_[size_t(camera)].failed = true;
    health_[size_t(camera)].last_error = message;
  }
  post_event(EventType::camera_error, camera, message);
}

void TrackingPipeline::camera_recovered(int camera) {
  if (camera >= 0 && static_cast<size_t>(camera) < cameras_) {
    std::lock_guard lock(health_mutex_);
    health_[size_t(camera)].failed = false;
  }
  post_event(EventType::camera_recovered, camera, {});
}

void TrackingPipeline::end_of_stream() {
  std::lock_guard lock(acquire_mutex_);
  if (eos_pushed_) return;
  for (auto*& s : open_) {
    if (s) close_slot_locked(s);
    s = nullptr;
  }
  eos_pushed_ = true;
  to_detect_.push(&eos_);
}

void TrackingPipeline::release_frames(Slot* slot) {
  for (auto*& f : slot->frames) {
    if (f) pool_->release(f);
    f = nullptr;
  }
}

void TrackingPipeline::release_slot(Slot* slot) {
  release_frames(slot);
  slot->present = 0;
  free_slots_.push(slot);
  ++free_slot_count_;
}

bool TrackingPipeline::abandon(Slot* slot) {
  if (slot->end_of_stream || !abandoning_.load()) return false;
  ++counters_.abandoned_at_stop;
  slot->job.pending = false;
  release_slot(slot);
  return true;
}

// ---- detect ----------------------------------------------------------------------------------

void TrackingPipeline::detect_worker(size_t index) {
  place_current_thread(realtime_, ThreadRole::compute, "ht-detect-w");
  uint64_t seen = 0;
  for (;;) {
    Slot* slot = nullptr;
    {
      std::unique_lock lock(fork_mutex_);
      fork_cv_.wait(lock, [&] { return fork_exit_ || fork_generation_ != seen; });
      if (fork_exit_) return;
      seen = fork_generation_;
      slot = fork_slot_;
    }
    for (size_t c = index; c < cameras_; c += detect_threads_) {
      const CameraFrame* f = slot->frames[c];
      tracker_.detect(static_cast<int>(c), f ? f->image : cv::Mat(), slot->features[c], slot->keypoints);
    }
    {
      std::lock_guard lock(fork_mutex_);
      --fork_remaining_;
    }
    join_cv_.notify_one();
  }
}

void TrackingPipeline::detect_loop() {
  if (auto w = place_current_thread(realtime_, ThreadRole::compute, "ht-detect"); !w.empty()) {
    std::lock_guard lock(warnings_mutex_);
    warnings_.push_back("real-time (detect): " + w);
  }
  for (;;) {
    Slot* slot = nullptr;
    if (!to_detect_.pop_wait(slot, 200ms)) continue;
    if (abandon(slot)) continue;
    // Latest frame wins: skip sets that queued up behind this one (but never the marker).
    Slot* next = nullptr;
    while (!slot->end_of_stream && config_.latest_frame_wins && to_detect_.try_pop(next)) {
      if (next->end_of_stream) {
        // Process this last set, then forward the marker.
        break;
      }
      ++counters_.dropped_behind;
      release_slot(slot);
      slot = next;
      next = nullptr;
    }
    if (slot->end_of_stream) {
      to_match_.push(slot);
      return;
    }
    const int64_t t0 = now_monotonic_ns();
    timings_.exposure_to_detect_start.record_ns(t0 - slot->t_mid_monotonic_ns);
    // Decided on the pose stage's latest state, a set or two behind this one; a skipped set the
    // templates cannot track is detected in the pose stage.
    slot->keypoints = tracker_.detection_due();
    if (detect_threads_ > 1) {
      {
        std::lock_guard lock(fork_mutex_);
        fork_slot_ = slot;
        fork_remaining_ = detect_threads_ - 1;
        ++fork_generation_;
      }
      fork_cv_.notify_all();
    }
    for (size_t c = 0; c < cameras_; c += detect_threads_) {
      const CameraFrame* f = slot->frames[c];
      tracker_.detect(static_cast<int>(c), f ? f->image : cv::Mat(), slot->features[c], slot->keypoints);
    }
    if (detect_threads_ > 1) {
      std::unique_lock lock(fork_mutex_);
      join_cv_.wait(lock, [&] { return fork_remaining_ == 0; });
    }
    const int64_t t1 = now_monotonic_ns();
    timings_.detect.record_ns(t1 - t0);
    slot->result = FrameResult{};
    slot->result.times.detect_ms = double(t1 - t0) * 1e-6;
    const std::shared_ptr<RecordingSink> rec = recording();
    if (rec) rec->frame_set(slot->frame_set, slot->frames.data(), cameras_);
    // The images are no longer needed: buffers go back to the driver early.
    release_frames(slot);
    to_match_.push(slot);
    if (next) {  // the marker that ended the skip loop
      to_match_.push(next);
      return;
    }
  }
}

// ---- match, pose -------------------------------------------------------------------------------

void TrackingPipeline::match_loop() {
  place_current_thread(realtime_, ThreadRole::compute, "ht-match");
  for (;;) {
    Slot* slot = nullptr;
    if (!to_match_.pop_wait(slot, 200ms)) continue;
    if (abandon(slot)) continue;
    if (!slot->end_of_stream) {
      const int64_t t0 = now_monotonic_ns();
      slot->tracks.clear();
      tracker_.match_views(slot->features, slot->tracks, slot->result);
      timings_.match.record_ns(now_monotonic_ns() - t0);
    }
    to_pose_.push(slot);
    if (slot->end_of_stream) return;
  }
}

void TrackingPipeline::pose_loop() {
  place_current_thread(realtime_, ThreadRole::compute, "ht-pose");
  int64_t processed = 0;
  for (;;) {
    Slot* slot = nullptr;
    if (!to_pose_.pop_wait(slot, 200ms)) continue;
    if (abandon(slot)) continue;
    if (config_.fault_stall_after_sets > 0 && ++processed > config_.fault_stall_after_sets) {
      // Fault injection: a stage that stops advancing (the watchdog test). Resumes at stop().
      while (running_) std::this_thread::sleep_for(20ms);
    }
    if (!slot->end_of_stream) {
      const int64_t t0 = now_monotonic_ns();
      tracker_.estimate_pose(slot->frame_set, slot->t_dataset_ns, slot->features, slot->tracks,
                             slot->result, slot->job);
      if (slot->present < static_cast<int>(cameras_)) slot->result.record.flags |= kFlagCameraMissing;
      timings_.pose.record_ns(now_monotonic_ns() - t0);
    }
    to_publish_.push(slot);
    if (slot->end_of_stream) return;
  }
}

// ---- publish -----------------------------------------------------------------------------------

void TrackingPipeline::send(const PublishedPose& pose, OutputSet* outputs) {
  if (outputs)
    for (auto& o : outputs->outputs) o->publish(pose);
  ++counters_.poses_out;
  switch (pose.status) {
    case PoseStatus::ok: ++counters_.ok; break;
    case PoseStatus::suspect: ++counters_.suspect; break;
    case PoseStatus::lost: ++counters_.lost; break;
  }
  const std::shared_ptr<RecordingSink> rec = recording();
  if (rec) rec->pose(pose);
  {
    std::lock_guard lock(last_pose_mutex_);
    last_pose_ = pose;
  }
  last_pose_monotonic_ns_ = pose.t_publish_monotonic_ns;
}

void TrackingPipeline::drain_events(OutputSet* outputs) {
  std::vector<TrackerEvent> pending;
  {
    std::lock_guard lock(events_mutex_);
    if (events_.empty()) return;
    pending.swap(events_);
    events_.reserve(kMaxQueuedEvents);
  }
  const std::shared_ptr<RecordingSink> rec = recording();
  for (const auto& e : pending) {
    if (outputs)
      for (auto& o : outputs->outputs) o->publish_event(e);
    if (rec) rec->event(e);
    ++counters_.events_out;
  }
}

void TrackingPipeline::publish_pose(Slot* slot, OutputSet* outputs) {
  const FrameResult& r = slot->result;
  PublishedPose p;
  p.sequence = sequence_++;
  p.frame_set = slot->frame_set;
  p.t_frame_set_ns = slot->t_dataset_ns;
  p.t_mid_exposure_monotonic_ns = slot->t_mid_monotonic_ns;
  p.t_mid_exposure_realtime_ns = slot->t_mid_realtime_ns;
  p.status = r.record.status;
  p.flags = r.record.flags;
  p.reference_id = tracker_.reference_id();
  p.landmarks = r.record.landmarks;
  p.inliers = r.record.inliers;
  p.rms_px = static_cast<float>(r.record.rms_px);
  if (p.status != PoseStatus::lost) {  // lost: identity, never a stale pose
    p.q = r.record.q;
    p.t_mm = r.record.t_mm;
    // Covariance: rotation in rad^2, translation converted from m^2 to mm^2.
    for (int i = 0; i < 6; ++i)
      p.covariance_diag[size_t(i)] = static_cast<float>(r.covariance(i, i) * (i < 3 ? 1.0 : 1e6));
  }
  if (outputs && outputs->scanner) to_scanner_frame(p, *outputs->scanner);
  // Tracking state changes and new references become events before the pose that shows them.
  const bool tracking = p.status != PoseStatus::lost;
  if (tracking != was_tracking_ && sequence_ > 1)
    post_event(tracking ? EventType::tracking_regained : EventType::tracking_lost, p.frame_set,
               tracking ? "" : describe_flags(p.flags));
  was_tracking_ = tracking;
  if (p.reference_id != last_reference_id_) {
    if (r.record.flags & kFlagReferenceSet)
      post_event(EventType::reference_reset, p.reference_id, "reference pose set");
    last_reference_id_ = p.reference_id;
  }
  drain_events(outputs);
  p.t_publish_monotonic_ns = now_monotonic_ns();
  p.t_publish_realtime_ns = now_realtime_ns();
  send(p, outputs);
  timings_.latency.record_ns(p.latency_ns());
  last_frame_set_ = slot->frame_set;
}

void TrackingPipeline::publish_heartbeat(OutputSet* outputs) {
  // No frame set for a while (camera gone, trigger stopped): receivers still get a pose per
  // period, marked lost, never a repeated stale pose.
  PublishedPose p;
  p.sequence = sequence_++;
  p.frame_set = -1;  // no frame set behind this pose
  p.status = PoseStatus::lost;
  p.flags = kFlagCameraMissing;
  p.reference_id = tracker_.reference_id();
  if (outputs && outputs->scanner) to_scanner_frame(p, *outputs->scanner);
  if (was_tracking_) post_event(EventType::tracking_lost, last_frame_set_, "no frames from the cameras");
  was_tracking_ = false;
  drain_events(outputs);
  p.t_publish_monotonic_ns = now_monotonic_ns();
  p.t_publish_realtime_ns = now_realtime_ns();
  p.t_mid_exposure_monotonic_ns = p.t_publish_monotonic_ns;
  p.t_mid_exposure_realtime_ns = p.t_publish_realtime_ns;
  ++counters_.heartbeats;
  send(p, outputs);
}

void TrackingPipeline::publish_loop() {
  if (auto w = place_current_thread(realtime_, ThreadRole::io, "ht-publish"); !w.empty()) {
    std::lock_guard lock(warnings_mutex_);
    warnings_.push_back("real-time (publish): " + w + " (continuing at normal priority)");
  }
  const auto heartbeat = std::chrono::microseconds(static_cast<int64_t>(config_.lost_heartbeat_ms * 1e3));
  last_pose_monotonic_ns_ = now_monotonic_ns();
  for (;;) {
    Slot* slot = nullptr;
    const bool got = to_publish_.pop_wait(slot, heartbeat);
    const std::shared_ptr<OutputSet> outputs = this->outputs();
    if (!got) {
      const bool eos_seen = [&] {
        std::lock_guard lock(acquire_mutex_);
        return eos_pushed_;
      }();
      // Only when the cameras are silent and nothing is in flight: a slow pipeline still has
      // poses coming (and a stalled one is the watchdog's business).
      const int64_t now = now_monotonic_ns();
      const int64_t quiet_since = std::max(last_pose_monotonic_ns_, last_set_monotonic_ns_.load());
      const bool idle = free_slot_count_.load() == static_cast<int>(slots_.size());
      if (!eos_seen && idle &&
          now - quiet_since >= std::chrono::duration_cast<std::chrono::nanoseconds>(heartbeat).count())
        publish_heartbeat(outputs.get());
      else
        drain_events(outputs.get());
      continue;
    }
    if (slot->end_of_stream) {
      drain_events(outputs.get());
      to_map_.push(slot);
      return;
    }
    const int64_t t0 = now_monotonic_ns();
    publish_pose(slot, outputs.get());
    timings_.publish.record_ns(now_monotonic_ns() - t0);
    if (!to_map_.push(slot)) {  // cannot happen with kRing > slots; counted if it ever does
      ++counters_.map_skipped;
      slot->job.pending = false;
      release_slot(slot);
    }
  }
}

// ---- map update ----------------------------------------------------------------------------

void TrackingPipeline::map_loop() {
  place_current_thread(realtime_, ThreadRole::compute, "ht-map");
  for (;;) {
    Slot* slot = nullptr;
    if (!to_map_.pop_wait(slot, 200ms)) continue;
    if (slot->end_of_stream) {
      {
        std::lock_guard lock(finished_mutex_);
        finished_ = true;
      }
      finished_cv_.notify_all();
      return;
    }
    if (slot->job.pending) {
      const int64_t t0 = now_monotonic_ns();
      tracker_.apply_map_update(slot->job);
      timings_.map.record_ns(now_monotonic_ns() - t0);
      ++counters_.map_updates;
    }
    // Give the buffers back to the slot so the next frame set reuses their capacity.
    if (!slot->job.features.empty()) slot->features = std::move(slot->job.features);
    if (slot->features.size() != cameras_) slot->features.resize(cameras_);
    if (!slot->job.tracks.empty()) slot->tracks = std::move(slot->job.tracks);
    release_slot(slot);
  }
}

}  // namespace headtrack
