// Multi-view triangulation of one landmark: linear (DLT) start, Gauss-Newton refinement, checks.
#pragma once

#include <Eigen/Core>
#include <array>
#include <span>

#include "pipeline/core/camera.hpp"
#include "pipeline/estimation/pinhole.hpp"

namespace headtrack::estimation {

// One view of a landmark: camera index into the rig and the IDEAL pixel (undistorted pinhole).
struct ViewObservation {
  int camera = -1;
  Eigen::Vector2d ideal_px = Eigen::Vector2d::Zero();
};

enum class TriangulationStatus {
  ok,
  too_few_views,       // fewer than 2 views
  too_many_views,      // more than kMaxTriangulationViews
  invalid_camera,      // camera index outside the rig, or two views from the same camera
  degenerate,          // linear system singular (parallel rays)
  behind_camera,       // cheirality: depth <= min_depth_m in some view
  reprojection_error,  // max per-view error > max_reprojection_px
  small_angle,         // largest ray angle < min_angle_deg: depth too poorly determined
};
const char* to_string(TriangulationStatus status);

struct TriangulationOptions {
  double max_reprojection_px = 1.5;
  double min_angle_deg = 2.0;
  int refine_iterations = 5;  // Gauss-Newton on reprojection error, early exit on convergence
  double min_depth_m = 1e-4;
};

inline constexpr int kMaxTriangulationViews = 16;

struct Triangulation {
  TriangulationStatus status = TriangulationStatus::too_few_views;
  bool ok() const { return status == TriangulationStatus::ok; }
  Eigen::Vector3d X_rig = Eigen::Vector3d::Zero();
  int num_views = 0;
  std::array<double, kMaxTriangulationViews> reprojection_px{};  // per view, in input order
  double max_reprojection_px = 0;
  double angle_deg = 0;  // largest angle between two viewing rays at X (the best baseline)
  int iterations = 0;    // Gauss-Newton iterations run
};

// Triangulates from >= 2 views. Fixed-size internals: no heap allocation.
Triangulation triangulate(std::span<const PinholeCamera> cameras,
                          std::span<const ViewObservation> views,
                          const TriangulationOptions& options = {});
// Convenience for set-up code and tests; the per-frame path should reuse PinholeCameras.
Triangulation triangulate(const Rig& rig, std::span<const ViewObservation> views,
                          const TriangulationOptions& options = {});

}  // namespace headtrack::estimation
