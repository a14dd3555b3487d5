// SIFT detector (OpenCV 4.6 cv::SIFT) and feature utilities.
#include "pipeline/engine/features.hpp"

#include <algorithm>
#include <opencv2/features2d.hpp>

namespace headtrack {
namespace {

class SiftDetector final : public FeatureDetector {
 public:
  explicit SiftDetector(const DetectorConfig& c)
      : sift_(cv::SIFT::create(c.max_features, c.octave_layers, c.contrast_threshold,
                               c.edge_threshold, c.sigma)) {}

  void detect(const cv::Mat& image, const cv::Mat& mask, FrameFeatures& out) override {
    out.keypoints.clear();
    sift_->detectAndCompute(image, mask, out.keypoints, out.descriptors);
    // Unit-norm rows make distance thresholds independent of the detector's scaling.
    for (int r = 0; r < out.descriptors.rows; ++r) {
      float* d = out.descriptors.ptr<float>(r);
      double n2 = 0;
      for (int k = 0; k < out.descriptors.cols; ++k) n2 += double(d[k]) * d[k];
      const float inv = n2 > 0 ? static_cast<float>(1.0 / std::sqrt(n2)) : 0.f;
      for (int k = 0; k < out.descriptors.cols; ++k) d[k] *= inv;
    }
  }

 private:
  cv::Ptr<cv::SIFT> sift_;
};

}  // namespace

std::unique_ptr<FeatureDetector> make_detector(const DetectorConfig& config) {
  return std::make_unique<SiftDetector>(config);
}

void compute_ideal_pixels(const CameraModel& camera, FrameFeatures& features) {
  features.ideal_px.resize(features.keypoints.size());
  for (size_t i = 0; i < features.keypoints.size(); ++i) {
    const auto& kp = features.keypoints[i].pt;
    features.ideal_px[i] =
        camera.normalized_to_ideal_pixel(camera.pixel_to_normalized(Eigen::Vector2d(kp.x, kp.y)));
  }
}

void FeatureGrid::build(const std::vector<Eigen::Vector2d>& points, int width, int height,
                        int cell_px) {
  points_ = &points;
  cell_ = std::max(4, cell_px);
  // Ideal pixels can fall outside the image after undistortion: pad the grid by half the size.
  origin_x_ = -width * 0.5;
  origin_y_ = -height * 0.5;
  cols_ = (2 * width) / cell_ + 1;
  rows_ = (2 * height) / cell_ + 1;
  std::vector<int> cell_of(points.size());
  cell_start_.assign(size_t(cols_) * rows_ + 1, 0);
  for (size_t i = 0; i < points.size(); ++i) {
    const int c = std::clamp(static_cast<int>((points[i].x() - origin_x_) / cell_), 0, cols_ - 1);
    const int r = std::clamp(static_cast<int>((points[i].y() - origin_y_) / cell_), 0, rows_ - 1);
    cell_of[i] = r * cols_ + c;
    ++cell_start_[cell_of[i] + 1];
  }
  for (size_t c = 1; c < cell_start_.size(); ++c) cell_start_[c] += cell_start_[c - 1];
  order_.assign(points.size(), 0);
  std::vector<int> fill(cell_start_.begin(), cell_start_.end() - 1);
  for (size_t i = 0; i < points.size(); ++i) order_[fill[cell_of[i]]++] = static_cast<int>(i);
}

float descriptor_distance2(const float* a, const float* b, int dims) {
  float s = 0;
  for (int k = 0; k < dims; ++k) {
    const float d = a[k] - b[k];
    s += d * d;
  }
  return s;
}

}  // namespace headtrack
