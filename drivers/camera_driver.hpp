// The camera seam (issue 4): a driver streams frames of one or more calibrated cameras into a
// FrameSink. Real drivers (Aravis GigE/USB3 Vision with hardware trigger, V4L2) and the replay
// driver implement it; the daemon's acquire stage is the sink and groups frames into sets.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "pipeline/core/camera.hpp"
#include "pipeline/core/result.hpp"

namespace headtrack {

// One image of one camera. The pixels live in a buffer owned by the sink's pool (allocated at
// start at the camera's resolution), so the per-frame path allocates nothing.
struct CameraFrame {
  int camera = 0;                 // index into the driver's Rig
  uint64_t sequence = 0;          // per-camera frame counter from the device; gaps = lost frames
  uint64_t trigger = 0;           // trigger/frame-set counter when known (replay: frame-set index)
  int64_t t_exposure_start_ns = 0;  // exposure start, mapped onto CLOCK_MONOTONIC
  int64_t exposure_ns = 0;          // exposure duration; mid-exposure = start + exposure / 2
  // The timestamp recordings and pose files use: replay = the dataset's timestamp; live
  // cameras = mid-exposure on CLOCK_REALTIME (a device clock is not comparable across cameras).
  int64_t t_dataset_ns = 0;
  int64_t t_arrival_monotonic_ns = 0;  // host CLOCK_MONOTONIC when the frame was complete
  int64_t t_arrival_realtime_ns = 0;   // host CLOCK_REALTIME at the same instant
  // 8-bit gray, the camera's resolution. Drivers write INTO this buffer (copyTo/imdecode with a
  // destination of the same size), never assign a new Mat: the pool owns the allocation.
  // Contents are undefined when `error` is set (the buffer stays attached to the frame).
  cv::Mat image;
  std::string error;  // non-empty: this frame is unusable (corrupt image, incomplete buffer)
};

// Where a driver delivers frames. Called from the driver's threads; every call must be quick
// and non-blocking (the sink drops when it is behind and counts it).
class FrameSink {
 public:
  virtual ~FrameSink() = default;
  // A free buffer for `camera` (image already allocated at the camera's size), or nullptr when
  // the pool is exhausted: the driver then drops the frame and counts it.
  virtual CameraFrame* acquire(int camera) = 0;
  // Hands a filled buffer back to the pipeline.
  virtual void deliver(CameraFrame* frame) = 0;
  // Returns an acquired buffer unused (the driver could not fill it).
  virtual void release(CameraFrame* frame) = 0;
  // A camera failed or vanished (message names the camera); frames may still come from others.
  virtual void camera_error(int camera, const std::string& message) = 0;
  virtual void camera_recovered(int camera) = 0;
  // The stream ended (replay reached its end without looping). No frame follows.
  virtual void end_of_stream() = 0;
};

struct DriverCounters {
  uint64_t frames = 0;        // delivered
  uint64_t dropped = 0;       // no buffer free, or the device reported a loss
  uint64_t errors = 0;        // unusable frames (corrupt, incomplete)
  uint64_t loops = 0;         // replay: times the dataset restarted
  uint64_t late = 0;          // replay: frames emitted more than 1 ms after their deadline
};

class CameraDriver {
 public:
  virtual ~CameraDriver() = default;
  virtual std::string name() const = 0;  // "replay /data/set", "aravis Basler-1234", ...
  // The calibrated rig of all cameras of this driver, valid after construction.
  virtual const Rig& rig() const = 0;
  // Starts streaming into sink (which outlives the driver's streaming). Errors name the camera.
  virtual Result<void> start(FrameSink& sink) = 0;
  // Stops streaming; returns when no driver thread will call the sink again. Idempotent.
  virtual void stop() = 0;
  virtual DriverCounters counters() const = 0;
};

}  // namespace headtrack
