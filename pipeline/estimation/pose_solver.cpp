// Gauss-Newton pose solve (Kyme 2018 §2.1.3) with statistical-then-absolute rejection (§2.1.4).
#include "pipeline/estimation/pose_solver.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>

#include "pipeline/estimation/robust.hpp"

namespace headtrack::estimation {

const char* to_string(PoseStatus status) {
  switch (status) {
    case PoseStatus::ok: return "ok";
    case PoseStatus::invalid_input: return "invalid_input";
    case PoseStatus::too_few_correspondences: return "too_few_correspondences";
    case PoseStatus::too_few_inliers: return "too_few_inliers";
    case PoseStatus::singular: return "singular";
    case PoseStatus::diverged: return "diverged";
  }
  return "unknown";
}

namespace {

// Residual norm given to points behind a camera: finite, so the median/MAD stay defined, and far
// beyond any threshold.
constexpr double kBehindPx = 1e6;
constexpr double kMinDepth = 1e-9;

// The two Jacobian rows of the pixel residual w.r.t. the left perturbation about the pivot c:
// Y(delta) = exp(omega) (Y - c) + c + v  =>  dY/d[omega v] = [-(Y - c)^, I]; P = R_cam_rig Y + t
// is the camera-frame point (z > 0) and q = Y - c. Written out in scalars: the hot loop.
inline void jacobian_rows(const PinholeCamera& cam, const Eigen::Vector3d& P,
                          const Eigen::Vector3d& q, double j0[6], double j1[6]) {
  const Eigen::Matrix3d& R = cam.R_cam_rig;
  const double iz = 1.0 / P.z();
  const double x = P.x() * iz, y = P.y() * iz;
  // d(pixel)/dY = d(pixel)/dP * R: row 0 = fx/z (R0 - x R2), row 1 = fy/z (R1 - y R2).
  const double sx = cam.fx * iz, sy = cam.fy * iz;
  const double a0 = sx * (R(0, 0) - x * R(2, 0)), a1 = sx * (R(0, 1) - x * R(2, 1)),
               a2 = sx * (R(0, 2) - x * R(2, 2));
  const double b0 = sy * (R(1, 0) - y * R(2, 0)), b1 = sy * (R(1, 1) - y * R(2, 1)),
               b2 = sy * (R(1, 2) - y * R(2, 2));
  const double q0 = q.x(), q1 = q.y(), q2 = q.z();
  // Row a times -[q]x equals (q x a)^T.
  j0[0] = q1 * a2 - q2 * a1;
  j0[1] = q2 * a0 - q0 * a2;
  j0[2] = q0 * a1 - q1 * a0;
  j0[3] = a0;
  j0[4] = a1;
  j0[5] = a2;
  j1[0] = q1 * b2 - q2 * b1;
  j1[1] = q2 * b0 - q0 * b2;
  j1[2] = q0 * b1 - q1 * b0;
  j1[3] = b0;
  j1[4] = b1;
  j1[5] = b2;
}

// Upper triangle of J^T W J and J^T W r, accumulated without temporaries.
struct NormalEquations {
  double h[21] = {};
  double g[6] = {};

  void add(const double j0[6], const double j1[6], const double r[2], double w) {
    int k = 0;
    for (int a = 0; a < 6; ++a) {
      const double wa0 = w * j0[a], wa1 = w * j1[a];
      for (int b = a; b < 6; ++b) h[k++] += wa0 * j0[b] + wa1 * j1[b];
      g[a] += wa0 * r[0] + wa1 * r[1];
    }
  }
  Matrix6d H() const {
    Matrix6d m;
    int k = 0;
    for (int a = 0; a < 6; ++a)
      for (int b = a; b < 6; ++b) m(a, b) = m(b, a) = h[k++];
    return m;
  }
  Vector6d gradient() const { return Eigen::Map<const Vector6d>(g); }
};

inline double robust_weight(RobustLoss loss, double k, double r) {
  switch (loss) {
    case RobustLoss::none: return 1.0;
    case RobustLoss::huber: return huber_weight(r, k);
    case RobustLoss::cauchy: return 1.0 / (1.0 + (r / k) * (r / k));
  }
  return 1.0;
}

// Applies C exp(delta) C^-1 on the left of M (C = translation to pivot c).
inline Eigen::Isometry3d apply_left(const Vector6d& delta, const Eigen::Vector3d& c,
                                    const Eigen::Isometry3d& M) {
  const Eigen::Matrix3d Rd = so3_exp(delta.head<3>());
  Eigen::Isometry3d out = Eigen::Isometry3d::Identity();
  out.linear() = Rd * M.linear();
  out.translation() = Rd * (M.translation() - c) + c + delta.tail<3>();
  return out;
}

struct Classifier {
  const PoseSolverOptions& opt;
  PoseWorkspace& ws;
  std::span<const Correspondence> corr;
  std::size_t num_cameras;

  // Classifies every correspondence from ws.norms into ws.mask (candidates only) and returns the
  // inlier count. absolute: Kyme 2018 §2.1.4 "late iterations ... 2-pixel threshold";
  // otherwise the modified z-score of the residual norms ("early iterations ... statistically").
  int classify(bool absolute) {
    const std::size_t n = corr.size();
    const bool relative = !absolute || opt.relative_test_in_absolute_stage;
    if (relative && opt.per_camera_statistics) {
      for (std::size_t cam = 0; cam < num_cameras; ++cam) {
        std::size_t k = 0;
        for (std::size_t i = 0; i < n; ++i)
          if (ws.candidate[i] && static_cast<std::size_t>(corr[i].camera) == cam)
            ws.scratch_a[k++] = ws.norms[i];
        const MadStatistics s = mad_statistics(std::span<const double>(ws.scratch_a.data(), k),
                                               ws.scratch_b);
        ws.camera_median[cam] = s.median;
        ws.camera_scale[cam] = s.scale;
      }
    } else if (relative) {
      std::size_t k = 0;
      for (std::size_t i = 0; i < n; ++i)
        if (ws.candidate[i]) ws.scratch_a[k++] = ws.norms[i];
      const MadStatistics s =
          mad_statistics(std::span<const double>(ws.scratch_a.data(), k), ws.scratch_b);
      std::fill(ws.camera_median.begin(), ws.camera_median.end(), s.median);
      std::fill(ws.camera_scale.begin(), ws.camera_scale.end(), s.scale);
    }
    int count = 0;
    for (std::size_t i = 0; i < n; ++i) {
      const double r = ws.norms[i];
      bool outlier = r >= kBehindPx;
      if (absolute) outlier = outlier || r > opt.absolute_threshold_px;
      if (relative) {
        const auto cam = static_cast<std::size_t>(corr[i].camera);
        const MadStatistics s{ws.camera_median[cam], ws.camera_scale[cam]};
        outlier = outlier || (r > opt.relative_floor_px && s.z(r) > opt.z_threshold);
      }
      ws.mask[i] = ws.candidate[i] && !outlier ? 1 : 0;
      count += ws.mask[i];
    }
    return count;
  }
};

}  // namespace

double reprojection_error_px(const PinholeCamera& camera, const Correspondence& c,
                             const Eigen::Isometry3d& M) {
  const Eigen::Vector3d P = camera.to_cam(M * c.X_ref_rig);
  if (P.z() <= kMinDepth) return std::numeric_limits<double>::infinity();
  return (camera.project(P) - c.ideal_px).norm();
}

void solve_pose(std::span<const PinholeCamera> cameras, std::span<const Correspondence> corr,
                const Eigen::Isometry3d& M_init, const PoseSolverOptions& opt,
                PoseWorkspace& ws, PoseSolution& out) {
  const std::size_t n = corr.size();
  out.status = PoseStatus::invalid_input;
  out.M = M_init;
  out.inliers.assign(n, 0);
  out.num_inliers = 0;
  out.rms_px = out.sigma2_px2 = out.condition_number = 0;
  out.covariance.setZero();
  out.pivot_rig.setZero();
  out.ill_conditioned = out.insufficient_points = out.converged = false;
  out.iterations = 0;

  Eigen::Vector3d centroid_ref = Eigen::Vector3d::Zero();
  for (const auto& c : corr) {
    if (c.camera < 0 || static_cast<std::size_t>(c.camera) >= cameras.size() ||
        !c.ideal_px.allFinite() || !c.X_ref_rig.allFinite() || !(c.weight > 0) ||
        !std::isfinite(c.weight))
      return;
    centroid_ref += c.X_ref_rig;
  }
  if (!M_init.matrix().allFinite()) return;
  if (n < static_cast<std::size_t>(kMinPoseInliers)) {
    out.status = PoseStatus::too_few_correspondences;
    return;
  }
  centroid_ref /= static_cast<double>(n);

  ws.P_cam.resize(n);
  ws.residual.resize(n);
  ws.norms.resize(n);
  ws.scratch_a.resize(n);
  ws.scratch_b.resize(n);
  ws.mask.assign(n, 1);
  ws.candidate.assign(n, 1);
  ws.camera_median.assign(cameras.size(), 0.0);
  ws.camera_scale.assign(cameras.size(), 0.0);
  ws.R_cam_ref.resize(cameras.size());
  ws.t_cam_ref.resize(cameras.size());
  Classifier classifier{opt, ws, corr, cameras.size()};

  // Camera-frame points, residuals and their norms for ALL correspondences at motion M; the
  // camera and motion transforms are composed once per camera, not per point.
  const auto evaluate = [&](const Eigen::Isometry3d& M) {
    for (std::size_t k = 0; k < cameras.size(); ++k) {
      ws.R_cam_ref[k] = cameras[k].R_cam_rig * M.linear();
      ws.t_cam_ref[k] = cameras[k].R_cam_rig * M.translation() + cameras[k].t_cam_rig;
    }
    for (std::size_t i = 0; i < n; ++i) {
      const Correspondence& c = corr[i];
      const auto k = static_cast<std::size_t>(c.camera);
      const Eigen::Vector3d P = ws.R_cam_ref[k] * c.X_ref_rig + ws.t_cam_ref[k];
      ws.P_cam[i] = P;
      if (P.z() <= kMinDepth) {
        ws.norms[i] = kBehindPx;
        continue;
      }
      ws.residual[i] = cameras[k].project(P) - c.ideal_px;
      ws.norms[i] = ws.residual[i].norm();
    }
  };
  // Normal equations over the current inliers, linearised about M with the perturbation pivot
  // M * pivot_ref (Y - pivot = R_M (X_ref - pivot_ref)).
  const auto accumulate = [&](const Eigen::Isometry3d& M, const Eigen::Vector3d& pivot_ref,
                              bool weighted, double* sum_wr2) {
    NormalEquations ne;
    double j0[6], j1[6];
    for (std::size_t i = 0; i < n; ++i) {
      if (!ws.mask[i] || ws.norms[i] >= kBehindPx) continue;
      const Correspondence& c = corr[i];
      const Eigen::Vector3d q = M.linear() * (c.X_ref_rig - pivot_ref);
      jacobian_rows(cameras[static_cast<std::size_t>(c.camera)], ws.P_cam[i], q, j0, j1);
      double w = c.weight *
          (weighted ? robust_weight(opt.robust_loss, opt.robust_scale_px, ws.norms[i]) : 1.0);
      if (opt.weighted_huber_px > 0 && !sum_wr2)
        w *= robust_weight(RobustLoss::huber, opt.weighted_huber_px, std::sqrt(c.weight) * ws.norms[i]);
      ne.add(j0, j1, ws.residual[i].data(), w);
      if (sum_wr2) *sum_wr2 += c.weight * ws.residual[i].squaredNorm();
    }
    return ne;
  };

  Eigen::Isometry3d M = M_init;
  bool absolute = opt.absolute_from_iteration <= 0;
  bool have_previous_mask = false;
  bool mask_changed = true;
  for (int it = 0; it < opt.max_iterations; ++it) {
    if (it >= opt.absolute_from_iteration) absolute = true;
    evaluate(M);
    if (!opt.readmit_outliers && have_previous_mask)
      std::copy(ws.mask.begin(), ws.mask.end(), ws.candidate.begin());
    const int count = classifier.classify(absolute);
    if (count < kMinPoseInliers) {
      out.status = PoseStatus::too_few_inliers;
      out.iterations = it;
      out.num_inliers = count;
      std::copy(ws.mask.begin(), ws.mask.end(), out.inliers.begin());
      return;
    }
    // out.inliers holds the previous iteration's classification.
    mask_changed =
        !have_previous_mask || !std::equal(ws.mask.begin(), ws.mask.end(), out.inliers.begin());
    std::copy(ws.mask.begin(), ws.mask.end(), out.inliers.begin());
    have_previous_mask = true;

    const bool weighted = !absolute && opt.robust_loss != RobustLoss::none;
    const NormalEquations ne = accumulate(M, centroid_ref, weighted, nullptr);
    const Matrix6d H = ne.H();
    const Vector6d g = ne.gradient();
    const Eigen::LDLT<Matrix6d> ldlt(H);
    if (ldlt.info() != Eigen::Success || !ldlt.isPositive()) {
      out.status = PoseStatus::singular;
      out.ill_conditioned = true;
      out.condition_number = std::numeric_limits<double>::infinity();
      out.iterations = it;
      return;
    }
    const Vector6d delta = -ldlt.solve(g);
    if (!delta.allFinite()) {
      out.status = PoseStatus::diverged;
      out.iterations = it;
      return;
    }
    M = apply_left(delta, M * centroid_ref, M);
    out.iterations = it + 1;
    const bool small_step = delta.head<3>().norm() < opt.convergence_rotation_rad &&
                            delta.tail<3>().norm() < opt.convergence_translation_m;
    if (small_step && !mask_changed) {
      if (absolute) {
        out.converged = true;
        break;
      }
      if (opt.early_absolute_stage) absolute = true;
    }
  }
  if (!M.matrix().allFinite()) {
    out.status = PoseStatus::diverged;
    return;
  }

  // Final classification at the returned pose so mask, RMS and covariance describe M itself.
  evaluate(M);
  if (!opt.readmit_outliers) std::copy(ws.mask.begin(), ws.mask.end(), ws.candidate.begin());
  const int count = classifier.classify(absolute);
  std::copy(ws.mask.begin(), ws.mask.end(), out.inliers.begin());
  out.num_inliers = count;
  if (count < kMinPoseInliers) {
    out.status = PoseStatus::too_few_inliers;
    return;
  }

  // Covariance about the inliers' centroid: rotation and translation errors decouple best there.
  Eigen::Vector3d pivot_ref = Eigen::Vector3d::Zero();
  for (std::size_t i = 0; i < n; ++i)
    if (ws.mask[i]) pivot_ref += corr[i].X_ref_rig;
  pivot_ref /= count;
  const Eigen::Vector3d pivot = M * pivot_ref;
  double sum_wr2 = 0, sum_r2 = 0, sum_w = 0;
  const NormalEquations ne = accumulate(M, pivot_ref, false, &sum_wr2);
  const Matrix6d H = ne.H();
  for (std::size_t i = 0; i < n; ++i)
    if (ws.mask[i]) {
      sum_r2 += ws.residual[i].squaredNorm();
      sum_w += corr[i].weight;
    }
  out.rms_px = std::sqrt(sum_r2 / count);
  // 2n residuals, 6 parameters; the max() keeps the 3-point minimal case finite. The covariance
  // is the variance of unit weight times (J^T W J)^-1; sigma2_px2 reports that variance at the
  // inliers' mean weight (plain sum r^2 / (2n - 6) when all weights are equal).
  const double unit_var = sum_wr2 / std::max(2 * count - 6, 1);
  out.sigma2_px2 = unit_var * count / std::max(sum_w, 1e-300);
  out.pivot_rig = pivot;

  // Jacobi scaling makes the condition number independent of units (rad vs m) and of the
  // distance to the rig origin; what remains is genuine geometric degeneracy.
  const Vector6d d = H.diagonal().cwiseMax(1e-300).cwiseSqrt().cwiseInverse();
  const Matrix6d Hs = d.asDiagonal() * H * d.asDiagonal();
  const Eigen::SelfAdjointEigenSolver<Matrix6d> eig(Hs, Eigen::EigenvaluesOnly);
  const double lmin = eig.eigenvalues()(0), lmax = eig.eigenvalues()(5);
  out.condition_number = lmin > 0 ? lmax / lmin : std::numeric_limits<double>::infinity();
  out.ill_conditioned = !(out.condition_number <= opt.max_condition_number);
  const Eigen::LDLT<Matrix6d> ldlt(H);
  if (ldlt.info() != Eigen::Success || !ldlt.isPositive() || !(lmin > 0)) {
    out.status = PoseStatus::singular;
    out.ill_conditioned = true;
    out.M = M_init;
    return;
  }
  out.covariance = unit_var * ldlt.solve(Matrix6d::Identity());
  out.M = M;
  out.insufficient_points = count < opt.min_inliers;
  out.status = PoseStatus::ok;
}

PoseSolution solve_pose(std::span<const PinholeCamera> cameras,
                        std::span<const Correspondence> corr, const Eigen::Isometry3d& M_init,
                        const PoseSolverOptions& options) {
  PoseWorkspace ws;
  PoseSolution out;
  solve_pose(cameras, corr, M_init, options, ws, out);
  return out;
}

PoseSolution solve_pose(const Rig& rig, std::span<const Correspondence> corr,
                        const Eigen::Isometry3d& M_init, const PoseSolverOptions& options) {
  const std::vector<PinholeCamera> cameras = make_pinhole_cameras(rig);
  return solve_pose(cameras, corr, M_init, options);
}

}  // namespace headtrack::estimation
