// Bundle adjustment of head poses and landmark positions on their reprojection errors: the map
// refinement of SLAM (Triggs et al. 2000, "Bundle adjustment - a modern synthesis"; the local
// windowed form of PTAM / ORB-SLAM). Levenberg-Marquardt on the normal equations, the landmarks
// eliminated by the Schur complement so only the poses' 6x6 blocks are solved densely; Huber
// weights (IRLS) so a mismatched observation cannot drag the map.
//
// Why the tracker needs it (Kyme 2018 §2.3 grows the map from every frame): a landmark added at a
// solved pose carries that pose's error into the map, and later frames that see it inherit it, so
// a growing map drifts along the pose's weakest direction. Refining the poses that added landmarks
// together with the landmarks, against the fixed reference, takes the error back out.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <vector>

#include "pipeline/estimation/pinhole.hpp"

namespace headtrack::estimation {

struct BundleObservation {
  int pose = -1;   // index into BundleProblem::poses
  int point = -1;  // index into BundleProblem::points
  int camera = -1;
  Eigen::Vector2d ideal_px = Eigen::Vector2d::Zero();
  // Relative information, 1/sigma^2 in units of BundleOptions::sigma_px (as Correspondence::weight).
  double weight = 1.0;
};

struct BundleProblem {
  // Head motions M (p_rig = M * X_ref), refined in place unless fixed. At least one pose that
  // observes the points must be fixed: it holds the gauge (the reference frame).
  std::vector<Eigen::Isometry3d> poses;
  std::vector<std::uint8_t> fixed;
  std::vector<Eigen::Vector3d> points;  // X_ref, refined in place
  // Points that hold still (their observations only move the poses); empty = none.
  std::vector<std::uint8_t> fixed_points;
  std::vector<BundleObservation> observations;
};

struct BundleOptions {
  int max_iterations = 5;
  double sigma_px = 0.5;   // the pixel noise of weight 1
  double huber_sigmas = 3.0;  // Huber threshold on the whitened residual
};

struct BundleSummary {
  int iterations = 0;   // accepted steps
  double initial_rms_px = 0, final_rms_px = 0;  // weighted RMS (in px of weight 1)
  bool ok = false;      // false: nothing to adjust (no fixed pose, no points) or a degenerate system
};

// Refines problem.poses (the free ones) and problem.points (the free ones). Free points seen by
// fewer than two cameras are left where they are.
BundleSummary bundle_adjust(const std::vector<PinholeCamera>& cameras, BundleProblem& problem,
                            const BundleOptions& options = {});

}  // namespace headtrack::estimation
