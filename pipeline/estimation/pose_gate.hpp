// Pose-jump gate, velocity flag and constant-velocity motion predictor on SE(3).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace headtrack::estimation {

struct PoseGateOptions {
  // Ancestor (pose_threshold): |change| > 10 deg about any axis or > 20 mm along any axis between
  // consecutive frames -> keep the previous pose and flag the frame.
  Eigen::Vector3d max_jump_deg{10, 10, 10};
  Eigen::Vector3d max_jump_m{0.020, 0.020, 0.020};
  // Point whose displacement is gated (reference pose, rig frame). The ancestor compares the
  // translations of M, i.e. the rig origin; the head centre is the better choice when known.
  Eigen::Vector3d pivot_ref_rig = Eigen::Vector3d::Zero();
  // HIGH_VELOCITY status (RTMOCO bit 4). The papers give no value; these are half the peak
  // speeds of the fast-shaking protocol (Kyme 2018 Table 2: ~200 deg/s, ~0.5 m/s).
  double high_velocity_deg_s = 100.0;
  double high_velocity_m_s = 0.25;
};

struct PoseGateResult {
  bool jump = false;           // exceeds max_jump_* on some axis: reject the new pose
  bool high_velocity = false;  // exceeds high_velocity_*; false when dt <= 0
  Eigen::Vector3d delta_deg = Eigen::Vector3d::Zero();  // x-y-z Euler angles of R_new R_prev^T
  Eigen::Vector3d delta_m = Eigen::Vector3d::Zero();    // displacement of the pivot
  double angular_speed_deg_s = 0;
  double linear_speed_m_s = 0;
};

// Gates the change from M_prev to M_new (both motions since the reference) over dt seconds.
PoseGateResult check_pose_jump(const Eigen::Isometry3d& M_prev, const Eigen::Isometry3d& M_new,
                               double dt_s, const PoseGateOptions& options = {});

struct PredictorOptions {
  double max_angular_speed_deg_s = 300.0;  // velocity caps (beyond Kyme 2018 Table 2 peaks)
  double max_linear_speed_m_s = 1.0;       //   measured at pivot_rig
  double max_horizon_s = 0.25;             // never extrapolate further than this from t_prev
  Eigen::Vector3d pivot_rig = Eigen::Vector3d::Zero();  // where the linear speed is measured
};

// Constant-velocity prediction of the motion at t_now from the last two estimates: the twist
// xi = log(M_prev M_prev_prev^-1) / (t_prev - t_prev_prev) (left, rig frame; the SE(3) log makes
// it independent of the rig origin) is capped and applied as exp((t_now - t_prev) xi) M_prev.
// Non-increasing t_prev_prev, t_prev give M_prev (no velocity information); the horizon
// t_now - t_prev is clamped to +-max_horizon_s.
Eigen::Isometry3d predict(const Eigen::Isometry3d& M_prev_prev, double t_prev_prev,
                          const Eigen::Isometry3d& M_prev, double t_prev, double t_now,
                          const PredictorOptions& options = {});

}  // namespace headtrack::estimation
