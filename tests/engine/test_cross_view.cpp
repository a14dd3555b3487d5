// Cross-view matching on a synthetic two-camera rig: true matches become accurate tracks, and a
// decoy feature with the same descriptor off the epipolar line is never matched.
#include <gtest/gtest.h>

#include <random>

#include "pipeline/engine/cross_view.hpp"
#include "tests/common/test_rig.hpp"

namespace headtrack {
namespace {

TEST(CrossViewMatcher, TriangulatesTrueMatchesAndRejectsOffEpipolarDecoys) {
  Rig rig;
  const std::array<double, 4> distortion{-0.1, 0.01, 0.0005, -0.0003};
  rig.cameras = {test::yawed_camera("cam0", 6, {-0.03, 0, 0}, distortion),
                 test::yawed_camera("cam1", -6, {0.03, 0, 0}, distortion)};
  CrossViewConfig config;
  CrossViewMatcher matcher(rig, config);
  ASSERT_EQ(matcher.pairs().size(), 1u);

  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-0.05, 0.05);
  std::normal_distribution<float> n;
  std::vector<FrameFeatures> f(2);
  std::vector<Eigen::Vector3d> truth;
  for (int i = 0; i < 200; ++i) {
    const Eigen::Vector3d X(u(rng), u(rng), 0.3 + u(rng));
    cv::Mat d(1, 128, CV_32F);
    for (int k = 0; k < 128; ++k) d.at<float>(0, k) = n(rng);
    d /= cv::norm(d);
    bool visible = true;
    std::array<Eigen::Vector2d, 2> px;
    for (int c = 0; c < 2; ++c) {
      auto p = rig.cameras[size_t(c)].project_rig(X);
      visible &= p.has_value() && rig.cameras[size_t(c)].in_image(*p);
      if (p) px[size_t(c)] = *p;
    }
    if (!visible) continue;
    truth.push_back(X);
    for (int c = 0; c < 2; ++c) {
      f[size_t(c)].keypoints.emplace_back(cv::Point2f(float(px[size_t(c)].x()), float(px[size_t(c)].y())), 4.f);
      f[size_t(c)].descriptors.push_back(d);
    }
  }
  // Decoy: cam1 gets a second copy of feature 0's descriptor 40 px below its true position.
  const cv::KeyPoint decoy(f[1].keypoints[0].pt + cv::Point2f(0, 40), 4.f);
  f[1].keypoints.push_back(decoy);
  f[1].descriptors.push_back(f[0].descriptors.row(0).clone());
  for (int c = 0; c < 2; ++c) compute_ideal_pixels(rig.cameras[size_t(c)], f[size_t(c)]);

  std::vector<Track> tracks;
  CrossViewStats stats;
  matcher.match(f, tracks, stats);
  ASSERT_GE(tracks.size(), truth.size() * 9 / 10);
  for (const auto& t : tracks) {
    ASSERT_EQ(t.num_views, 2);
    const int i = t.feature[0];
    EXPECT_EQ(t.feature[1], i);  // never the decoy (index truth.size())
    EXPECT_LT((t.X_rig - truth[size_t(i)]).norm(), 1e-4);  // float keypoints: ~1e-5 m
  }
}

}  // namespace
}  // namespace headtrack
