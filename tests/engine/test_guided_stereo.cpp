// Guided stereo on a rendered, faintly textured plane seen by a converging pair under sensor
// noise: unmatched keypoints of one view are found in the other to a fraction of a pixel, their
// tracks triangulate onto the plane, untextured skin gives nothing, and the option turns it off.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>

#include "pipeline/engine/guided_stereo.hpp"
#include "tests/common/test_rig.hpp"

namespace headtrack {
namespace {

// A plane 0.3 m in front of the rig, tilted 20 deg about y, with Gaussian blobs of grey on its
// left half only (x < 0 in plane coordinates).
struct TexturedPlane {
  Eigen::Vector3d origin{0, 0, 0.3};
  Eigen::Vector3d u_axis, v_axis, normal;
  // (u, v, amplitude DN), binned in 5 mm cells over u in [-0.08, 0), v in [-0.06, 0.06)
  static constexpr double kCell = 0.005;
  static constexpr int kCols = 16, kRows = 24;
  std::vector<std::vector<Eigen::Vector3d>> cells = std::vector<std::vector<Eigen::Vector3d>>(kCols * kRows);
  TexturedPlane() {
    const Eigen::Matrix3d R = Eigen::AngleAxisd(20 * M_PI / 180, Eigen::Vector3d::UnitY()).toRotationMatrix();
    u_axis = R.col(0);
    v_axis = R.col(1);
    normal = R.col(2);
    std::mt19937 rng(3);
    std::uniform_real_distribution<double> pos(-0.08, 0.0), vpos(-0.06, 0.06), amp(-12, 12);
    for (int k = 0; k < 3000; ++k) {
      const Eigen::Vector3d b(pos(rng), vpos(rng), amp(rng));
      const int cx = std::clamp(int((b.x() + 0.08) / kCell), 0, kCols - 1);
      const int cy = std::clamp(int((b.y() + 0.06) / kCell), 0, kRows - 1);
      cells[size_t(cy * kCols + cx)].push_back(b);
    }
  }
  double grey(double u, double v) const {
    double g = 120;
    constexpr double s2 = 2 * 0.0012 * 0.0012;
    const int cx = int(std::floor((u + 0.08) / kCell)), cy = int(std::floor((v + 0.06) / kCell));
    for (int y = cy - 1; y <= cy + 1; ++y)
      for (int x = cx - 1; x <= cx + 1; ++x) {
        if (x < 0 || y < 0 || x >= kCols || y >= kRows) continue;
        for (const auto& b : cells[size_t(y * kCols + x)]) {
          const double du = u - b.x(), dv = v - b.y();
          g += b.z() * std::exp(-(du * du + dv * dv) / s2);
        }
      }
    return g;
  }
  // Where the ray of pixel (x, y) meets the plane, in plane coordinates.
  Eigen::Vector2d hit(const CameraModel& cam, double x, double y) const {
    const Eigen::Vector2d xn = cam.pixel_to_normalized({x, y});
    const Eigen::Vector3d d = cam.T_rig_cam.linear() * Eigen::Vector3d(xn.x(), xn.y(), 1);
    const Eigen::Vector3d C = cam.T_rig_cam.translation();
    const Eigen::Vector3d X = C + d * (normal.dot(origin - C) / normal.dot(d));
    return {u_axis.dot(X - origin), v_axis.dot(X - origin)};
  }
  Eigen::Vector3d point(const Eigen::Vector2d& uv) const { return origin + uv.x() * u_axis + uv.y() * v_axis; }
};

cv::Mat render(const TexturedPlane& plane, const CameraModel& cam, uint32_t seed) {
  cv::Mat img(cam.height, cam.width, CV_8U);
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0, 2.0);
  for (int y = 0; y < cam.height; ++y)
    for (int x = 0; x < cam.width; ++x) {
      double g = 0;  // 2 x 2 supersampled
      for (const double oy : {-0.25, 0.25})
        for (const double ox : {-0.25, 0.25}) {
          const Eigen::Vector2d uv = plane.hit(cam, x + ox, y + oy);
          g += 0.25 * plane.grey(uv.x(), uv.y());
        }
      img.at<uint8_t>(y, x) = cv::saturate_cast<uint8_t>(g + noise(rng));
    }
  return img;
}

struct Scene {
  Rig rig;
  TexturedPlane plane;
  std::vector<FrameFeatures> features{2};
  std::vector<Track> tracks;
  std::vector<Eigen::Vector3d> truth;  // surface point of each cam0 keypoint
  int anchors = 0;
  PatchGeometry geometry;
};

// cam0 keypoints on a grid over the plane (textured and bare halves), the first of them matched
// by descriptor to cam1 (the anchors); the rest is left to guided stereo.
Scene make_scene() {
  Scene s;
  s.rig.cameras = {test::yawed_camera("cam0", 8, {-0.04, 0, 0}, {-0.05, 0.01, 0, 0}),
                   test::yawed_camera("cam1", -8, {0.04, 0, 0}, {-0.05, 0.01, 0, 0})};
  s.geometry.template_radius = 10;
  s.geometry.search_px = 3;
  std::vector<cv::Mat> images;
  for (int c = 0; c < 2; ++c) images.push_back(render(s.plane, s.rig.cameras[size_t(c)], 11 + uint32_t(c)));
  std::mt19937 rng(5);
  std::normal_distribution<float> n;
  auto descriptor = [&] {
    cv::Mat d(1, 128, CV_32F);
    for (int k = 0; k < 128; ++k) d.at<float>(0, k) = n(rng);
    return cv::Mat(d / cv::norm(d));
  };
  for (int pass = 0; pass < 2; ++pass)  // anchors first: a coarse grid, then the dense one
    for (double u = -0.07; u <= 0.07; u += pass == 0 ? 0.02 : 0.005)
      for (double v = -0.04; v <= 0.04; v += pass == 0 ? 0.02 : 0.005) {
        const Eigen::Vector3d X = s.plane.point({u + (pass ? 0.0025 : 0), v + (pass ? 0.0025 : 0)});
        const auto p0 = s.rig.cameras[0].project_rig(X), p1 = s.rig.cameras[1].project_rig(X);
        if (!p0 || !p1 || !s.rig.cameras[0].in_image(*p0, 20) || !s.rig.cameras[1].in_image(*p1, 20)) continue;
        const cv::Mat d = descriptor();
        s.features[0].keypoints.emplace_back(cv::Point2f(float(p0->x()), float(p0->y())), 4.f);
        s.features[0].descriptors.push_back(d);
        s.truth.push_back(X);
        if (pass == 0) {
          s.features[1].keypoints.emplace_back(cv::Point2f(float(p1->x()), float(p1->y())), 4.f);
          s.features[1].descriptors.push_back(d);
          Track t;
          t.num_views = 2;
          t.camera = {0, 1};
          t.feature = {s.anchors, s.anchors};
          t.X_rig = X;
          s.tracks.push_back(t);
          ++s.anchors;
        }
      }
  for (int c = 0; c < 2; ++c) {
    FrameFeatures& f = s.features[size_t(c)];
    compute_ideal_pixels(s.rig.cameras[size_t(c)], f);
    std::vector<cv::Point2f> pts;
    for (const auto& k : f.keypoints) pts.push_back(k.pt);
    extract_patches(images[size_t(c)], pts, s.geometry, f.patches);
    f.image = images[size_t(c)];
  }
  return s;
}

TEST(GuidedStereo, FindsUnmatchedKeypointsOnFaintTextureToSubPixel) {
  Scene s = make_scene();
  ASSERT_GE(s.anchors, 20);
  CrossViewConfig config;
  config.guided = "reference";
  const GuidedStereo stereo(s.rig, config, {{0, 1}});
  const size_t cam1_before = s.features[1].size();
  const GuidedStereoStats stats = stereo.densify(s.features, s.tracks, s.geometry);
  EXPECT_TRUE(stats.kept);
  ASSERT_EQ(s.tracks.size(), size_t(s.anchors + stats.added));
  ASSERT_EQ(s.features[1].size(), cam1_before + size_t(stats.added));
  EXPECT_EQ(s.features[1].patches.rows, static_cast<int>(s.features[1].size()));
  EXPECT_EQ(s.features[1].descriptors.rows, static_cast<int>(s.features[1].size()));
  int textured = 0;
  for (size_t i = size_t(s.anchors); i < s.truth.size(); ++i)
    if (s.plane.u_axis.dot(s.truth[i] - s.plane.origin) < -0.006) ++textured;
  std::vector<double> interior_px;  // textured all over the template
  double worst_mm = 0;
  for (size_t k = size_t(s.anchors); k < s.tracks.size(); ++k) {
    const Track& t = s.tracks[k];
    ASSERT_EQ(t.num_views, 2);
    ASSERT_EQ(t.camera[0], 0);  // every cam1 keypoint is an anchor
    const int i = t.feature[0], j = t.feature[1];
    ASSERT_GE(i, s.anchors);
    const Eigen::Vector3d& X = s.truth[size_t(i)];
    const double u = s.plane.u_axis.dot(X - s.plane.origin);
    // Bare beyond u = 0 but for the blobs' tails and a template's reach (10 px ~ 5 mm).
    EXPECT_LT(u, 0.008) << "a track on the bare half, keypoint " << i;
    const Eigen::Vector2d truth_px = *s.rig.cameras[1].project_rig(X);
    const auto& kp = s.features[1].keypoints[size_t(j)].pt;
    if (u < -0.006) interior_px.push_back((Eigen::Vector2d(kp.x, kp.y) - truth_px).norm());
    worst_mm = std::max(worst_mm, (t.X_rig - X).norm() * 1e3);
    // The partner keypoint carries the source's descriptor.
    EXPECT_EQ(cv::norm(s.features[1].descriptors.row(j), s.features[0].descriptors.row(i)), 0.0);
  }
  ASSERT_GE(interior_px.size(), size_t(textured) * 8 / 10) << "of " << textured << " textured keypoints";
  std::sort(interior_px.begin(), interior_px.end());
  // Noise 2 DN in both views on blobs of up to 12 DN: measured median 0.07 px, largest 0.24 px
  // (a template half on bare plane: 0.43 px); at 0.3 m and an 80 mm baseline 0.1 px is ~0.2 mm.
  EXPECT_LT(interior_px[interior_px.size() / 2], 0.1);
  EXPECT_LT(interior_px.back(), 0.35);
  EXPECT_LT(worst_mm, 1.0);
}

TEST(GuidedStereo, OffTooLittleGainOrNoImagesAddNothing) {
  Scene s = make_scene();
  CrossViewConfig config;
  config.guided = "off";
  const GuidedStereo stereo(s.rig, config, {{0, 1}});
  const size_t tracks = s.tracks.size(), cam1 = s.features[1].size();
  EXPECT_EQ(stereo.densify(s.features, s.tracks, s.geometry).added, 0);
  EXPECT_EQ(s.tracks.size(), tracks);
  EXPECT_EQ(s.features[1].size(), cam1);
  // Found, but fewer than guided_min_gain per matched track: all taken back.
  config.guided = "reference";
  config.guided_min_gain = 100;
  const GuidedStereo demanding(s.rig, config, {{0, 1}});
  const GuidedStereoStats taken_back = demanding.densify(s.features, s.tracks, s.geometry);
  EXPECT_GT(taken_back.added, 0);
  EXPECT_FALSE(taken_back.kept);
  EXPECT_EQ(s.tracks.size(), tracks);
  for (const auto& f : s.features) {
    EXPECT_EQ(f.ideal_px.size(), f.size());
    EXPECT_EQ(f.descriptors.rows, static_cast<int>(f.size()));
    EXPECT_EQ(f.patches.rows, static_cast<int>(f.size()));
  }
  EXPECT_EQ(s.features[1].size(), cam1);
  // Nor counted where the caller's map would not take them.
  config.guided_min_gain = 1;
  const GuidedStereo counted(s.rig, config, {{0, 1}});
  EXPECT_FALSE(counted.densify(s.features, s.tracks, s.geometry, [&](const Eigen::Vector3d& X) {
                        return s.plane.u_axis.dot(X - s.plane.origin) > 0.01;  // the bare half only
                      }).kept);
  EXPECT_EQ(s.tracks.size(), tracks);
  // Without images (pose.template_tracking off) there is nothing to correlate either.
  const GuidedStereo on(s.rig, config, {{0, 1}});
  for (auto& f : s.features) f.image.release();
  EXPECT_EQ(on.densify(s.features, s.tracks, s.geometry).added, 0);
}

}  // namespace
}  // namespace headtrack
