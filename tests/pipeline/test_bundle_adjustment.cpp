// Bundle adjustment: exact recovery of perturbed poses and points from exact observations, a
// drifted map pulled back towards the truth under pixel noise, robustness to gross outliers, and
// no change without a fixed pose to hold the gauge.
#include <gtest/gtest.h>

#include <bit>
#include <random>

#include "pipeline/estimation/bundle_adjustment.hpp"
#include "synthetic_rig.hpp"

namespace headtrack::estimation {
namespace {

using test::motion_about;

struct Scenario {
  test::SyntheticScene scene;
  std::vector<PinholeCamera> cameras;
  std::vector<Eigen::Isometry3d> M_true;  // [0] = identity, the reference
  BundleProblem problem;                  // observations of the truth, start = truth
};

// mri2-like stereo pair; the head moves a few mm and degrees over `poses` frames.
Scenario make_scenario(int poses, double noise_px, double outlier_fraction, std::uint64_t seed) {
  Scenario s{test::make_mri2_scene(300, seed), {}, {}, {}};
  s.cameras = make_pinhole_cameras(s.scene.rig);
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> gauss(0.0, 1.0);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  for (int i = 0; i < poses; ++i) {
    const double a = double(i) / std::max(1, poses - 1);
    s.M_true.push_back(motion_about(s.scene.head_center, Eigen::Vector3d(0.0, 0.06 * a, 0.02 * a),
                                    Eigen::Vector3d(0.002 * a, 0.006 * a, -0.001 * a)));
  }
  s.problem.poses = s.M_true;
  s.problem.fixed.assign(size_t(poses), 0);
  s.problem.fixed[0] = 1;
  s.problem.points = s.scene.X_ref;
  for (int i = 0; i < poses; ++i) {
    for (size_t j = 0; j < s.scene.X_ref.size(); ++j) {
      for (size_t k = 0; k < s.scene.rig.cameras.size(); ++k) {
        Eigen::Vector2d px;
        if (!test::visible(s.scene, j, k, s.M_true[size_t(i)], &px)) continue;
        if (unit(rng) < outlier_fraction) {
          const double mag = 20.0 + 180.0 * unit(rng), ang = 2 * M_PI * unit(rng);
          px += mag * Eigen::Vector2d(std::cos(ang), std::sin(ang));
        } else {
          px += noise_px * Eigen::Vector2d(gauss(rng), gauss(rng));
        }
        s.problem.observations.push_back({i, int(j), int(k), px, 1.0});
      }
    }
  }
  return s;
}

// The map error a tracker leaves: each free pose off by a small motion, and the points first
// seen there carried along with it.
void perturb(Scenario& s, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> gauss(0.0, 1.0);
  for (size_t i = 1; i < s.problem.poses.size(); ++i)
    s.problem.poses[i] = motion_about(s.scene.head_center, 0.002 * Eigen::Vector3d(gauss(rng), gauss(rng), gauss(rng)),
                                      0.0005 * Eigen::Vector3d(gauss(rng), gauss(rng), gauss(rng))) *
                         s.problem.poses[i];
  for (auto& X : s.problem.points) X += 0.0003 * Eigen::Vector3d(gauss(rng), gauss(rng), gauss(rng));
}

// Over the points two cameras see (the rest stay as perturbed).
double point_rms_m(const Scenario& s) {
  std::vector<unsigned> cameras(s.problem.points.size(), 0);  // bit per camera
  for (const auto& o : s.problem.observations)
    if (o.point >= 0 && size_t(o.point) < cameras.size()) cameras[size_t(o.point)] |= 1u << o.camera;
  double sum = 0;
  int n = 0;
  for (size_t j = 0; j < s.problem.points.size(); ++j) {
    if (std::popcount(cameras[j]) < 2) continue;
    sum += (s.problem.points[j] - s.scene.X_ref[j]).squaredNorm();
    ++n;
  }
  return std::sqrt(sum / std::max(n, 1));
}

double pose_error_m(const Scenario& s) {  // worst head-centre displacement error
  double worst = 0;
  for (size_t i = 0; i < s.problem.poses.size(); ++i)
    worst = std::max(worst, (s.problem.poses[i] * s.scene.head_center - s.M_true[i] * s.scene.head_center).norm());
  return worst;
}

TEST(BundleAdjustment, RecoversExactPosesAndPoints) {
  Scenario s = make_scenario(6, 0.0, 0.0, 11);
  perturb(s, 12);
  ASSERT_GT(point_rms_m(s), 2e-4);
  ASSERT_GT(pose_error_m(s), 5e-4);
  BundleOptions o;
  o.max_iterations = 20;
  const BundleSummary r = bundle_adjust(s.cameras, s.problem, o);
  ASSERT_TRUE(r.ok);
  EXPECT_GT(r.initial_rms_px, 1.0);
  EXPECT_LT(r.final_rms_px, 1e-6);
  EXPECT_LT(point_rms_m(s), 1e-8);
  EXPECT_LT(pose_error_m(s), 1e-8);
  EXPECT_TRUE(s.problem.poses[0].isApprox(Eigen::Isometry3d::Identity()));  // the fixed one stays
}

TEST(BundleAdjustment, NoisyMapComesBackTowardsTheTruth) {
  Scenario s = make_scenario(8, 0.3, 0.0, 21);
  perturb(s, 22);
  const double points_before = point_rms_m(s), poses_before = pose_error_m(s);
  BundleOptions o;
  o.max_iterations = 10;
  const BundleSummary r = bundle_adjust(s.cameras, s.problem, o);
  ASSERT_TRUE(r.ok);
  EXPECT_LT(r.final_rms_px, 0.45);  // the noise: 0.3 px per axis, 0.42 px as a 2D distance
  EXPECT_LT(point_rms_m(s), 0.5 * points_before);
  EXPECT_LT(pose_error_m(s), 0.25 * poses_before);
  EXPECT_LT(pose_error_m(s), 2e-4);  // at the head centre, ~100 mm behind the landmarks
}

TEST(BundleAdjustment, GrossOutliersDoNotDragTheMap) {
  Scenario s = make_scenario(8, 0.0, 0.05, 31);
  perturb(s, 32);
  BundleOptions o;
  o.max_iterations = 20;
  const double points_before = point_rms_m(s), poses_before = pose_error_m(s);
  ASSERT_TRUE(bundle_adjust(s.cameras, s.problem, o).ok);
  // Huber bounds, not removes, an outlier's pull; with 5 % at 20-200 px it stays well below what
  // the perturbation put in.
  EXPECT_LT(pose_error_m(s), 0.2 * poses_before);
  EXPECT_LT(pose_error_m(s), 2e-4);
  EXPECT_LT(point_rms_m(s), 0.75 * points_before);
}

TEST(BundleAdjustment, FixedPointsHoldStillAndPlaceThePoses) {
  Scenario s = make_scenario(6, 0.0, 0.0, 61);
  perturb(s, 62);
  // The first half of the points is known exactly and held; with them no pose need be fixed.
  s.problem.fixed.assign(s.problem.poses.size(), 0);
  s.problem.fixed_points.assign(s.problem.points.size(), 0);
  for (size_t j = 0; j < s.problem.points.size() / 2; ++j) {
    s.problem.points[j] = s.scene.X_ref[j];
    s.problem.fixed_points[j] = 1;
  }
  BundleOptions o;
  o.max_iterations = 20;
  ASSERT_TRUE(bundle_adjust(s.cameras, s.problem, o).ok);
  for (size_t j = 0; j < s.problem.points.size() / 2; ++j) EXPECT_EQ(s.problem.points[j], s.scene.X_ref[j]);
  EXPECT_LT(point_rms_m(s), 1e-8);
  EXPECT_LT(pose_error_m(s), 1e-8);
}

TEST(BundleAdjustment, NothingFixedChangesNothing) {
  Scenario s = make_scenario(4, 0.0, 0.0, 41);
  perturb(s, 42);
  s.problem.fixed.assign(s.problem.poses.size(), 0);
  const auto poses = s.problem.poses;
  const auto points = s.problem.points;
  EXPECT_FALSE(bundle_adjust(s.cameras, s.problem).ok);
  for (size_t i = 0; i < poses.size(); ++i) EXPECT_TRUE(s.problem.poses[i].isApprox(poses[i]));
  for (size_t j = 0; j < points.size(); ++j) EXPECT_EQ(s.problem.points[j], points[j]);
}

TEST(BundleAdjustment, IgnoresInvalidObservations) {
  Scenario s = make_scenario(3, 0.0, 0.0, 51);
  s.problem.observations.push_back({7, 0, 0, {1, 1}, 1.0});   // no such pose
  s.problem.observations.push_back({1, 9999, 0, {1, 1}, 1.0});  // no such point
  s.problem.observations.push_back({1, 0, 5, {1, 1}, 1.0});   // no such camera
  s.problem.observations.push_back({1, 0, 0, {NAN, 1}, 1.0});
  perturb(s, 52);
  BundleOptions o;
  o.max_iterations = 20;
  ASSERT_TRUE(bundle_adjust(s.cameras, s.problem, o).ok);
  EXPECT_LT(pose_error_m(s), 1e-8);
}

}  // namespace
}  // namespace headtrack::estimation
