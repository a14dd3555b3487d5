// Horn's absolute orientation, 3D-3D RANSAC and multi-camera P3P-RANSAC re-initialisation.
#include <gtest/gtest.h>

#include <random>

#include "pipeline/estimation/ransac.hpp"
#include "synthetic_rig.hpp"

namespace headtrack::estimation {
namespace {

using test::motion_about;

std::vector<Eigen::Vector3d> random_points(int n, double scale, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-scale, scale);
  std::vector<Eigen::Vector3d> p;
  for (int i = 0; i < n; ++i) p.emplace_back(u(rng), u(rng), 0.6 + u(rng));
  return p;
}

TEST(Horn, RecoversKnownTransformExactly) {
  const auto src = random_points(20, 0.1, 51);
  const Eigen::Isometry3d T = motion_about(Eigen::Vector3d(0, 0, 0.6),
                                           Eigen::Vector3d(0.3, -1.2, 0.7), Eigen::Vector3d(0.05, -0.2, 0.1));
  std::vector<Eigen::Vector3d> dst;
  for (const auto& p : src) dst.push_back(T * p);
  const auto R = horn_align(src, dst);
  ASSERT_TRUE(R.ok()) << R.error().message;
  EXPECT_LT((R->matrix() - T.matrix()).norm(), 1e-12);

  // Weights: a zero-weight gross outlier has no influence.
  auto dst2 = dst;
  dst2[3] += Eigen::Vector3d(1, 1, 1);
  std::vector<double> w(src.size(), 2.0);
  w[3] = 0;
  const auto Rw = horn_align(src, dst2, w);
  ASSERT_TRUE(Rw.ok());
  EXPECT_LT((Rw->matrix() - T.matrix()).norm(), 1e-12);

  // Minimal case and the 180 deg rotation.
  const Eigen::Isometry3d flip = motion_about(Eigen::Vector3d::Zero(),
                                              Eigen::Vector3d(0, M_PI, 0), Eigen::Vector3d(1, 2, 3));
  std::vector<Eigen::Vector3d> s3(src.begin(), src.begin() + 3), d3;
  for (const auto& p : s3) d3.push_back(flip * p);
  const auto R3 = horn_align(s3, d3);
  ASSERT_TRUE(R3.ok());
  EXPECT_LT((R3->matrix() - flip.matrix()).norm(), 1e-10);
}

TEST(Horn, RejectsDegenerateInput) {
  std::vector<Eigen::Vector3d> line, two;
  for (int i = 0; i < 5; ++i) line.emplace_back(0.01 * i, 0.02 * i, 0.6);
  EXPECT_FALSE(horn_align(line, line).ok());
  two.assign(line.begin(), line.begin() + 2);
  EXPECT_FALSE(horn_align(two, two).ok());
  const auto p = random_points(5, 0.1, 52);
  EXPECT_FALSE(horn_align(p, two).ok());
  const std::vector<double> neg{1, 1, -1, 1, 1};
  EXPECT_FALSE(horn_align(p, p, neg).ok());
}

TEST(RigidRansac, RecoversMotionWithOutliers) {
  const auto X_ref = random_points(100, 0.08, 53);
  const Eigen::Isometry3d M = motion_about(Eigen::Vector3d(0, 0, 0.6),
                                           Eigen::Vector3d(0.2, 0.1, -0.25), Eigen::Vector3d(0.02, 0.01, -0.03));
  std::mt19937_64 rng(54);
  std::normal_distribution<double> g(0, 0.0003);  // 0.3 mm triangulation noise
  std::uniform_real_distribution<double> u(-0.05, 0.05);
  std::vector<Eigen::Vector3d> X_now;
  std::vector<std::uint8_t> outlier(X_ref.size(), 0);
  for (std::size_t i = 0; i < X_ref.size(); ++i) {
    Eigen::Vector3d p = M * X_ref[i] + Eigen::Vector3d(g(rng), g(rng), g(rng));
    if (i % 5 < 2) {  // 40 % wrong database matches
      Eigen::Vector3d off(u(rng), u(rng), u(rng));
      if (off.norm() < 0.01) off = off.normalized() * 0.01;
      p += off;
      outlier[i] = 1;
    }
    X_now.push_back(p);
  }
  const RigidRansacResult r = ransac_rigid_3d(X_ref, X_now);
  ASSERT_TRUE(r.ok()) << to_string(r.status);
  EXPECT_LT(test::rotation_error_rad(r.M, M) * 180 / M_PI, 0.1);
  EXPECT_LT((r.M * Eigen::Vector3d(0, 0, 0.6) - M * Eigen::Vector3d(0, 0, 0.6)).norm(), 0.3e-3);
  for (std::size_t i = 0; i < X_ref.size(); ++i)
    if (outlier[i]) { EXPECT_EQ(r.inliers[i], 0) << i; }
  EXPECT_GE(r.num_inliers, 58);
  EXPECT_LT(r.rms_m, 1e-3);
  EXPECT_LT(r.iterations, 1000);

  // Deterministic for a seed.
  const RigidRansacResult again = ransac_rigid_3d(X_ref, X_now);
  EXPECT_EQ(again.iterations, r.iterations);
  EXPECT_TRUE(again.M.isApprox(r.M, 0));
}

TEST(PnpRansac, RecoversLargeMotionWith50PercentOutliers) {
  const auto s = test::make_pet4_scene(150, 55);
  // 20 deg about the head centre and 30 mm.
  const Eigen::Vector3d axis = Eigen::Vector3d(0.3, 1.0, 0.2).normalized();
  const Eigen::Isometry3d M = motion_about(s.head_center, axis * (20.0 * M_PI / 180.0),
                                           Eigen::Vector3d(0.03, -0.01, 0.02).normalized() * 0.03);
  const auto data = test::make_correspondences(s, M, 200, 0.0, 0.5, 56);
  ASSERT_GE(data.corr.size(), 120u);
  const auto cameras = make_pinhole_cameras(s.rig);
  // The bad initial guess (identity = "no motion") is offered as a hint and must be overruled.
  const PnpRansacResult r = ransac_pnp(cameras, data.corr, {}, Eigen::Isometry3d::Identity());
  ASSERT_TRUE(r.ok()) << to_string(r.status);
  EXPECT_TRUE(r.refined);
  EXPECT_LT(test::rotation_error_rad(r.M, M), 1e-6);
  EXPECT_LT((r.M.translation() - M.translation()).norm(), 1e-6);
  for (std::size_t i = 0; i < data.corr.size(); ++i)
    EXPECT_EQ(r.inliers[i], data.is_outlier[i] ? 0 : 1) << i;
  EXPECT_LT(r.iterations, 1000);

  // Hand-over to the per-frame solver: started at RANSAC's result it stays there.
  const PoseSolution sol = solve_pose(cameras, data.corr, r.M);
  ASSERT_TRUE(sol.ok());
  EXPECT_LT(test::rotation_error_rad(sol.M, M), 1e-6);

  const PnpRansacResult again = ransac_pnp(cameras, data.corr, {}, Eigen::Isometry3d::Identity());
  EXPECT_EQ(again.iterations, r.iterations);
  EXPECT_TRUE(again.M.isApprox(r.M, 0));
}

TEST(PnpRansac, NoisyMri2) {
  const auto s = test::make_mri2_scene(250, 57);
  const Eigen::Isometry3d M = motion_about(s.head_center, Eigen::Vector3d(0.1, -0.2, 0.05),
                                           Eigen::Vector3d(0.01, 0.005, -0.01));
  const auto data = test::make_correspondences(s, M, 200, 0.5, 0.5, 58);
  const PnpRansacResult r = ransac_pnp(make_pinhole_cameras(s.rig), data.corr);
  ASSERT_TRUE(r.ok()) << to_string(r.status);
  EXPECT_LT(test::rotation_error_rad(r.M, M) * 180 / M_PI, 0.1);
  EXPECT_LT((r.M * s.head_center - M * s.head_center).norm(), 0.5e-3);
  for (std::size_t i = 0; i < data.corr.size(); ++i)
    if (data.is_outlier[i]) { EXPECT_EQ(r.inliers[i], 0) << i; }
}

TEST(PnpRansac, TooFewCorrespondences) {
  const auto s = test::make_pet4_scene(3, 59);
  std::vector<Correspondence> corr{{0, {1, 1}, {0, 0, 0.6}, 0}, {1, {2, 2}, {0, 0.1, 0.6}, 1}};
  EXPECT_EQ(ransac_pnp(make_pinhole_cameras(s.rig), corr).status,
            RansacStatus::too_few_correspondences);
  EXPECT_EQ(ransac_iterations_needed(0.5, 3, 0.999, 1000), 52);
  EXPECT_EQ(ransac_iterations_needed(0.0, 3, 0.999, 1000), 1000);
}

}  // namespace
}  // namespace headtrack::estimation
