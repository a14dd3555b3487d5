// The SIFT detector seam: keypoints come back in full-resolution pixels whatever the finest
// octave (detector.first_octave), and the mask is honoured. cv::SIFT's own quarter-pixel offset
// is pinned down here too.
#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>
#include <random>

#include "pipeline/engine/features.hpp"

namespace headtrack {
namespace {

// Dark Gaussian blobs (sigma 4 px) at sub-pixel centres on a mid-grey image.
cv::Mat blob_image(std::vector<cv::Point2d>& centres) {
  cv::Mat img(360, 480, CV_32F, cv::Scalar(160));
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> jitter(-0.5, 0.5);
  for (int y = 40; y < img.rows - 30; y += 40)
    for (int x = 40; x < img.cols - 30; x += 40) centres.emplace_back(x + jitter(rng), y + jitter(rng));
  const double s = 4.0;
  for (int y = 0; y < img.rows; ++y)
    for (int x = 0; x < img.cols; ++x)
      for (const auto& c : centres) {
        const double d2 = (x - c.x) * (x - c.x) + (y - c.y) * (y - c.y);
        if (d2 < 100 * s) img.at<float>(y, x) -= float(100 * std::exp(-d2 / (2 * s * s)));
      }
  cv::Mat out;
  img.convertTo(out, CV_8U);
  return out;
}

// Distance from c to the nearest keypoint.
double nearest(const FrameFeatures& f, const cv::Point2d& c) {
  double best = 1e9;
  for (const auto& kp : f.keypoints) best = std::min(best, std::hypot(kp.pt.x - c.x, kp.pt.y - c.y));
  return best;
}

TEST(SiftDetector, KeypointsAreInFullResolutionPixelsAtEveryFirstOctave) {
  std::vector<cv::Point2d> centres;
  const cv::Mat image = blob_image(centres);
  for (const int first_octave : {-1, 0}) {
    DetectorConfig config;
    config.first_octave = first_octave;
    FrameFeatures f;
    make_detector(config)->detect(image, cv::Mat(), f);
    ASSERT_GT(f.size(), 0u) << "first_octave " << first_octave;
    EXPECT_EQ(f.descriptors.rows, int(f.size()));
    // cv::SIFT's own quarter-pixel offset stays on the full-resolution path (features.cpp).
    const double off = first_octave < 0 ? 0.25 : 0.0;
    std::vector<double> d;
    for (const auto& c : centres) d.push_back(nearest(f, c + cv::Point2d(off, off)));
    std::sort(d.begin(), d.end());
    // Every blob is found, centred to a fraction of a full-resolution pixel: on the halved image
    // the mapping back is exact (uncorrected it would be +0.5 px in x and y, 0.71 px here).
    EXPECT_LT(d[d.size() / 2], 0.1) << "first_octave " << first_octave;
    EXPECT_LT(d.back(), 0.3) << "first_octave " << first_octave;
    for (int r = 0; r < f.descriptors.rows; ++r)
      EXPECT_NEAR(cv::norm(f.descriptors.row(r)), 1.0, 1e-4);
  }
}

TEST(SiftDetector, HonoursTheMaskAtEveryFirstOctave) {
  std::vector<cv::Point2d> centres;
  const cv::Mat image = blob_image(centres);
  cv::Mat mask(image.size(), CV_8U, cv::Scalar(0));
  mask.colRange(0, image.cols / 2).setTo(255);
  for (const int first_octave : {-1, 0}) {
    DetectorConfig config;
    config.first_octave = first_octave;
    FrameFeatures f;
    make_detector(config)->detect(image, mask, f);
    ASSERT_GT(f.size(), 0u);
    for (const auto& kp : f.keypoints) EXPECT_LT(kp.pt.x, image.cols / 2 + 1.0) << "first_octave " << first_octave;
  }
}

}  // namespace
}  // namespace headtrack
