// Triangulation: exact from 2-4 views, noisy accuracy, cheirality and small-angle rejection.
#include <gtest/gtest.h>

#include <random>

#include "pipeline/estimation/triangulation.hpp"
#include "synthetic_rig.hpp"

namespace headtrack::estimation {
namespace {

// Views of landmark i in the listed cameras (all must see it), with optional pixel noise.
std::vector<ViewObservation> views_of(const test::SyntheticScene& s, std::size_t i,
                                      const std::vector<std::size_t>& cams, double noise,
                                      std::mt19937_64& rng) {
  std::normal_distribution<double> g(0, 1);
  std::vector<ViewObservation> v;
  for (std::size_t k : cams) {
    Eigen::Vector2d px;
    if (!test::visible(s, i, k, Eigen::Isometry3d::Identity(), &px)) return {};
    v.push_back({static_cast<int>(k), px + noise * Eigen::Vector2d(g(rng), g(rng))});
  }
  return v;
}

void check_exact_and_noisy(const test::SyntheticScene& s, const std::vector<std::size_t>& cams,
                           double max_mean_error_m) {
  const auto pinholes = make_pinhole_cameras(s.rig);
  std::mt19937_64 rng(11);
  int exact = 0, noisy = 0;
  double sum_err = 0;
  for (std::size_t i = 0; i < s.X_ref.size(); ++i) {
    const auto v = views_of(s, i, cams, 0.0, rng);
    if (v.empty()) continue;
    const Triangulation t = triangulate(pinholes, v);
    ASSERT_TRUE(t.ok()) << to_string(t.status);
    EXPECT_LT((t.X_rig - s.X_ref[i]).norm(), 1e-9);
    EXPECT_LT(t.max_reprojection_px, 1e-6);
    EXPECT_EQ(t.num_views, static_cast<int>(cams.size()));
    EXPECT_GT(t.angle_deg, 2.0);
    ++exact;

    const auto vn = views_of(s, i, cams, 0.3, rng);
    const Triangulation tn = triangulate(pinholes, vn);
    if (!tn.ok()) {
      // Only the 1.5 px gate may reject a 0.3 px-noise point (a > 4.5 sigma draw).
      EXPECT_EQ(tn.status, TriangulationStatus::reprojection_error);
      continue;
    }
    sum_err += (tn.X_rig - s.X_ref[i]).norm();
    ++noisy;
  }
  ASSERT_GT(exact, 10);
  ASSERT_GT(noisy, 10);
  EXPECT_LT(sum_err / noisy, max_mean_error_m);
}

TEST(Triangulation, Pet4TwoThreeFourViews) {
  const auto s = test::make_pet4_scene(300, 21);
  // 12 deg pair at 600 mm, f 3000: depth sigma ~ 0.3 px / 3000 * 0.6 m / sin 12 deg ~ 0.3 mm.
  check_exact_and_noisy(s, {0, 1}, 0.5e-3);
  check_exact_and_noisy(s, {0, 1, 2}, 0.3e-3);
  check_exact_and_noisy(s, {0, 1, 2, 3}, 0.2e-3);
}

TEST(Triangulation, Mri2TwoViews) {
  const auto s = test::make_mri2_scene(300, 22);
  check_exact_and_noisy(s, {0, 1}, 0.35e-3);
}

TEST(Triangulation, RigOverloadAndReprojectionErrors) {
  const auto s = test::make_mri2_scene(50, 23);
  std::mt19937_64 rng(1);
  for (std::size_t i = 0; i < s.X_ref.size(); ++i) {
    auto v = views_of(s, i, {0, 1}, 0.0, rng);
    if (v.empty()) continue;
    // A mismatch across the (near-horizontal) epipolar lines: the error is shared between the
    // views but stays > 1.5 px (a shift along the lines would only change the depth).
    v[1].ideal_px.y() += 6.0;
    const Triangulation t = triangulate(s.rig, v);
    EXPECT_EQ(t.status, TriangulationStatus::reprojection_error);
    EXPECT_GT(t.max_reprojection_px, 1.5);
    EXPECT_DOUBLE_EQ(t.max_reprojection_px, std::max(t.reprojection_px[0], t.reprojection_px[1]));
    TriangulationOptions loose;
    loose.max_reprojection_px = 10;
    EXPECT_TRUE(triangulate(s.rig, v, loose).ok());
    return;
  }
  FAIL() << "no landmark seen by both cameras";
}

TEST(Triangulation, CheiralityFailureBehindCamera) {
  const auto s = test::make_pet4_scene(1, 24);
  const auto pin = make_pinhole_cameras(s.rig);
  // A point behind camera 1 (negative depth) still has a well-defined pinhole projection; the
  // linear solution reproduces it exactly, so only the depth check can reject it.
  const Eigen::Vector3d X = pin[1].center_rig - 0.3 * pin[1].R_cam_rig.row(2).transpose() +
                            Eigen::Vector3d(0.01, 0.02, 0);
  std::vector<ViewObservation> v;
  for (int k : {0, 1}) v.push_back({k, pin[static_cast<std::size_t>(k)].project(
                                           pin[static_cast<std::size_t>(k)].to_cam(X))});
  ASSERT_LT(pin[1].to_cam(X).z(), 0);
  const Triangulation t = triangulate(pin, v);
  EXPECT_EQ(t.status, TriangulationStatus::behind_camera);
}

TEST(Triangulation, SmallAngleRejected) {
  const auto s = test::make_mri2_scene(1, 25);
  const auto pin = make_pinhole_cameras(s.rig);
  // 5 m in front of the 50 mm baseline: rays meet at ~0.6 deg.
  const Eigen::Vector3d mid = 0.5 * (pin[0].center_rig + pin[1].center_rig);
  const Eigen::Vector3d fwd =
      (pin[0].R_cam_rig.row(2) + pin[1].R_cam_rig.row(2)).transpose().normalized();
  const Eigen::Vector3d X = mid + 5.0 * fwd;
  std::vector<ViewObservation> v;
  for (int k : {0, 1}) v.push_back({k, pin[static_cast<std::size_t>(k)].project(
                                           pin[static_cast<std::size_t>(k)].to_cam(X))});
  const Triangulation t = triangulate(pin, v);
  EXPECT_EQ(t.status, TriangulationStatus::small_angle);
  EXPECT_NEAR(t.angle_deg, 0.57, 0.05);
  EXPECT_LT((t.X_rig - X).norm(), 1e-6);
  TriangulationOptions o;
  o.min_angle_deg = 0.5;
  EXPECT_TRUE(triangulate(pin, v, o).ok());
}

TEST(Triangulation, InvalidInputs) {
  const auto s = test::make_pet4_scene(1, 26);
  const auto pin = make_pinhole_cameras(s.rig);
  const std::vector<ViewObservation> one{{0, {600, 500}}};
  EXPECT_EQ(triangulate(pin, one).status, TriangulationStatus::too_few_views);
  const std::vector<ViewObservation> dup{{0, {600, 500}}, {0, {610, 500}}};
  EXPECT_EQ(triangulate(pin, dup).status, TriangulationStatus::invalid_camera);
  const std::vector<ViewObservation> bad{{0, {600, 500}}, {7, {610, 500}}};
  EXPECT_EQ(triangulate(pin, bad).status, TriangulationStatus::invalid_camera);
}

}  // namespace
}  // namespace headtrack::estimation
