// FramePool: one boost::lockfree fixed-size queue of free buffer indices per camera.
#include "drivers/frame_pool.hpp"

#include <cstdint>
#include <string>

namespace headtrack {
namespace {

constexpr int kMaxFramesPerCamera = 4096;  // boost's fixed-size queue indexes nodes with 16 bits

void reset_metadata(CameraFrame& f, int camera) {
  f.camera = camera;
  f.sequence = 0;
  f.trigger = 0;
  f.t_exposure_start_ns = 0;
  f.exposure_ns = 0;
  f.t_dataset_ns = 0;
  f.t_arrival_monotonic_ns = 0;
  f.t_arrival_realtime_ns = 0;
  f.error.clear();  // keeps the string's capacity: no allocation on the next error either
}

}  // namespace

Result<std::unique_ptr<FramePool>> FramePool::create(const Rig& rig, int frames_per_camera) {
  if (rig.cameras.empty()) return make_error("frame pool: the rig has no cameras");
  if (frames_per_camera < 1 || frames_per_camera > kMaxFramesPerCamera) {
    return make_error("frame pool: frames per camera must be 1.." +
                      std::to_string(kMaxFramesPerCamera) + ", got " +
                      std::to_string(frames_per_camera));
  }
  for (const CameraModel& cam : rig.cameras) {
    if (cam.width <= 0 || cam.height <= 0) {
      return make_error("frame pool: camera " + cam.name + " has no resolution (" +
                        std::to_string(cam.width) + "x" + std::to_string(cam.height) + ")");
    }
  }
  std::unique_ptr<FramePool> pool(new FramePool());
  pool->cameras_ = static_cast<int>(rig.cameras.size());
  pool->per_camera_ = frames_per_camera;
  const size_t n = rig.cameras.size() * static_cast<size_t>(frames_per_camera);
  pool->frames_ = std::make_unique<CameraFrame[]>(n);
  pool->busy_ = std::make_unique<std::atomic<bool>[]>(n);
  pool->backing_.resize(n);
  try {
    for (int c = 0; c < pool->cameras_; ++c) {
      const CameraModel& cam = rig.cameras[static_cast<size_t>(c)];
      auto state = std::make_unique<CameraState>(static_cast<size_t>(frames_per_camera));
      for (int k = 0; k < frames_per_camera; ++k) {
        const size_t i = static_cast<size_t>(c) * static_cast<size_t>(frames_per_camera) +
                         static_cast<size_t>(k);
        pool->backing_[i].create(cam.height, cam.width, CV_8UC1);
        pool->backing_[i].setTo(0);  // touch the pages now, not on the first frame
        pool->frames_[i].image = pool->backing_[i];
        pool->frames_[i].error.reserve(256);
        reset_metadata(pool->frames_[i], c);
        pool->busy_[i].store(false, std::memory_order_relaxed);
        if (!state->free.bounded_push(static_cast<uint32_t>(i))) {
          return make_error("frame pool: cannot fill the free list of camera " + cam.name);
        }
      }
      pool->state_.push_back(std::move(state));
    }
  } catch (const std::exception& e) {  // cv::Exception or bad_alloc for absurd resolutions
    return make_error(std::string("frame pool: cannot allocate buffers: ") + e.what());
  }
  return pool;
}

FramePool::~FramePool() = default;

size_t FramePool::index_of(const CameraFrame* frame) const {
  const size_t n = static_cast<size_t>(cameras_) * static_cast<size_t>(per_camera_);
  // Compare as integers: relational comparison of unrelated pointers is unspecified.
  const auto p = reinterpret_cast<uintptr_t>(frame);
  const auto lo = reinterpret_cast<uintptr_t>(frames_.get());
  const auto hi = reinterpret_cast<uintptr_t>(frames_.get() + n);
  if (p < lo || p >= hi || (p - lo) % sizeof(CameraFrame) != 0) return SIZE_MAX;
  return (p - lo) / sizeof(CameraFrame);
}

bool FramePool::owns(const CameraFrame* frame) const { return index_of(frame) != SIZE_MAX; }

CameraFrame* FramePool::acquire(int camera) {
  if (camera < 0 || camera >= cameras_) return nullptr;
  CameraState& s = *state_[static_cast<size_t>(camera)];
  uint32_t i = 0;
  if (!s.free.pop(i)) {
    s.exhausted.fetch_add(1, std::memory_order_relaxed);
    return nullptr;
  }
  busy_[i].store(true, std::memory_order_relaxed);
  const uint64_t now = s.in_use.fetch_add(1, std::memory_order_relaxed) + 1;
  uint64_t hw = s.high_water.load(std::memory_order_relaxed);
  while (now > hw && !s.high_water.compare_exchange_weak(hw, now, std::memory_order_relaxed)) {
  }
  // The queue's pop is an acquire operation on the index pushed by release(), so the previous
  // holder's writes to this frame happen-before ours.
  return &frames_[i];
}

void FramePool::release(CameraFrame* frame) {
  const size_t i = index_of(frame);
  if (i == SIZE_MAX) {
    foreign_releases_.fetch_add(1, std::memory_order_relaxed);
    return;
  }
  const int camera = static_cast<int>(i / static_cast<size_t>(per_camera_));
  CameraState& s = *state_[static_cast<size_t>(camera)];
  if (!busy_[i].exchange(false, std::memory_order_acq_rel)) {
    s.bad_releases.fetch_add(1, std::memory_order_relaxed);  // double release: ignore it
    return;
  }
  CameraFrame& f = frames_[i];
  if (f.image.data != backing_[i].data || f.image.size != backing_[i].size ||
      f.image.type() != backing_[i].type()) {
    // Someone assigned a new Mat instead of writing into the buffer. Re-attaching is a header
    // copy (no allocation); the stray allocation is freed with the last header that holds it.
    f.image = backing_[i];
    s.reattached.fetch_add(1, std::memory_order_relaxed);
  }
  reset_metadata(f, camera);
  s.in_use.fetch_sub(1, std::memory_order_relaxed);
  // Cannot fail: the queue holds at most per_camera_ indices and was made with that capacity.
  s.free.bounded_push(static_cast<uint32_t>(i));
}

bool FramePool::buffers_intact() const {
  const size_t n = static_cast<size_t>(cameras_) * static_cast<size_t>(per_camera_);
  for (size_t i = 0; i < n; ++i) {
    if (frames_[i].image.data != backing_[i].data) return false;
  }
  return true;
}

FramePoolCounters FramePool::counters(int camera) const {
  FramePoolCounters c;
  if (camera < 0 || camera >= cameras_) return c;
  const CameraState& s = *state_[static_cast<size_t>(camera)];
  c.in_use = s.in_use.load(std::memory_order_relaxed);
  c.high_water = s.high_water.load(std::memory_order_relaxed);
  c.exhausted = s.exhausted.load(std::memory_order_relaxed);
  c.reattached = s.reattached.load(std::memory_order_relaxed);
  c.bad_releases = s.bad_releases.load(std::memory_order_relaxed);
  return c;
}

FramePoolCounters FramePool::total() const {
  FramePoolCounters t;
  for (int c = 0; c < cameras_; ++c) {
    const FramePoolCounters k = counters(c);
    t.in_use += k.in_use;
    t.high_water += k.high_water;  // sum of per-camera high-water marks
    t.exhausted += k.exhausted;
    t.reattached += k.reattached;
    t.bad_releases += k.bad_releases;
  }
  t.bad_releases += foreign_releases_.load(std::memory_order_relaxed);
  return t;
}

}  // namespace headtrack
