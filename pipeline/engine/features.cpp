// SIFT detector (OpenCV 4.6 cv::SIFT) and feature utilities.
#include "pipeline/engine/features.hpp"

#include <algorithm>
#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>

namespace headtrack {
namespace {

// cv::SIFT (4.6) doubles its input by linear resize, which samples input position c/2 - 1/4 at
// doubled pixel c, and reports that pixel as c/2: every keypoint comes out a quarter input pixel
// right of and below the feature (measured +0.25 px, features test; opencv/opencv#23123, fixed
// after 4.6 by SIFT::create's enable_precise_upscale). On the full-resolution path it is left as
// it is: corrected, the mri2 bare forehead came out worse in 5 of 6 development runs (mean
// 0.236 -> 0.304 mm) and on 6 fresh seeds (0.227 -> 0.241 mm); on the z-steps run the change
// came all through template tracking (without it 0.186 / 0.188 mm). pet4 and EuRoC hardly moved
// (pet4 clinical 0.020 -> 0.016, laser 0.034 -> 0.033, EuRoC vs OpenVINS 2.529 -> 2.515 mm). Not
// understood yet; any global sub-pixel shift moves single mri2 runs by up to 3x either way
// (z-steps seed 5: -0.25 px 0.100, 0 0.104, +0.125 0.271, +0.25 0.380, +0.5 0.176 mm).
constexpr float kSiftOffset = 0.25f;

class SiftDetector final : public FeatureDetector {
 public:
  explicit SiftDetector(const DetectorConfig& c)
      : sift_(cv::SIFT::create(c.max_features, c.octave_layers, c.contrast_threshold,
                               c.edge_threshold, c.sigma)),
        shrink_(1 << (c.first_octave + 1)) {}

  void detect(const cv::Mat& image, const cv::Mat& mask, FrameFeatures& out) override {
    out.keypoints.clear();
    if (shrink_ == 1) {
      // As cv::SIFT reports them: a quarter pixel right of and below the feature (see kSiftOffset).
      sift_->detectAndCompute(image, mask, out.keypoints, out.descriptors);
    } else {
      // cv::SIFT always starts at octave -1 (its input doubled); on the image shrunk by 2^k
      // that is octave k-1 of the original.
      cv::resize(image, small_, cv::Size(), 1.0 / shrink_, 1.0 / shrink_, cv::INTER_AREA);
      if (!mask.empty()) cv::resize(mask, small_mask_, small_.size(), 0, 0, cv::INTER_NEAREST);
      sift_->detectAndCompute(small_, mask.empty() ? cv::noArray() : cv::InputArray(small_mask_),
                              out.keypoints, out.descriptors);
      // Small pixel i covers full-resolution pixels [s*i, s*i + s); the offset, uncorrected,
      // would be half a full-resolution pixel here (pet4 clinical 20 fr: 0.033 mm, corrected 0.019).
      const float sx = float(image.cols) / float(small_.cols), sy = float(image.rows) / float(small_.rows);
      for (auto& kp : out.keypoints) {
        kp.pt.x = (kp.pt.x - kSiftOffset + 0.5f) * sx - 0.5f;
        kp.pt.y = (kp.pt.y - kSiftOffset + 0.5f) * sy - 0.5f;
        kp.size *= sx;
      }
    }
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
  int shrink_;
  cv::Mat small_, small_mask_;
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
