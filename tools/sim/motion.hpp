// Head motion programmes: the seed 000 laser protocol (fig. 4 a-h), clinical drift, the seed 001
// robot steps and poses, and static; sampled at 1 kHz and interpolated.
#pragma once

#include <Eigen/Geometry>
#include <cstdint>
#include <string>
#include <vector>

#include "pipeline/core/result.hpp"

namespace headtrack::sim {

// One motion sample: rotation (axis * angle, rad, rig axes) about the motion's pivot and a
// translation (m, rig frame) applied after it.
struct MotionSample {
  Eigen::Vector3d rotvec = Eigen::Vector3d::Zero();
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();
};

struct MotionSegment {
  std::string label;  // e.g. "a horizontal zig-zag"
  double t0 = 0, t1 = 0;  // seconds of motion time
};

class Motion {
 public:
  // Names accepted by make_motion.
  static const std::vector<std::string>& names();

  // T_rig_head at time t (seconds from the first frame): the reference pose moved by the sample.
  Eigen::Isometry3d pose(double t) const;
  MotionSample sample(double t) const;

  const std::string& name() const { return name_; }
  double duration() const { return duration_; }  // of the programme, seconds of motion time
  const std::vector<MotionSegment>& segments() const { return segments_; }
  const Eigen::Vector3d& pivot_rig() const { return pivot_rig_; }
  double time_scale() const { return time_scale_; }
  double time_offset() const { return time_offset_; }
  bool loops() const { return loop_; }

 private:
  friend struct MotionBuilder;
  std::string name_;
  Eigen::Isometry3d T_rig_head_ref_ = Eigen::Isometry3d::Identity();
  Eigen::Vector3d pivot_rig_ = Eigen::Vector3d::Zero();
  double dt_ = 1e-3;
  double duration_ = 0;
  double time_scale_ = 1;  // motion time = time_offset + time_scale * sequence time
  double time_offset_ = 0;
  bool loop_ = false;
  std::vector<MotionSample> table_;
  std::vector<MotionSegment> segments_;
};

struct MotionOptions {
  std::string name;
  double scale = 1.0;       // amplitude factor (laser, clinical)
  double speed = 1.0;       // time factor: >1 plays the programme faster (laser)
  bool fit = false;         // time-scale the laser programme to exactly the sequence length
  double offset_s = 0;      // programme time at frame 0 (laser: start inside a segment)
  double sequence_s = 0;    // sequence duration (frames / rate)
  uint64_t seed = 0;
  Eigen::Isometry3d T_rig_head_ref = Eigen::Isometry3d::Identity();
  Eigen::Vector3d neck_pivot_head = Eigen::Vector3d(0, -0.08, -0.01);
};

Result<Motion> make_motion(const MotionOptions& options);

}  // namespace headtrack::sim
