// Gauss-Newton pose solve: exact recovery with 30 % gross outliers on pet4/mri2-like rigs,
// accuracy and covariance consistency with 0.5 px noise, failure reasons.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>

#include "pipeline/estimation/pose_solver.hpp"
#include "pipeline/estimation/se3.hpp"
#include "synthetic_rig.hpp"

namespace headtrack::estimation {
namespace {

using test::motion_about;

struct Case {
  test::SyntheticScene scene;
  Eigen::Isometry3d M_true;
  Eigen::Isometry3d M_init;
};

Case pet4_case() {
  Case c{test::make_pet4_scene(120, 31), {}, {}};
  c.M_true = motion_about(c.scene.head_center, Eigen::Vector3d(0.05, -0.08, 0.03),
                          Eigen::Vector3d(0.008, -0.005, 0.01));
  // Prediction error of a few degrees / mm.
  c.M_init = motion_about(c.scene.head_center, Eigen::Vector3d(-0.02, 0.03, 0.01),
                          Eigen::Vector3d(-0.004, 0.003, 0.005)) * c.M_true;
  return c;
}

Case mri2_case() {
  Case c{test::make_mri2_scene(250, 32), {}, {}};
  c.M_true = motion_about(c.scene.head_center, Eigen::Vector3d(0.03, 0.06, -0.02),
                          Eigen::Vector3d(0.004, 0.003, -0.003));
  c.M_init = motion_about(c.scene.head_center, Eigen::Vector3d(0.01, -0.015, 0.01),
                          Eigen::Vector3d(0.002, -0.001, 0.002)) * c.M_true;
  return c;
}

// Translation error at the head centre: the rig origin (camera 0) is 90-600 mm away, where a
// tiny rotation error alone would read as a translation error.
double head_error_m(const Case& c, const Eigen::Isometry3d& M) {
  return (M * c.scene.head_center - c.M_true * c.scene.head_center).norm();
}

void check_exact_with_outliers(const Case& c) {
  const auto data = test::make_correspondences(c.scene, c.M_true, 200, 0.0, 0.3, 41);
  ASSERT_GE(data.corr.size(), 150u);
  const PoseSolution sol = solve_pose(c.scene.rig, data.corr, c.M_init);
  ASSERT_TRUE(sol.ok()) << to_string(sol.status);
  EXPECT_LT(test::rotation_error_rad(sol.M, c.M_true), 1e-6);
  EXPECT_LT((sol.M.translation() - c.M_true.translation()).norm(), 1e-6);
  for (std::size_t i = 0; i < data.corr.size(); ++i)
    EXPECT_EQ(sol.inliers[i], data.is_outlier[i] ? 0 : 1) << "correspondence " << i;
  int expected_inliers = 0;
  for (auto o : data.is_outlier) expected_inliers += o ? 0 : 1;
  EXPECT_EQ(sol.num_inliers, expected_inliers);
  EXPECT_LT(sol.rms_px, 1e-6);
  EXPECT_TRUE(sol.converged);
  EXPECT_LE(sol.iterations, 10);
  EXPECT_FALSE(sol.ill_conditioned) << sol.condition_number;
  EXPECT_FALSE(sol.insufficient_points);
}

TEST(PoseSolver, Pet4ExactWith30PercentOutliers) { check_exact_with_outliers(pet4_case()); }
TEST(PoseSolver, Mri2ExactWith30PercentOutliers) { check_exact_with_outliers(mri2_case()); }

// The Python ancestor's variant: permanent rejection, per-view statistics, both tests from
// iteration 6, no floor, 10 iterations regardless.
TEST(PoseSolver, Pet4AncestorMode) {
  const Case c = pet4_case();
  const auto data = test::make_correspondences(c.scene, c.M_true, 200, 0.5, 0.3, 42);
  PoseSolverOptions o;
  o.readmit_outliers = false;
  o.per_camera_statistics = true;
  o.relative_test_in_absolute_stage = true;
  o.relative_floor_px = 0;
  o.early_absolute_stage = false;
  const PoseSolution sol = solve_pose(c.scene.rig, data.corr, c.M_init, o);
  ASSERT_TRUE(sol.ok());
  EXPECT_LT(test::rotation_error_rad(sol.M, c.M_true) * 180 / M_PI, 0.1);
  EXPECT_LT(head_error_m(c, sol.M), 0.1e-3);
  int true_inliers = 0;
  for (std::size_t i = 0; i < data.corr.size(); ++i) {
    if (data.is_outlier[i]) {
      EXPECT_EQ(sol.inliers[i], 0);
    } else {
      ++true_inliers;
    }
  }
  // Permanent z-score cuts of the Rayleigh-like residual tail lose a few good points.
  EXPECT_GE(sol.num_inliers, 0.9 * true_inliers);
  EXPECT_LE(sol.num_inliers, true_inliers);
}

TEST(PoseSolver, HuberWeightingOption) {
  const Case c = mri2_case();
  const auto data = test::make_correspondences(c.scene, c.M_true, 200, 0.0, 0.3, 43);
  PoseSolverOptions o;
  o.robust_loss = RobustLoss::huber;
  const PoseSolution sol = solve_pose(c.scene.rig, data.corr, c.M_init, o);
  ASSERT_TRUE(sol.ok());
  EXPECT_LT(test::rotation_error_rad(sol.M, c.M_true), 1e-6);
  o.robust_loss = RobustLoss::cauchy;
  EXPECT_LT(test::rotation_error_rad(solve_pose(c.scene.rig, data.corr, c.M_init, o).M, c.M_true),
            1e-6);
}

// Repeated noisy trials: accuracy, and the reported covariance against the empirical spread of
// the error in the same parametrisation (left perturbation about the pivot).
void check_noisy(const Case& c, double max_mm, double max_deg) {
  const auto cameras = make_pinhole_cameras(c.scene.rig);
  constexpr int kTrials = 200;
  PoseWorkspace ws;
  PoseSolution sol;
  std::vector<Vector6d> errors;
  Matrix6d mean_cov = Matrix6d::Zero();
  Eigen::Matrix3d mean_cov_head = Eigen::Matrix3d::Zero();
  double sum_mm = 0, sum_deg = 0;
  for (int t = 0; t < kTrials; ++t) {
    const auto data = test::make_correspondences(c.scene, c.M_true, 200, 0.5, 0.3,
                                                 1000 + static_cast<std::uint64_t>(t));
    solve_pose(cameras, data.corr, c.M_init, PoseSolverOptions{}, ws, sol);
    ASSERT_TRUE(sol.ok()) << to_string(sol.status);
    for (std::size_t i = 0; i < data.corr.size(); ++i)
      if (data.is_outlier[i]) { ASSERT_EQ(sol.inliers[i], 0); }
    sum_mm += head_error_m(c, sol.M) * 1e3;
    sum_deg += test::rotation_error_rad(sol.M, c.M_true) * 180.0 / M_PI;
    // delta with M_true = C exp(delta) C^-1 M_est, C = translation to the pivot.
    Eigen::Isometry3d C = Eigen::Isometry3d::Identity();
    C.translation() = sol.pivot_rig;
    const Eigen::Isometry3d D = C.inverse() * c.M_true * sol.M.inverse() * C;
    Vector6d e;
    e.head<3>() = so3_log(D.linear());
    e.tail<3>() = D.translation();
    errors.push_back(e);
    mean_cov += sol.covariance / kTrials;
    // Displacement error of the head centre: v + omega x (head - pivot).
    Eigen::Matrix<double, 3, 6> G;
    G << -skew(c.scene.head_center - sol.pivot_rig), Eigen::Matrix3d::Identity();
    mean_cov_head += G * sol.covariance * G.transpose() / kTrials;
  }
  const double mean_mm = sum_mm / kTrials, mean_deg = sum_deg / kTrials;
  EXPECT_LT(mean_mm, max_mm);
  EXPECT_LT(mean_deg, max_deg);
  // The solver is efficient: the mean error norm stays below the RMS error the covariance (the
  // Cramer-Rao bound for Gaussian pixel noise) predicts, sqrt(trace).
  EXPECT_LT(mean_deg, 1.2 * std::sqrt(mean_cov.topLeftCorner<3, 3>().trace()) * 180.0 / M_PI);
  EXPECT_LT(mean_mm, 1.2 * std::sqrt(mean_cov_head.trace()) * 1e3);
  Vector6d mean = Vector6d::Zero();
  for (const auto& e : errors) mean += e / kTrials;
  Matrix6d emp = Matrix6d::Zero();
  for (const auto& e : errors) emp += (e - mean) * (e - mean).transpose() / (kTrials - 1);
  for (int k = 0; k < 6; ++k) {
    const double ratio = std::sqrt(mean_cov(k, k) / emp(k, k));
    EXPECT_GT(ratio, 0.5) << "component " << k;
    EXPECT_LT(ratio, 2.0) << "component " << k;
  }
}

// 0.5 px noise, ~140 inliers. Measured mean errors: pet4 0.038 mm / 0.028 deg, mri2 0.070 mm /
// 0.054 deg, matching the covariance (pet4 sigma of the rotation about the vertical axis
// 0.026 deg: with a 24 deg field of view, rotation about an image-plane axis is nearly
// confounded with translation, and only the pairs' baselines separate them). 0.01 deg would
// need ~8x the correspondences.
TEST(PoseSolver, Pet4NoisyAccuracyAndCovariance) { check_noisy(pet4_case(), 0.05, 0.04); }
TEST(PoseSolver, Mri2NoisyAccuracyAndCovariance) { check_noisy(mri2_case(), 0.1, 0.08); }

// Mixed precision, as after patch refinement: a third of the observations are template-aligned
// (0.1 px), the rest detector positions (0.8 px). Weighted by 1/sigma^2 the solve is several
// times more accurate than treating them alike, and its covariance still describes its error.
TEST(PoseSolver, WeightsFollowMeasurementPrecision) {
  const Case c = mri2_case();
  const auto cameras = make_pinhole_cameras(c.scene.rig);
  constexpr int kTrials = 150;
  PoseWorkspace ws;
  PoseSolution sol;
  double sum2_plain = 0, sum2_weighted = 0, predicted2 = 0;
  for (int t = 0; t < kTrials; ++t) {
    auto data = test::make_correspondences(c.scene, c.M_true, 200, 0.0, 0.0,
                                           5000 + static_cast<std::uint64_t>(t));
    std::mt19937_64 rng(77 + static_cast<std::uint64_t>(t));
    std::normal_distribution<double> gauss(0.0, 1.0);
    for (std::size_t i = 0; i < data.corr.size(); ++i) {
      const double sigma = i % 3 == 0 ? 0.1 : 0.8;
      data.corr[i].ideal_px += sigma * Eigen::Vector2d(gauss(rng), gauss(rng));
      data.corr[i].weight = 1.0 / (sigma * sigma);
    }
    solve_pose(cameras, data.corr, c.M_init, PoseSolverOptions{}, ws, sol);
    ASSERT_TRUE(sol.ok());
    sum2_weighted += std::pow(head_error_m(c, sol.M) * 1e3, 2);
    Eigen::Matrix<double, 3, 6> G;
    G << -skew(c.scene.head_center - sol.pivot_rig), Eigen::Matrix3d::Identity();
    predicted2 += (G * sol.covariance * G.transpose()).trace() * 1e6;
    for (auto& k : data.corr) k.weight = 1.0;
    solve_pose(cameras, data.corr, c.M_init, PoseSolverOptions{}, ws, sol);
    ASSERT_TRUE(sol.ok());
    sum2_plain += std::pow(head_error_m(c, sol.M) * 1e3, 2);
  }
  const double rms_weighted = std::sqrt(sum2_weighted / kTrials);
  const double rms_plain = std::sqrt(sum2_plain / kTrials);
  const double rms_predicted = std::sqrt(predicted2 / kTrials);
  std::printf("head centre error: weighted %.4f mm, unweighted %.4f mm, predicted %.4f mm\n",
              rms_weighted, rms_plain, rms_predicted);
  EXPECT_LT(rms_weighted, 0.6 * rms_plain);
  EXPECT_GT(rms_predicted, 0.6 * rms_weighted);
  EXPECT_LT(rms_predicted, 1.6 * rms_weighted);
}

// weighted_huber_px: a few observations (1 in 40) weighted as 0.05 px precise but 1.5 px off (inside the
// 2 px threshold, so never rejected) pull the plain weighted solve; Huber on sqrt(w) * |r| lets
// the rest decide.
TEST(PoseSolver, WeightedHuberTamesOverconfidentObservations) {
  const Case c = mri2_case();
  const auto cameras = make_pinhole_cameras(c.scene.rig);
  auto data = test::make_correspondences(c.scene, c.M_true, 200, 0.0, 0.0, 6100);
  std::mt19937_64 rng(91);
  std::normal_distribution<double> gauss(0.0, 1.0);
  for (std::size_t i = 0; i < data.corr.size(); ++i) {
    const bool biased = i % 40 == 0;
    data.corr[i].ideal_px += biased ? Eigen::Vector2d(1.5, 0.0) : 0.3 * Eigen::Vector2d(gauss(rng), gauss(rng));
    data.corr[i].weight = biased ? 100.0 : 1.0;
  }
  PoseWorkspace ws;
  PoseSolution plain, huber;
  solve_pose(cameras, data.corr, c.M_init, PoseSolverOptions{}, ws, plain);
  PoseSolverOptions o;
  o.weighted_huber_px = 3.0;
  solve_pose(cameras, data.corr, c.M_init, o, ws, huber);
  ASSERT_TRUE(plain.ok() && huber.ok());
  const double e_plain = head_error_m(c, plain.M) * 1e3, e_huber = head_error_m(c, huber.M) * 1e3;
  std::printf("head centre error: plain %.4f mm, weighted Huber %.4f mm\n", e_plain, e_huber);
  EXPECT_LT(e_huber, 0.75 * e_plain);  // measured 0.116 -> 0.076 mm
}

TEST(PoseSolver, RejectsNonPositiveWeights) {
  const Case c = pet4_case();
  auto data = test::make_correspondences(c.scene, c.M_true, 50, 0.0, 0.0, 9);
  data.corr[3].weight = 0;
  EXPECT_EQ(solve_pose(c.scene.rig, data.corr, c.M_init).status, PoseStatus::invalid_input);
  data.corr[3].weight = std::nan("");
  EXPECT_EQ(solve_pose(c.scene.rig, data.corr, c.M_init).status, PoseStatus::invalid_input);
}

TEST(PoseSolver, FailureReasonsAndPointFloor) {
  const Case c = pet4_case();
  const auto data = test::make_correspondences(c.scene, c.M_true, 200, 0.0, 0.0, 44);
  std::vector<Correspondence> two(data.corr.begin(), data.corr.begin() + 2);
  PoseSolution sol = solve_pose(c.scene.rig, two, c.M_init);
  EXPECT_EQ(sol.status, PoseStatus::too_few_correspondences);
  EXPECT_TRUE(sol.M.isApprox(c.M_init));

  // 4 exact correspondences from a close start: solved, flagged as few.
  std::vector<Correspondence> four(data.corr.begin(), data.corr.begin() + 4);
  const Eigen::Isometry3d near_init =
      motion_about(c.scene.head_center, Eigen::Vector3d(0.001, 0, 0), Eigen::Vector3d::Zero()) *
      c.M_true;
  sol = solve_pose(c.scene.rig, four, near_init);
  ASSERT_TRUE(sol.ok()) << to_string(sol.status);
  EXPECT_TRUE(sol.insufficient_points);
  EXPECT_EQ(sol.num_inliers, 4);

  std::vector<Correspondence> bad = four;
  bad[0].camera = 9;
  EXPECT_EQ(solve_pose(c.scene.rig, bad, c.M_init).status, PoseStatus::invalid_input);

  // All but 2 correspondences gross: fewer than 3 inliers survive.
  auto gross = test::make_correspondences(c.scene, c.M_true, 60, 0.0, 0.0, 45).corr;
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(-300, 300);
  for (std::size_t i = 2; i < gross.size(); ++i) gross[i].ideal_px += Eigen::Vector2d(u(rng), u(rng));
  sol = solve_pose(c.scene.rig, gross, c.M_true);
  EXPECT_EQ(sol.status, PoseStatus::too_few_inliers);
  EXPECT_TRUE(sol.M.isApprox(c.M_true));
}

TEST(PoseSolver, CollinearLandmarksAreIllConditioned) {
  const auto s = test::make_pet4_scene(1, 46);
  std::vector<Correspondence> corr;
  // Points on a line through the head: rotation about that line is unobservable.
  for (int i = 0; i < 20; ++i) {
    const Eigen::Vector3d X = s.head_center + Eigen::Vector3d(0.05, 0.03, 0.0) * (i - 10) / 10.0;
    for (int k = 0; k < 4; ++k) {
      const CameraModel& cam = s.rig.cameras[static_cast<std::size_t>(k)];
      const Eigen::Vector3d P = cam.T_rig_cam.inverse() * X;
      corr.push_back({k, {cam.fu * P.x() / P.z() + cam.cu, cam.fv * P.y() / P.z() + cam.cv}, X, i});
    }
  }
  const PoseSolution sol = solve_pose(s.rig, corr, Eigen::Isometry3d::Identity());
  EXPECT_TRUE(sol.ill_conditioned) << to_string(sol.status) << " " << sol.condition_number;
}

}  // namespace
}  // namespace headtrack::estimation
