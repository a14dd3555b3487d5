// Feature detection seam: a detector turns an image (+ mask) into keypoints with unit-norm
// descriptors; the engine only sees FrameFeatures, so faster detectors can be swapped in.
#pragma once

#include <Eigen/Core>
#include <memory>
#include <opencv2/core.hpp>
#include <vector>

#include "pipeline/core/camera.hpp"
#include "pipeline/engine/config.hpp"

namespace headtrack {

// Features of one camera image.
struct FrameFeatures {
  std::vector<cv::KeyPoint> keypoints;     // distorted pixel coordinates, as detected
  cv::Mat descriptors;                     // N x D CV_32F, rows L2-normalised
  std::vector<Eigen::Vector2d> ideal_px;   // undistorted pinhole pixels (geometry uses these)
  cv::Mat patches;  // one row of image patch per keypoint (patch_refine.hpp), or empty
  // The image the patches were cut from (an owned copy), for template tracking of landmarks
  // whose keypoint was not re-detected (Tracker::track_templates); empty when it is off.
  cv::Mat image;
  // A frame set that skipped detection (detector.interval): only `image` is set.
  bool skipped = false;

  size_t size() const { return keypoints.size(); }
};

class FeatureDetector {
 public:
  virtual ~FeatureDetector() = default;
  // Detects in an 8-bit grayscale image; mask (CV_8U, non-zero = use) may be empty.
  virtual void detect(const cv::Mat& image, const cv::Mat& mask, FrameFeatures& out) = 0;
};

std::unique_ptr<FeatureDetector> make_detector(const DetectorConfig& config);

// Fills out.ideal_px from out.keypoints with the camera's distortion model.
void compute_ideal_pixels(const CameraModel& camera, FrameFeatures& features);

// Uniform grid over an image for radius queries on ideal pixels (guided matching).
class FeatureGrid {
 public:
  void build(const std::vector<Eigen::Vector2d>& points, int width, int height, int cell_px);
  // Calls f(index) for every point within radius of (x, y).
  template <typename F>
  void for_each_near(const Eigen::Vector2d& p, double radius, F&& f) const;

 private:
  int cell_ = 16, cols_ = 0, rows_ = 0;
  double origin_x_ = 0, origin_y_ = 0;
  std::vector<int> cell_start_;  // CSR layout: points of cell c are order_[start[c] .. start[c+1])
  std::vector<int> order_;
  const std::vector<Eigen::Vector2d>* points_ = nullptr;
};

template <typename F>
void FeatureGrid::for_each_near(const Eigen::Vector2d& p, double radius, F&& f) const {
  if (!points_ || cols_ == 0) return;
  const int c0 = std::max(0, static_cast<int>((p.x() - radius - origin_x_) / cell_));
  const int c1 = std::min(cols_ - 1, static_cast<int>((p.x() + radius - origin_x_) / cell_));
  const int r0 = std::max(0, static_cast<int>((p.y() - radius - origin_y_) / cell_));
  const int r1 = std::min(rows_ - 1, static_cast<int>((p.y() + radius - origin_y_) / cell_));
  const double r2 = radius * radius;
  for (int r = r0; r <= r1; ++r) {
    for (int c = c0; c <= c1; ++c) {
      const int cell = r * cols_ + c;
      for (int k = cell_start_[cell]; k < cell_start_[cell + 1]; ++k) {
        const int idx = order_[k];
        if (((*points_)[idx] - p).squaredNorm() <= r2) f(idx);
      }
    }
  }
}

// Squared L2 distance between two descriptor rows (unit-norm, so in [0, 4]).
float descriptor_distance2(const float* a, const float* b, int dims);

}  // namespace headtrack
