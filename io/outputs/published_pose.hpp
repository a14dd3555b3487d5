// What every scanner output consumes (docs/protocol.md): one pose as the daemon publishes it,
// and the tracker's events. Plain values, no engine types, so outputs build without OpenCV.
#pragma once

#include <Eigen/Geometry>
#include <array>
#include <cstdint>
#include <string>

#include "io/pose_csv.hpp"  // PoseStatus
#include "pipeline/core/pose_flags.hpp"

namespace headtrack {

// The frame a pose is expressed in: the tracker (rig) frame, or the scanner frame when a
// cross-calibration T_scanner_tracker is configured (Kyme 2018 §2.2.3).
enum class PoseFrame : uint8_t { tracker = 0, scanner = 1 };

struct PublishedPose {
  uint64_t sequence = 0;   // +1 per published pose from 0 at daemon start; gaps = lost datagrams
  int64_t frame_set = 0;   // id of the synchronised frame set (trigger count) it was computed from
  int64_t t_frame_set_ns = 0;  // the set's device (replay: dataset) timestamp; recordings use it
  // Mid-exposure of the frame set, on both clocks (CLOCK_REALTIME for scanners, CLOCK_MONOTONIC
  // for latency), and when the pose was handed to the outputs.
  int64_t t_mid_exposure_realtime_ns = 0;
  int64_t t_mid_exposure_monotonic_ns = 0;
  int64_t t_publish_realtime_ns = 0;
  int64_t t_publish_monotonic_ns = 0;
  PoseStatus status = PoseStatus::lost;  // lost: q/t are identity/zero, never a stale pose
  uint32_t flags = 0;                    // PoseFlag bits
  uint32_t reference_id = 0;             // changes whenever the reference pose is reset
  PoseFrame frame = PoseFrame::tracker;
  int32_t landmarks = 0;  // database landmarks matched
  int32_t inliers = 0;    // used by the final Gauss-Newton iteration
  float rms_px = 0;       // RMS reprojection error of the inliers
  // Diagonal of the pose covariance: rotation about x, y, z [rad^2], translation x, y, z [mm^2].
  std::array<float, 6> covariance_diag{};
  // Head motion since the reference: p_now = q * p_ref + t_mm (in `frame`).
  Eigen::Quaterniond q = Eigen::Quaterniond::Identity();
  Eigen::Vector3d t_mm = Eigen::Vector3d::Zero();

  int64_t latency_ns() const { return t_publish_monotonic_ns - t_mid_exposure_monotonic_ns; }
};

enum class EventType : uint16_t {
  daemon_started = 1,
  daemon_stopping = 2,
  sync_pulse = 3,         // TTL input edge; value = pulse count, text = line name
  reference_reset = 4,    // value = new reference_id
  camera_error = 5,       // value = camera index, text = what happened
  camera_recovered = 6,   // value = camera index
  tracking_lost = 7,
  tracking_regained = 8,
  recording_started = 9,  // text = folder
  recording_stopped = 10, // text = reason
};
inline const char* to_string(EventType t) {
  switch (t) {
    case EventType::daemon_started: return "daemon_started";
    case EventType::daemon_stopping: return "daemon_stopping";
    case EventType::sync_pulse: return "sync_pulse";
    case EventType::reference_reset: return "reference_reset";
    case EventType::camera_error: return "camera_error";
    case EventType::camera_recovered: return "camera_recovered";
    case EventType::tracking_lost: return "tracking_lost";
    case EventType::tracking_regained: return "tracking_regained";
    case EventType::recording_started: return "recording_started";
    case EventType::recording_stopped: return "recording_stopped";
  }
  return "unknown";
}

struct TrackerEvent {
  uint64_t sequence = 0;  // +1 per event from 0 at daemon start (its own counter)
  EventType type = EventType::daemon_started;
  int64_t t_realtime_ns = 0;
  int64_t t_monotonic_ns = 0;  // when it happened (a TTL edge: the kernel's stamp)
  int64_t value = 0;
  std::string text;  // short; outputs truncate to their field size
};

struct OutputCounters {
  uint64_t sent = 0;     // poses (and events) handed to the transport
  uint64_t dropped = 0;  // not sent because a receiver or buffer was full
  uint64_t errors = 0;   // transport errors (send failures, refused connections)
  uint64_t bad_input = 0;  // garbage/truncated/oversized datagrams or messages received and ignored
  uint32_t clients = 0;  // connected clients (TCP outputs), destinations (UDP)
  std::string last_error;
};

// One scanner output. publish() is called on the publish thread for every pose, in sequence
// order; it must never block (a slow receiver costs dropped sends, counted, not pipeline time)
// and never throw. Implementations that receive (RTMOCO scanner packets, OpenIGTLink commands)
// run their own I/O thread.
class PoseOutput {
 public:
  virtual ~PoseOutput() = default;
  virtual std::string name() const = 0;  // "udp", "shm", "igtl", "rtmoco", "pose_log"
  virtual void publish(const PublishedPose& pose) = 0;
  virtual void publish_event(const TrackerEvent& /*event*/) {}
  virtual OutputCounters counters() const = 0;
};

// Requests that outputs make of the tracker (RTMOCO "set initial position", OpenIGTLink
// commands). Implemented by the daemon; called from the output's I/O thread.
class TrackerControl {
 public:
  virtual ~TrackerControl() = default;
  virtual void request_reference_reset(const std::string& reason) = 0;
};

}  // namespace headtrack
