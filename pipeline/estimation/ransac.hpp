// Robust (re)initialisation of the head motion: multi-camera P3P-RANSAC and 3D-3D RANSAC with
// Horn's closed-form absolute orientation.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <optional>
#include <span>
#include <vector>

#include "pipeline/core/result.hpp"
#include "pipeline/estimation/pinhole.hpp"
#include "pipeline/estimation/pose_solver.hpp"

namespace headtrack::estimation {

// Least-squares rigid transform (no scale) T with dst_i ~ T * src_i, by Horn's unit-quaternion
// closed form (Horn 1987; the cross-calibration of Kyme 2018 §2.2.3 and K20 §2.C).
// Optional non-negative weights (empty: all 1). Errors: size mismatch, < 3 points, bad weights,
// collinear or coincident points (rotation about the line undetermined).
Result<Eigen::Isometry3d> horn_align(std::span<const Eigen::Vector3d> src,
                                     std::span<const Eigen::Vector3d> dst,
                                     std::span<const double> weights = {});

enum class RansacStatus {
  ok,
  invalid_input,            // bad camera index, sizes differ
  too_few_correspondences,  // no camera with >= 3 correspondences / < 3 point pairs
  no_hypothesis,            // every minimal sample was degenerate
  too_few_inliers,          // best hypothesis below min_inliers
};
const char* to_string(RansacStatus status);

struct PnpRansacOptions {
  double threshold_px = 3.0;  // inlier if the reprojection error (ideal px) is below
  double confidence = 0.999;  // adaptive stop: P(at least one all-inlier sample)
  int max_iterations = 1000;  // minimal samples at most
  std::uint64_t seed = 1;     // deterministic sampling
  int min_inliers = 6;
  // Refine the best hypothesis by Gauss-Newton over all correspondences with the absolute test
  // only (a good start makes the statistical stage unnecessary); threshold = threshold_px.
  bool refine = true;
  int refine_iterations = 10;
};

struct PnpRansacResult {
  RansacStatus status = RansacStatus::invalid_input;
  bool ok() const { return status == RansacStatus::ok; }
  Eigen::Isometry3d M = Eigen::Isometry3d::Identity();  // X_now_rig = M * X_ref_rig
  std::vector<std::uint8_t> inliers;
  int num_inliers = 0;
  int iterations = 0;  // minimal samples drawn
  double rms_px = 0;   // of the inliers
  bool refined = false;  // Gauss-Newton refinement succeeded and was kept
};

// Multi-camera PnP-RANSAC: hypotheses from 3 correspondences of one camera (P3P, OpenCV AP3P on
// normalised coordinates, giving X_cam = R X_ref + t, hence M = T_rig_cam * [R|t]), scored by
// inliers over ALL cameras. A `hint` (e.g. the prediction) is scored first as one more
// hypothesis.
PnpRansacResult ransac_pnp(std::span<const PinholeCamera> cameras,
                           std::span<const Correspondence> corr,
                           const PnpRansacOptions& options = {},
                           const std::optional<Eigen::Isometry3d>& hint = std::nullopt);

struct RigidRansacOptions {
  double threshold_m = 0.003;  // ancestor's Horn path: 3 mm absolute cut
  double confidence = 0.999;
  int max_iterations = 1000;
  std::uint64_t seed = 1;
  int min_inliers = 3;
  double min_sample_area_m2 = 1e-6;  // reject near-collinear minimal samples (|AB x AC| below)
  int refit_rounds = 3;              // Horn on the inliers, re-select, repeat
};

struct RigidRansacResult {
  RansacStatus status = RansacStatus::invalid_input;
  bool ok() const { return status == RansacStatus::ok; }
  Eigen::Isometry3d M = Eigen::Isometry3d::Identity();  // X_now ~ M * X_ref
  std::vector<std::uint8_t> inliers;
  int num_inliers = 0;
  int iterations = 0;
  double rms_m = 0;
};

// 3D-3D RANSAC between database landmarks (reference pose) and this frame's triangulated points
// (rig frame now), pairs given index by index.
RigidRansacResult ransac_rigid_3d(std::span<const Eigen::Vector3d> X_ref,
                                  std::span<const Eigen::Vector3d> X_now,
                                  const RigidRansacOptions& options = {});

// Samples needed for `confidence` with inlier ratio w and sample size s (Fischler & Bolles 1981).
int ransac_iterations_needed(double inlier_ratio, int sample_size, double confidence,
                             int max_iterations);

}  // namespace headtrack::estimation
