// Temporal plausibility of pose estimates: the ancestor's pose-jump gate and a motion predictor.
#include "pipeline/estimation/pose_gate.hpp"

#include <algorithm>
#include <cmath>

#include "pipeline/core/rigid.hpp"
#include "pipeline/estimation/se3.hpp"

namespace headtrack::estimation {

PoseGateResult check_pose_jump(const Eigen::Isometry3d& M_prev, const Eigen::Isometry3d& M_new,
                               double dt_s, const PoseGateOptions& options) {
  PoseGateResult out;
  const Eigen::Matrix3d dR = M_new.linear() * M_prev.linear().transpose();
  out.delta_deg = euler_xyz_deg(dR);
  out.delta_m = M_new * options.pivot_ref_rig - M_prev * options.pivot_ref_rig;
  out.jump = (out.delta_deg.cwiseAbs().array() > options.max_jump_deg.array()).any() ||
             (out.delta_m.cwiseAbs().array() > options.max_jump_m.array()).any() ||
             !M_new.matrix().allFinite();
  if (dt_s > 0) {
    out.angular_speed_deg_s = rotation_angle(dR) * 180.0 / M_PI / dt_s;
    out.linear_speed_m_s = out.delta_m.norm() / dt_s;
    out.high_velocity = out.angular_speed_deg_s > options.high_velocity_deg_s ||
                        out.linear_speed_m_s > options.high_velocity_m_s;
  }
  return out;
}

Eigen::Isometry3d predict(const Eigen::Isometry3d& M_prev_prev, double t_prev_prev,
                          const Eigen::Isometry3d& M_prev, double t_prev, double t_now,
                          const PredictorOptions& options) {
  const double dt = t_prev - t_prev_prev;
  if (!(dt > 0)) return M_prev;
  Vector6d xi = se3_log(M_prev * M_prev_prev.inverse()) / dt;
  if (!xi.allFinite()) return M_prev;
  // Caps scale the whole twist, so the direction of motion is kept.
  const Eigen::Vector3d omega = xi.head<3>();
  const Eigen::Vector3d v_pivot = xi.tail<3>() + omega.cross(options.pivot_rig);
  double scale = 1.0;
  const double w = omega.norm() * 180.0 / M_PI;
  if (w > options.max_angular_speed_deg_s) scale = std::min(scale, options.max_angular_speed_deg_s / w);
  const double s = v_pivot.norm();
  if (s > options.max_linear_speed_m_s) scale = std::min(scale, options.max_linear_speed_m_s / s);
  const double horizon = std::clamp(t_now - t_prev, -options.max_horizon_s, options.max_horizon_s);
  return se3_exp(xi * (scale * horizon)) * M_prev;
}

}  // namespace headtrack::estimation
