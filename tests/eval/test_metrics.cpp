// evaluate(): eq. 1 RMSE, re-referencing, matching, counts, per-DoF errors and jitter.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "eval_test_util.hpp"
#include "tools/eval/metrics.hpp"

namespace headtrack::eval {
namespace {

using test::head_cloud;
using test::kPeriod30Hz;
using test::kT0;
using test::make_gt;
using test::make_record;
using test::moving_head;
using test::records_from_gt;

Eigen::Isometry3d translation(const Eigen::Vector3d& t) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.translation() = t;
  return T;
}

Eigen::Isometry3d static_head(double) { return translation({0.01, -0.02, 0.6}); }

TEST(EvalMetrics, PerfectPosesGiveZeroErrorAndFullTracking) {
  const auto gt = make_gt(200, kPeriod30Hz, moving_head);
  const auto est = records_from_gt(gt);
  auto rep = evaluate(gt, est, head_cloud());
  ASSERT_TRUE(rep) << rep.error().message;
  EXPECT_EQ(rep->frames, 200);
  EXPECT_EQ(rep->tracked, 200);
  EXPECT_DOUBLE_EQ(rep->tracked_fraction, 1.0);
  EXPECT_EQ(rep->evaluated, 199);  // the reference frame is not an error sample
  EXPECT_EQ(rep->reference_frame, 0);
  ASSERT_TRUE(rep->rmse_global_mm);
  EXPECT_LT(*rep->rmse_global_mm, 1e-9);
  EXPECT_LT(*rep->rmse_mm.max, 1e-9);
  for (const auto& d : rep->per_dof) {
    ASSERT_TRUE(d.max_abs);
    EXPECT_LT(*d.max_abs, 1e-9);
  }
  EXPECT_LT(*rep->rotation_error_deg.max, 1e-6);
  EXPECT_TRUE(rep->warnings.empty());
}

TEST(EvalMetrics, ConstantTranslationErrorGivesItsRmse) {
  const auto gt = make_gt(100, kPeriod30Hz, moving_head);
  const Eigen::Vector3d err_m(0.0006, -0.0008, 0.0);  // |err| = 1 mm
  const auto est = records_from_gt(gt, 0, [&](size_t i, const Eigen::Isometry3d& M) {
    return i == 0 ? M : translation(err_m) * M;
  });
  auto rep = evaluate(gt, est, head_cloud());
  ASSERT_TRUE(rep) << rep.error().message;
  EXPECT_NEAR(*rep->rmse_global_mm, 1.0, 1e-9);
  EXPECT_NEAR(*rep->rmse_mm.mean, 1.0, 1e-9);
  EXPECT_NEAR(*rep->rmse_mm.sd, 0.0, 1e-9);
  EXPECT_NEAR(*rep->rmse_mm.p95, 1.0, 1e-9);
  EXPECT_NEAR(*rep->rmse_mm.max, 1.0, 1e-9);
  EXPECT_NEAR(*rep->per_dof[3].mean, 0.6, 1e-9);
  EXPECT_NEAR(*rep->per_dof[4].mean, -0.8, 1e-9);
  EXPECT_NEAR(*rep->per_dof[4].mean_abs, 0.8, 1e-9);
  EXPECT_NEAR(*rep->per_dof[5].max_abs, 0.0, 1e-9);
  EXPECT_NEAR(*rep->per_dof[0].max_abs, 0.0, 1e-9);
  EXPECT_NEAR(*rep->centroid_error_mm.mean, 1.0, 1e-9);
  // A constant bias is no jitter.
  EXPECT_NEAR(*rep->per_dof[3].jitter, 0.0, 1e-9);
}

// Rotation error theta about axis a through the cloud centroid c: each point moves by the chord
// |(R - I)(p - c)| = 2 sin(theta/2) |(p - c) x a|, so RMSE^2 = mean of its square.
TEST(EvalMetrics, RotationErrorAboutCentroidGivesAnalyticRmse) {
  const auto gt = make_gt(50, kPeriod30Hz, static_head);
  const auto cloud_head = head_cloud();
  Eigen::Vector3d c_head = Eigen::Vector3d::Zero();
  for (const auto& p : cloud_head) c_head += p;
  c_head /= static_cast<double>(cloud_head.size());
  const Eigen::Vector3d c_rig = gt[0].T_rig_head * c_head;

  const double theta = 0.5 * M_PI / 180.0;
  const Eigen::Vector3d axis = Eigen::Vector3d(1, 2, -0.5).normalized();
  const Eigen::Isometry3d E = translation(c_rig) *
                              make_isometry_rotvec(theta * axis, Eigen::Vector3d::Zero()) *
                              translation(-c_rig);
  const auto est = records_from_gt(
      gt, 0, [&](size_t i, const Eigen::Isometry3d& M) { return i == 0 ? M : E * M; });
  auto rep = evaluate(gt, est, cloud_head);
  ASSERT_TRUE(rep) << rep.error().message;

  double ss_exact = 0, ss_small = 0;
  for (const auto& p : cloud_head) {
    const Eigen::Vector3d r = p - c_head;  // the head is static and unrotated: rig = head + t
    ss_exact += std::pow(2.0 * std::sin(theta / 2.0) * r.cross(axis).norm(), 2);
    ss_small += (theta * axis).cross(r).squaredNorm();
  }
  const double n = static_cast<double>(cloud_head.size());
  const double expected_mm = 1000.0 * std::sqrt(ss_exact / n);
  EXPECT_NEAR(*rep->rmse_global_mm, expected_mm, 1e-9);
  EXPECT_NEAR(*rep->rmse_global_mm, 1000.0 * std::sqrt(ss_small / n), 1e-4 * expected_mm);
  EXPECT_GT(expected_mm, 0.1);  // a meaningful size for a 0.5° error on a brain
  EXPECT_NEAR(*rep->centroid_error_mm.max, 0.0, 1e-9);
  EXPECT_NEAR(*rep->rotation_error_deg.mean, 0.5, 1e-9);
}

TEST(EvalMetrics, RotationErrorAboutRigOriginMatchesPointwiseChord) {
  // The same check on a moving head and a rotation about the rig origin: P' - P = (R - I) q_j
  // with q_j the true current position of point j.
  const auto gt = make_gt(60, kPeriod30Hz, moving_head);
  const auto cloud_head = head_cloud();
  const double theta = 0.2 * M_PI / 180.0;
  const Eigen::Vector3d axis = Eigen::Vector3d::UnitY();
  const Eigen::Isometry3d E = make_isometry_rotvec(theta * axis, Eigen::Vector3d::Zero());
  const auto est = records_from_gt(
      gt, 0, [&](size_t i, const Eigen::Isometry3d& M) { return i == 0 ? M : E * M; });
  auto rep = evaluate(gt, est, cloud_head);
  ASSERT_TRUE(rep) << rep.error().message;
  for (const auto& f : rep->frames_eval) {
    if (!f.evaluated) continue;
    const size_t i = static_cast<size_t>(f.frame);
    double ss = 0;
    for (const auto& p : cloud_head) {
      const Eigen::Vector3d q = gt[i].T_rig_head * p;
      ss += std::pow(2.0 * std::sin(theta / 2.0) * q.cross(axis).norm(), 2);
    }
    EXPECT_NEAR(f.rmse_mm, 1000.0 * std::sqrt(ss / static_cast<double>(cloud_head.size())), 1e-9);
  }
}

TEST(EvalMetrics, LostFramesAreCountedNotAveraged) {
  const auto gt = make_gt(100, kPeriod30Hz, moving_head);
  auto est = records_from_gt(gt);
  for (size_t i = 10; i < 20; ++i) {
    est[i].status = PoseStatus::lost;
    est[i].t_mm = Eigen::Vector3d(1e6, 0, 0);  // garbage that must not leak into the errors
  }
  est[30].status = PoseStatus::suspect;
  auto rep = evaluate(gt, est, head_cloud());
  ASSERT_TRUE(rep) << rep.error().message;
  EXPECT_EQ(rep->lost, 10);
  EXPECT_EQ(rep->suspect, 1);
  EXPECT_EQ(rep->ok, 89);
  EXPECT_EQ(rep->tracked, 90);
  EXPECT_DOUBLE_EQ(rep->tracked_fraction, 0.9);
  EXPECT_DOUBLE_EQ(rep->suspect_fraction, 0.01);
  EXPECT_DOUBLE_EQ(rep->lost_fraction, 0.1);
  EXPECT_EQ(rep->evaluated, 89);
  EXPECT_LT(*rep->rmse_global_mm, 1e-9);
}

TEST(EvalMetrics, ReReferencesToFirstTrackedFrame) {
  const auto gt = make_gt(80, kPeriod30Hz, moving_head);
  // The tracker's own reference is an unknown pose X: its motions are M_gt(t) * X. Its first
  // five frames are lost, so both sequences must be re-referenced to frame 5.
  const Eigen::Isometry3d X = make_isometry_rotvec({0.05, -0.02, 0.1}, {0.01, 0.02, -0.03});
  auto est = records_from_gt(gt, 0, [&](size_t, const Eigen::Isometry3d& M) { return M * X; });
  for (size_t i = 0; i < 5; ++i) est[i].status = PoseStatus::lost;
  auto rep = evaluate(gt, est, head_cloud());
  ASSERT_TRUE(rep) << rep.error().message;
  EXPECT_EQ(rep->reference_frame, 5);
  EXPECT_EQ(rep->reference_t_ns, gt[5].t_ns);
  EXPECT_EQ(rep->evaluated, 74);
  EXPECT_LT(*rep->rmse_global_mm, 1e-9);
  EXPECT_TRUE(rep->frames_eval[5].reference);
  EXPECT_LT(rep->frames_eval[5].gt.norm(), 1e-9);
  EXPECT_LT(rep->frames_eval[5].est.norm(), 1e-9);
  // The head-frame cloud is placed by the GT pose at the new reference.
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  for (const auto& p : head_cloud()) c += gt[5].T_rig_head * p;
  c /= static_cast<double>(head_cloud().size());
  EXPECT_LT((rep->cloud_centroid_rig - c).norm(), 1e-12);
}

TEST(EvalMetrics, MissingFramesFromFrameNumberGaps) {
  const auto gt = make_gt(60, kPeriod30Hz, moving_head);
  auto est = records_from_gt(gt);
  est.erase(est.begin() + 20, est.begin() + 25);
  auto rep = evaluate(gt, est, head_cloud());
  ASSERT_TRUE(rep) << rep.error().message;
  EXPECT_EQ(rep->rows, 55);
  EXPECT_EQ(rep->missing, 5);
  EXPECT_EQ(rep->frames, 60);
  EXPECT_EQ(rep->tracked, 55);
  EXPECT_NEAR(rep->tracked_fraction, 55.0 / 60.0, 1e-12);
  EXPECT_EQ(rep->frames_eval[20].kind, FrameKind::missing);
  EXPECT_EQ(rep->frames_eval[20].frame, 20);
  EXPECT_EQ(rep->frames_eval[20].t_ns, gt[20].t_ns);
}

TEST(EvalMetrics, MissingFramesFromDatasetFrameSets) {
  const auto gt = make_gt(60, kPeriod30Hz, moving_head);
  auto est = records_from_gt(gt);
  est.pop_back();  // the last frame: invisible to frame-number gaps
  est.erase(est.begin() + 3);
  EvalOptions opt;
  for (const auto& s : gt) opt.expected_t_ns.push_back(s.t_ns);
  auto rep = evaluate(gt, est, head_cloud(), opt);
  ASSERT_TRUE(rep) << rep.error().message;
  EXPECT_EQ(rep->missing, 2);
  EXPECT_EQ(rep->frames, 60);
  EXPECT_EQ(rep->frames_eval.back().kind, FrameKind::missing);
  EXPECT_EQ(rep->frames_eval.back().frame, 59);  // the frame-set index
  EXPECT_EQ(rep->frames_eval[3].kind, FrameKind::missing);
  EXPECT_EQ(rep->frames_eval[3].frame, 3);
  EXPECT_TRUE(rep->warnings.empty());
}

TEST(EvalMetrics, GroundTruthLookupExactAndInterpolated) {
  // Constant angular velocity about a fixed axis and constant velocity: slerp + linear
  // interpolation are exact for it.
  auto screw = [](double t) {
    return make_isometry_rotvec(t * Eigen::Vector3d(0.1, -0.3, 0.2),
                                {0.02 * t, 0.01, 0.6 - 0.01 * t});
  };
  const auto gt = make_gt(50, 5'000'000, screw);  // 200 Hz
  EvalOptions opt;
  // 256 ns off a sample (EuRoC): that sample, untouched.
  const auto a = groundtruth_at(gt, gt[7].t_ns + 256, opt);
  ASSERT_TRUE(a);
  EXPECT_TRUE(a->isApprox(gt[7].T_rig_head, 0));
  // Between samples: interpolated.
  const int64_t t = gt[7].t_ns + 1'700'000;
  const auto b = groundtruth_at(gt, t, opt);
  ASSERT_TRUE(b);
  const Eigen::Isometry3d expected = screw(static_cast<double>(t - kT0) * 1e-9);
  EXPECT_LT((b->matrix() - expected.matrix()).norm(), 1e-12);
  // Outside the span: nothing (no extrapolation).
  EXPECT_FALSE(groundtruth_at(gt, gt.front().t_ns - 2000, opt));
  EXPECT_FALSE(groundtruth_at(gt, gt.back().t_ns + 2000, opt));
  // Across a gap longer than max_gt_gap_ns: nothing.
  opt.max_gt_gap_ns = 1'000'000;
  EXPECT_FALSE(groundtruth_at(gt, t, opt));
}

TEST(EvalMetrics, InterpolatedGroundTruthGivesZeroErrorForOffGridPoses) {
  auto screw = [](double t) {
    return make_isometry_rotvec(t * Eigen::Vector3d(0.1, -0.3, 0.2),
                                {0.02 * t, 0.01, 0.6 - 0.01 * t});
  };
  const auto gt = make_gt(400, 5'000'000, screw);  // 2 s at 200 Hz
  std::vector<PoseRecord> est;
  const int64_t t_first = kT0 + 1'234'567;
  const Eigen::Isometry3d ref_inv = screw(static_cast<double>(t_first - kT0) * 1e-9).inverse();
  for (int i = 0; i < 55; ++i) {
    const int64_t t = t_first + i * kPeriod30Hz;
    est.push_back(make_record(i, t, screw(static_cast<double>(t - kT0) * 1e-9) * ref_inv));
  }
  auto rep = evaluate(gt, est, head_cloud());
  ASSERT_TRUE(rep) << rep.error().message;
  EXPECT_EQ(rep->evaluated, 54);
  EXPECT_LT(*rep->rmse_global_mm, 1e-6);
}

TEST(EvalMetrics, EurocStyleTimestampOffsetUsesTheSample) {
  // Fast motion, where interpolating over a 50 ms gap would be visibly wrong: poses 256 ns off
  // the GT stamps must use the GT sample itself.
  auto fast = [](double t) {
    return make_isometry_rotvec(Eigen::Vector3d(0, std::sin(6 * t), 0), {0, 0, 0.6});
  };
  const auto gt = make_gt(40, 50'000'000, fast);
  auto est = records_from_gt(gt);
  for (size_t i = 0; i < est.size(); i += 2) est[i].t_ns += 256;
  auto rep = evaluate(gt, est, head_cloud());
  ASSERT_TRUE(rep) << rep.error().message;
  EXPECT_LT(*rep->rmse_global_mm, 1e-9);
}

TEST(EvalMetrics, JitterOfNoisyStaticSequenceIsTheNoiseSd) {
  const auto gt = make_gt(3000, kPeriod30Hz, static_head);
  std::mt19937 rng(42);
  const double sd_deg = 0.1, sd_mm = 0.5;
  std::normal_distribution<double> rot(0.0, sd_deg), tr(0.0, sd_mm);
  std::vector<PoseRecord> est;
  for (size_t i = 0; i < gt.size(); ++i) {
    Eigen::Isometry3d M = Eigen::Isometry3d::Identity();
    if (i > 0) {
      M.linear() = from_euler_xyz_deg({rot(rng), rot(rng), rot(rng)});
      M.translation() = Eigen::Vector3d(tr(rng), tr(rng), tr(rng)) / 1000.0;
    }
    est.push_back(make_record(static_cast<int64_t>(i), gt[i].t_ns, M));
  }
  for (double window : {0.5, 0.0}) {
    EvalOptions opt;
    opt.jitter_window_s = window;
    auto rep = evaluate(gt, est, head_cloud(), opt);
    ASSERT_TRUE(rep) << rep.error().message;
    for (int d = 0; d < kDofs; ++d) {
      const double expected = d < 3 ? sd_deg : sd_mm;
      ASSERT_TRUE(rep->per_dof[static_cast<size_t>(d)].jitter);
      // 3000 samples: the SD estimate itself scatters by ~1.3 %.
      EXPECT_NEAR(*rep->per_dof[static_cast<size_t>(d)].jitter, expected, 0.05 * expected)
          << kDofNames[d] << " window " << window;
    }
  }
}

TEST(EvalMetrics, JitterIgnoresTheSmoothPartOfTheResidual) {
  // A slow 2 mm drift of the estimate is error, not jitter; the 0.2 mm noise on top is.
  const auto gt = make_gt(3000, kPeriod30Hz, static_head);
  std::mt19937 rng(7);
  std::normal_distribution<double> noise(0.0, 0.2);
  std::vector<PoseRecord> est;
  for (size_t i = 0; i < gt.size(); ++i) {
    const double t = static_cast<double>(i) * kPeriod30Hz * 1e-9;
    const double x_mm = i == 0 ? 0.0 : 2.0 * std::sin(2 * M_PI * t / 10.0) + noise(rng);
    est.push_back(
        make_record(static_cast<int64_t>(i), gt[i].t_ns, translation({x_mm / 1000, 0, 0})));
  }
  auto rep = evaluate(gt, est, head_cloud());
  ASSERT_TRUE(rep) << rep.error().message;
  EXPECT_NEAR(*rep->per_dof[3].jitter, 0.2, 0.02);
  EXPECT_GT(*rep->per_dof[3].rms, 1.2);
  EXPECT_NEAR(*rep->per_dof[4].jitter, 0.0, 1e-9);
}

TEST(EvalMetrics, JitterSdEdgeCases) {
  EXPECT_FALSE(jitter_sd({1}, {0.5}, 0.5));
  EXPECT_NEAR(*jitter_sd({0, 1, 2, 3}, {2, 2, 2, 2}, 0.0), 0.0, 1e-15);
  // Samples 1 s apart with a 0.5 s window: each window holds one sample, nothing to detrend.
  EXPECT_FALSE(jitter_sd({0, 1'000'000'000, 2'000'000'000}, {1, -1, 1}, 0.5));
  EXPECT_NEAR(*jitter_sd({0, 1, 2}, {1, -1, 1}, 0.0), std::sqrt(4.0 / 3.0), 1e-12);
}

TEST(EvalMetrics, PercentileAndMeanSdOfPerFrameRmse) {
  // Translation error of k * 0.1 mm on frame k (1..20): RMSE_k = 0.1 k.
  const auto gt = make_gt(21, kPeriod30Hz, moving_head);
  const auto est = records_from_gt(gt, 0, [](size_t i, const Eigen::Isometry3d& M) {
    return translation({0, 0, 1e-4 * static_cast<double>(i)}) * M;
  });
  auto rep = evaluate(gt, est, head_cloud());
  ASSERT_TRUE(rep) << rep.error().message;
  // Values 0.1..2.0: mean 1.05, sample SD 0.1*sqrt(35), p95 at position 0.95*19 = 18.05.
  EXPECT_NEAR(*rep->rmse_mm.mean, 1.05, 1e-9);
  EXPECT_NEAR(*rep->rmse_mm.sd, 0.1 * std::sqrt(35.0), 1e-9);
  EXPECT_NEAR(*rep->rmse_mm.p95, 1.9 + 0.05 * 0.1, 1e-9);
  EXPECT_NEAR(*rep->rmse_mm.max, 2.0, 1e-9);
  EXPECT_EQ(rep->rmse_max_frame, 20);
  EXPECT_NEAR(*rep->rmse_global_mm, 0.1 * std::sqrt(20.0 * 21.0 * 41.0 / 6.0 / 20.0), 1e-9);
}

TEST(EvalMetrics, RigFrameCloudIsUsedAsIs) {
  const auto gt = make_gt(30, kPeriod30Hz, moving_head);
  const auto est = records_from_gt(gt, 0, [](size_t i, const Eigen::Isometry3d& M) {
    return i == 0 ? M : translation({0.002, 0, 0}) * M;
  });
  EvalOptions opt;
  opt.cloud_frame = CloudFrame::rig_at_reference;
  const std::vector<Eigen::Vector3d> cloud = {{0, 0, 1}, {0.1, 0, 1}};
  auto rep = evaluate(gt, est, cloud, opt);
  ASSERT_TRUE(rep) << rep.error().message;
  EXPECT_EQ(rep->cloud_points, 2);
  EXPECT_LT((rep->cloud_centroid_rig - Eigen::Vector3d(0.05, 0, 1)).norm(), 1e-15);
  EXPECT_NEAR(*rep->rmse_global_mm, 2.0, 1e-9);
}

TEST(EvalMetrics, NoTrackedFrameIsAValidResult) {
  const auto gt = make_gt(30, kPeriod30Hz, moving_head);
  auto est = records_from_gt(gt);
  for (auto& r : est) r.status = PoseStatus::lost;
  auto rep = evaluate(gt, est, head_cloud());
  ASSERT_TRUE(rep) << rep.error().message;
  EXPECT_EQ(rep->tracked, 0);
  EXPECT_EQ(rep->lost, 30);
  EXPECT_DOUBLE_EQ(rep->tracked_fraction, 0.0);
  EXPECT_FALSE(rep->rmse_global_mm);
  EXPECT_FALSE(rep->rmse_mm.mean);
  EXPECT_FALSE(rep->reference_frame);
  EXPECT_FALSE(rep->per_dof[0].jitter);
  EXPECT_TRUE(rep->frames_eval[3].has_gt);  // GT is still there for the plot
}

TEST(EvalMetrics, EmptyPoseFileIsAValidResult) {
  const auto gt = make_gt(10, kPeriod30Hz, moving_head);
  EvalOptions opt;
  for (const auto& s : gt) opt.expected_t_ns.push_back(s.t_ns);
  auto rep = evaluate(gt, {}, head_cloud(), opt);
  ASSERT_TRUE(rep) << rep.error().message;
  EXPECT_EQ(rep->frames, 10);
  EXPECT_EQ(rep->missing, 10);
  EXPECT_FALSE(rep->rmse_global_mm);
}

TEST(EvalMetrics, TrackedFramesOutsideGroundTruthAreCountedNotEvaluated) {
  const auto gt = make_gt(40, kPeriod30Hz, moving_head);
  auto est = records_from_gt(gt);
  const auto more = make_gt(45, kPeriod30Hz, moving_head);
  const Eigen::Isometry3d ref_inv = gt[0].T_rig_head.inverse();
  for (size_t i = 40; i < 45; ++i)
    est.push_back(make_record(static_cast<int64_t>(i), more[i].t_ns, more[i].T_rig_head * ref_inv));
  auto rep = evaluate(gt, est, head_cloud());
  ASSERT_TRUE(rep) << rep.error().message;
  EXPECT_EQ(rep->tracked, 45);
  EXPECT_EQ(rep->tracked_without_gt, 5);
  EXPECT_EQ(rep->evaluated, 39);
  EXPECT_EQ(rep->warnings.size(), 1u);
}

TEST(EvalMetrics, BadInputsAreErrors) {
  const auto gt = make_gt(20, kPeriod30Hz, moving_head);
  const auto est = records_from_gt(gt);
  const auto cloud = head_cloud();

  EXPECT_FALSE(evaluate({}, est, cloud));
  EXPECT_FALSE(evaluate(gt, est, {}));

  auto gt_unsorted = gt;
  std::swap(gt_unsorted[3], gt_unsorted[4]);
  auto r1 = evaluate(gt_unsorted, est, cloud);
  ASSERT_FALSE(r1);
  EXPECT_NE(r1.error().message.find("ground truth sample 5"), std::string::npos);

  auto est_dup = est;
  est_dup[6].t_ns = est_dup[5].t_ns;
  auto r2 = evaluate(gt, est_dup, cloud);
  ASSERT_FALSE(r2);
  EXPECT_NE(r2.error().message.find("pose row 7"), std::string::npos);

  auto est_nan = est;
  est_nan[2].q = Eigen::Quaterniond(0, 0, 0, 0);
  EXPECT_FALSE(evaluate(gt, est_nan, cloud));
  est_nan[2].status = PoseStatus::lost;  // a lost row's pose is never read
  EXPECT_TRUE(evaluate(gt, est_nan, cloud));

  auto est_late = est;
  for (auto& r : est_late) r.t_ns += 3'600'000'000'000;  // an hour later
  auto r3 = evaluate(gt, est_late, cloud);
  ASSERT_FALSE(r3);
  EXPECT_NE(r3.error().message.find("no overlap in time"), std::string::npos);
}

}  // namespace
}  // namespace headtrack::eval
