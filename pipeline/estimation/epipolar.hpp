// Epipolar geometry between calibrated cameras in ideal pixels, and which camera pairs to match.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "pipeline/core/camera.hpp"

namespace headtrack::estimation {

// Fundamental matrix between IDEAL pixel coordinates of cameras a and b, from the calibration:
// x_b^T F x_a = 0, F = K_b^-T [t]_x R K_a^-1 with (R, t) = T_b_a = T_rig_cam_b^-1 * T_rig_cam_a.
Eigen::Matrix3d fundamental_from_calibration(const CameraModel& a, const CameraModel& b);

// Symmetric point-to-line distance (px): RMS of the distance of x_b to the epipolar line F x_a and
// of x_a to F^T x_b. Equals d when both distances are d. Infinite for a degenerate line.
double epipolar_distance_px(const Eigen::Matrix3d& F, const Eigen::Vector2d& xa,
                            const Eigen::Vector2d& xb);

// The epipolar constraint as a cheap predicate (no square roots): Kyme 2018 §2.1.4 rejects
// cross-view mismatches with it.
bool passes_epipolar(const Eigen::Matrix3d& F, const Eigen::Vector2d& xa, const Eigen::Vector2d& xb,
                     double max_px);

// F for a camera pair plus its threshold, as a callable predicate for the matcher.
struct EpipolarFilter {
  Eigen::Matrix3d F = Eigen::Matrix3d::Zero();
  double max_px = 2.0;

  EpipolarFilter() = default;
  EpipolarFilter(const CameraModel& a, const CameraModel& b, double max_px_);
  double distance_px(const Eigen::Vector2d& xa, const Eigen::Vector2d& xb) const {
    return epipolar_distance_px(F, xa, xb);
  }
  bool operator()(const Eigen::Vector2d& xa, const Eigen::Vector2d& xb) const {
    return passes_epipolar(F, xa, xb, max_px);
  }
};

// The points of camera b ordered by the epipolar line they lie on, so that the points near one
// line are found without testing every point (cross-view matching tested all na x nb pairs:
// 0.5 s per pet4 frame set at 6000 features per image). Every epipolar line in b passes through
// b's epipole e (F^T e = 0), so a point's line is its bearing from e; a point r px from e lies
// within d px of the line of bearing psi only if its bearing is within asin(d / r) of psi or
// psi + pi. With e at infinity (parallel views) the lines are parallel and a point's line is its
// offset across them.
class EpipolarIndex {
 public:
  // Finds b's epipole (once per camera pair: it depends on the calibration only).
  explicit EpipolarIndex(const Eigen::Matrix3d& F);

  // Orders these points of b (ideal pixels); they must outlive the queries.
  void build(const std::vector<Eigen::Vector2d>& points_b);
  // Appends to `out`, in increasing index order, exactly the points whose distance to the
  // epipolar line F x_a in b is at most max_px (the one-sided test |l . x_b| <= max_px |l_xy|).
  void near_line(const Eigen::Vector2d& x_a, double max_px, std::vector<int>& out) const;

 private:
  void append_range(double lo, double hi, std::vector<int>& out) const;

  Eigen::Matrix3d F_ = Eigen::Matrix3d::Zero();
  Eigen::Vector2d epipole_ = Eigen::Vector2d::Zero();  // finite epipole (px)
  Eigen::Vector2d normal_ = Eigen::Vector2d::Zero();   // parallel lines: their unit normal
  bool parallel_ = false;
  const std::vector<Eigen::Vector2d>* points_ = nullptr;
  std::vector<double> keys_;  // sorted bearings (rad) or offsets (px)
  std::vector<int> order_;    // point index per sorted key
  double min_radius_ = 0;     // closest point to the finite epipole (px)
};

struct ViewOverlapOptions {
  double max_axis_angle_deg = 100.0;  // optical axes further apart than this see different sides
  double near_m = 0.03;               // depth range (along camera a's rays) searched for a shared
  double far_m = 2.0;                 //   volume: covers mri2 (~90 mm) to pet4 (~600 mm) set-ups
  int grid = 7;                       // rays per image side sampled in camera a
  int depth_samples = 24;             // log-spaced depths per ray
  double min_shared_fraction = 0.02;  // of the sampled rays that must be seen by b at some depth
};

struct ViewOverlap {
  double axis_angle_deg = 0;  // angle between the optical axes
  double shared_fraction = 0;  // fraction of a's sampled rays that have a point in front of both
                               // cameras and inside both images
  bool overlap = false;
};

// Whether two cameras can see common points: used to decide which pairs to match across views.
ViewOverlap view_overlap(const CameraModel& a, const CameraModel& b,
                         const ViewOverlapOptions& options = {});

}  // namespace headtrack::estimation
