// Geometry-only registration of this frame's triangulated points to the map's landmark cloud:
// point-to-plane ICP (Chen & Medioni 1992) from a predicted pose. The fallback for frame sets
// whose descriptors no longer match the map: in a fast turn, motion blur of 10-15 px changes
// every SIFT descriptor, while the two views of a pair are blurred alike and still match each
// other, so the face's surface is triangulated even when no landmark is recognised (pet4 laser,
// leave-pair transit at 12-20 mm and 5-8 deg per frame set). A surface pose is less precise than
// a reprojection solve and cannot tell a slide along the skin, so the tracker reports it suspect.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <vector>

namespace headtrack::estimation {

struct SurfaceIcpOptions {
  // Correspondence gate: a data point pairs with its nearest model point within this distance;
  // it shrinks geometrically from initial to final over the first half of the iterations.
  double initial_radius_m = 0.010;
  double final_radius_m = 0.0015;
  int iterations = 40;
  // Model normals from the model points within this radius (a plane fit); a point with fewer
  // than normal_min_neighbours there, or no planar neighbourhood, has none and is matched point
  // to point instead.
  double normal_radius_m = 0.008;
  int normal_min_neighbours = 6;
  // Huber scale on the point-to-plane distance.
  double huber_m = 0.0005;
  // Converged when an update at the final radius moves the data by less than this (its centre's
  // shift plus the turn times the data's RMS extent): with noisy points the pairs at the gate's
  // edge change from iteration to iteration, and the pose swings by a few hundredths of a mm.
  double stop_displacement_m = 5e-5;
};

struct SurfaceIcpResult {
  bool converged = false;                               // an update fell under the stop limits
  Eigen::Isometry3d M = Eigen::Isometry3d::Identity();  // p_rig = M * X_model
  int inliers = 0;          // data points within final_radius_m of the surface at M
  int candidates = 0;       // data points with a model point within initial_radius_m at M
  double rms_m = 0;         // of the inliers' point-to-plane distances
  double condition = 0;     // of the last normal equations (scaled), large = a sliding direction
};

// Unit normal of the plane through `points` (their covariance's weakest direction), or nothing
// when they are no surface patch (a line, a blob: the two weakest spreads within a factor 0.3).
std::optional<Eigen::Vector3d> plane_normal(std::span<const Eigen::Vector3d> points);

// A model point cloud prepared for registration: its k-d tree, and its normals, fitted where a
// registration first needs them and kept for the next (the tracker tries several starts).
class SurfaceModel {
 public:
  // The points must be finite (they build the tree) and outlive the model.
  SurfaceModel(std::span<const Eigen::Vector3d> model, const SurfaceIcpOptions& options = {});
  ~SurfaceModel();
  SurfaceModel(const SurfaceModel&) = delete;
  SurfaceModel& operator=(const SurfaceModel&) = delete;

  // Registers `data` (points in the rig frame) to the model (points in the map's frame) from
  // M0, so that data_i ~ M * model_j for the pairs found. Non-finite data points are skipped.
  // Deterministic.
  SurfaceIcpResult align(std::span<const Eigen::Vector3d> data, const Eigen::Isometry3d& M0);

 private:
  struct Index;
  const Eigen::Vector3d& normal(size_t i);  // zero where plane_normal finds none
  std::span<const Eigen::Vector3d> model_;
  SurfaceIcpOptions options_;
  std::unique_ptr<Index> index_;
  std::vector<std::uint8_t> normal_fitted_;
  std::vector<Eigen::Vector3d> normals_;
};

// One registration with a model built for it (SurfaceModel::align).
SurfaceIcpResult align_surface(std::span<const Eigen::Vector3d> model, std::span<const Eigen::Vector3d> data,
                               const Eigen::Isometry3d& M0, const SurfaceIcpOptions& options = {});

}  // namespace headtrack::estimation
