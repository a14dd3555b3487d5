// Rigid head-motion solve: Gauss-Newton on multi-camera reprojection error with two-stage
// outlier rejection (Kyme 2018 §2.1.3-2.1.4).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <span>
#include <limits>
#include <vector>

#include "pipeline/core/camera.hpp"
#include "pipeline/estimation/pinhole.hpp"
#include "pipeline/estimation/se3.hpp"

namespace headtrack::estimation {

// A database landmark (reference pose, rig frame, metres) seen at an ideal pixel of one camera
// now.
struct Correspondence {
  int camera = -1;
  Eigen::Vector2d ideal_px = Eigen::Vector2d::Zero();
  Eigen::Vector3d X_ref_rig = Eigen::Vector3d::Zero();
  int landmark_id = -1;
  // Relative information of the measurement, 1/sigma^2 up to a common factor: a keypoint placed
  // by template alignment is several times more precise than a detector position. Weights the
  // normal equations only; the outlier tests look at the pixel residuals.
  double weight = 1.0;
  // Engine bookkeeping, not used by the solver: the distorted pixel where the landmark's image
  // template aligned (patch refinement, template tracking); NaN when the position is a detector's.
  Eigen::Vector2d aligned_px{std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::quiet_NaN()};
};

enum class RobustLoss { none, huber, cauchy };

struct PoseSolverOptions {
  int max_iterations = 10;           // ancestor: 10 Gauss-Newton iterations
  int absolute_from_iteration = 6;   // 0-based; from here on the absolute test (ancestor: index 6)
  double z_threshold = 3.5;          // modified z-score cut (Iglewicz & Hoaglin 1993)
  double absolute_threshold_px = 2.0;  // Kyme 2018 §2.1.4
  // The statistical stage never rejects a residual at or below this: with near-exact data the
  // MAD collapses and z > 3.5 would otherwise cut sub-pixel inliers.
  double relative_floor_px = 1.0;
  // true: every iteration re-classifies ALL correspondences at the current pose (an early
  // rejection made at a poor initial pose can be undone). false: rejections are permanent, as
  // in the ancestor's GN_estimation (its index lists only shrink).
  bool readmit_outliers = true;
  // Modified z-scores per camera (ancestor: per view) instead of pooled over all cameras.
  bool per_camera_statistics = false;
  // Keep the statistical test in the absolute stage too (the ancestor applies both from
  // iteration 6; Kyme 2018 §2.1.4 describes a switch, the default here).
  bool relative_test_in_absolute_stage = false;
  // Once the statistical stage has converged (tiny step, unchanged inlier set) go straight to
  // the absolute stage instead of waiting for absolute_from_iteration.
  bool early_absolute_stage = true;
  double convergence_rotation_rad = 1e-9;   // step size below which an iteration has converged
  double convergence_translation_m = 1e-9;
  int min_inliers = 6;  // fewer (but >= 3, the hard floor) -> solved, insufficient_points flagged
  // Optional down-weighting in the statistical-stage iterations only (off: plain least squares).
  RobustLoss robust_loss = RobustLoss::none;
  double robust_scale_px = 2.0;
  // Huber on the weighted residual sqrt(weight) * |r| in every iteration (0 = off): an
  // observation weighted as very precise whose residual says otherwise counts less.
  double weighted_huber_px = 0;
  // Flag when the condition number of the Jacobi-scaled J^T J exceeds this. Good face geometry
  // gives 2-10 on pet4/mri2-like rigs, a 1 cm patch in one camera ~1e3; collinear points inf.
  double max_condition_number = 1e4;
};

enum class PoseStatus {
  ok,
  invalid_input,            // camera index outside the rig, non-finite input
  too_few_correspondences,  // < 3 given
  too_few_inliers,          // < 3 left after rejection (Kyme 2018; ancestor "<3 landmarks")
  singular,                 // J^T J not positive definite (degenerate geometry)
  diverged,                 // non-finite pose
};
const char* to_string(PoseStatus status);

// Hard floor: 3 points give 6 residuals for 6 unknowns.
inline constexpr int kMinPoseInliers = 3;

struct PoseSolution {
  PoseStatus status = PoseStatus::invalid_input;
  bool ok() const { return status == PoseStatus::ok; }
  // Head motion since the reference: X_now_rig = M * X_ref_rig. M_init when !ok().
  Eigen::Isometry3d M = Eigen::Isometry3d::Identity();
  std::vector<std::uint8_t> inliers;  // per correspondence, 1 = used in the final pose
  int num_inliers = 0;
  double rms_px = 0;     // RMS reprojection error of the inliers (norm of the 2D residual)
  double sigma2_px2 = 0;  // residual variance per coordinate: sum w r^2 / (2n - 6) / mean w
  // Covariance of the left perturbation about `pivot_rig`: the true motion is
  // C exp([omega; v]) C^-1 M with C the translation to the pivot (the inliers' centroid now);
  // omega in rad about rig axes, v in m (the pivot's displacement). sigma2 (J^T J)^-1.
  Matrix6d covariance = Matrix6d::Zero();
  Eigen::Vector3d pivot_rig = Eigen::Vector3d::Zero();
  double condition_number = 0;  // of the Jacobi-scaled J^T J (unit-free)
  bool ill_conditioned = false;
  bool insufficient_points = false;  // kMinPoseInliers <= num_inliers < min_inliers
  int iterations = 0;
  bool converged = false;
};

// Buffers reused across solves so that the per-frame path allocates nothing once warm.
struct PoseWorkspace {
  std::vector<Eigen::Vector3d> P_cam;    // per correspondence, camera frame, current motion
  std::vector<Eigen::Vector2d> residual;  // projection - measurement (px)
  std::vector<double> norms, scratch_a, scratch_b;
  std::vector<std::uint8_t> mask, candidate;
  std::vector<double> camera_median, camera_scale;
  std::vector<Eigen::Matrix3d> R_cam_ref;  // per camera: R_cam_rig * R_M
  std::vector<Eigen::Vector3d> t_cam_ref;  //              R_cam_rig * t_M + t_cam_rig
};

// Full-control form: fills `out` (its vectors keep their capacity between frames).
void solve_pose(std::span<const PinholeCamera> cameras, std::span<const Correspondence> corr,
                const Eigen::Isometry3d& M_init, const PoseSolverOptions& options,
                PoseWorkspace& workspace, PoseSolution& out);

PoseSolution solve_pose(std::span<const PinholeCamera> cameras,
                        std::span<const Correspondence> corr, const Eigen::Isometry3d& M_init,
                        const PoseSolverOptions& options = {});
PoseSolution solve_pose(const Rig& rig, std::span<const Correspondence> corr,
                        const Eigen::Isometry3d& M_init, const PoseSolverOptions& options = {});

// Reprojection error (px) of one correspondence under motion M; +inf behind the camera.
double reprojection_error_px(const PinholeCamera& camera, const Correspondence& c,
                             const Eigen::Isometry3d& M);

}  // namespace headtrack::estimation
