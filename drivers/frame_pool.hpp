// Pre-allocated, recycled CameraFrame buffers (STYLE habit 4; libcamera/Aravis buffer pools):
// every buffer is allocated once at construction, acquire/release are lock-free and allocate
// nothing, so a sink can hand buffers to driver threads on the per-frame path.
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <vector>

#include <boost/lockfree/queue.hpp>

#include "drivers/camera_driver.hpp"
#include "pipeline/core/camera.hpp"
#include "pipeline/core/result.hpp"

namespace headtrack {

struct FramePoolCounters {
  uint64_t in_use = 0;        // buffers acquired and not yet released
  uint64_t high_water = 0;    // most buffers ever in use at once
  uint64_t exhausted = 0;     // acquire() calls that found no free buffer
  uint64_t reattached = 0;    // releases whose image had been replaced (a driver bug; repaired)
  uint64_t bad_releases = 0;  // release() of a foreign pointer or of a buffer already free
};

class FramePool {
 public:
  // frames_per_camera buffers for each rig camera, each image allocated at the camera's
  // resolution as CV_8UC1. frames_per_camera must be 1..4096.
  static Result<std::unique_ptr<FramePool>> create(const Rig& rig, int frames_per_camera);
  ~FramePool();
  FramePool(const FramePool&) = delete;
  FramePool& operator=(const FramePool&) = delete;

  // A free buffer of `camera` with its metadata reset, or nullptr when all of that camera's
  // buffers are in use (counted as exhausted) or the camera index is out of range. Lock-free,
  // callable from any thread.
  CameraFrame* acquire(int camera);
  // Returns a buffer to its camera's free list; any thread. The pixels are not touched, so a
  // consumer must not keep a cv::Mat header of the image past release. A buffer whose image was
  // replaced (data pointer or size changed) is re-attached to its original allocation and
  // counted; a pointer the pool does not own, or a double release, is ignored and counted.
  void release(CameraFrame* frame);

  // True when frame is one of this pool's buffers.
  bool owns(const CameraFrame* frame) const;
  // True when every buffer's image still points at the allocation made at construction.
  bool buffers_intact() const;

  int cameras() const { return cameras_; }
  int frames_per_camera() const { return per_camera_; }
  FramePoolCounters counters(int camera) const;
  FramePoolCounters total() const;

 private:
  FramePool() = default;
  struct CameraState {
    explicit CameraState(size_t capacity) : free(capacity) {}
    // Indices (into frames_) of this camera's free buffers. fixed_sized: the nodes are allocated
    // by the constructor, push/pop never allocate.
    boost::lockfree::queue<uint32_t, boost::lockfree::fixed_sized<true>> free;
    std::atomic<uint64_t> in_use{0};
    std::atomic<uint64_t> high_water{0};
    std::atomic<uint64_t> exhausted{0};
    std::atomic<uint64_t> reattached{0};
    std::atomic<uint64_t> bad_releases{0};
  };
  size_t index_of(const CameraFrame* frame) const;  // frames_ index, or SIZE_MAX when foreign

  int cameras_ = 0;
  int per_camera_ = 0;
  std::unique_ptr<CameraFrame[]> frames_;  // cameras_ * per_camera_, camera-major
  std::vector<cv::Mat> backing_;           // the original allocation of each frame's image
  std::unique_ptr<std::atomic<bool>[]> busy_;  // per buffer: acquired and not yet released
  std::vector<std::unique_ptr<CameraState>> state_;
  std::atomic<uint64_t> foreign_releases_{0};  // counted in total().bad_releases
};

}  // namespace headtrack
