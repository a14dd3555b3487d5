// Synthetic ground truth and pose records for the evaluation tests.
#pragma once

#include <Eigen/Geometry>
#include <cmath>
#include <functional>
#include <vector>

#include "io/dataset.hpp"
#include "io/pose_csv.hpp"
#include "pipeline/core/rigid.hpp"
#include "tools/eval/brain_cloud.hpp"

namespace headtrack::eval::test {

inline constexpr int64_t kT0 = 1'403'715'273'262'142'976;  // EuRoC-like epoch, ns
inline constexpr int64_t kPeriod30Hz = 33'333'333;

// A head 0.6 m in front of the rig, nodding and turning by a few degrees and moving a few mm.
inline Eigen::Isometry3d moving_head(double t_s) {
  const Eigen::Vector3d euler_deg(4.0 * std::sin(0.7 * t_s), 6.0 * std::sin(0.45 * t_s + 0.3),
                                  2.0 * std::sin(1.1 * t_s));
  const Eigen::Vector3d t_m(0.005 * std::sin(0.5 * t_s), -0.003 * std::cos(0.8 * t_s),
                            0.6 + 0.004 * std::sin(0.3 * t_s));
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = from_euler_xyz_deg(euler_deg);
  T.translation() = t_m;
  return T;
}

inline std::vector<PoseSample> make_gt(int n, int64_t period_ns,
                                       const std::function<Eigen::Isometry3d(double)>& pose,
                                       int64_t t0 = kT0) {
  std::vector<PoseSample> gt;
  for (int i = 0; i < n; ++i) {
    const int64_t t = t0 + i * period_ns;
    gt.push_back({t, pose(static_cast<double>(t - t0) * 1e-9)});
  }
  return gt;
}

inline PoseRecord make_record(int64_t frame, int64_t t_ns, const Eigen::Isometry3d& M,
                              PoseStatus status = PoseStatus::ok) {
  PoseRecord r;
  r.frame = frame;
  r.t_ns = t_ns;
  r.status = status;
  r.q = Eigen::Quaterniond(M.linear());
  r.t_mm = M.translation() * 1000.0;
  r.landmarks = 60;
  r.inliers = 55;
  r.rms_px = 0.4;
  return r;
}

// Perfect estimates: the GT motion since gt[ref], optionally perturbed per frame.
inline std::vector<PoseRecord> records_from_gt(
    const std::vector<PoseSample>& gt, size_t ref = 0,
    const std::function<Eigen::Isometry3d(size_t, const Eigen::Isometry3d&)>& perturb = {}) {
  std::vector<PoseRecord> est;
  const Eigen::Isometry3d ref_inv = gt[ref].T_rig_head.inverse();
  for (size_t i = 0; i < gt.size(); ++i) {
    Eigen::Isometry3d M = gt[i].T_rig_head * ref_inv;
    if (perturb) M = perturb(i, M);
    est.push_back(make_record(static_cast<int64_t>(i), gt[i].t_ns, M));
  }
  return est;
}

inline std::vector<Eigen::Vector3d> head_cloud() {
  return make_brain_cloud(default_head_landmarks());
}

}  // namespace headtrack::eval::test
