// report_to_json / format_report / format_frames_csv: keys, nulls and content.
#include <gtest/gtest.h>

#include "eval_test_util.hpp"
#include "tools/eval/report.hpp"

namespace headtrack::eval {
namespace {

using test::head_cloud;
using test::kPeriod30Hz;
using test::make_gt;
using test::moving_head;
using test::records_from_gt;

EvalReport perturbed_report() {
  const auto gt = make_gt(40, kPeriod30Hz, moving_head);
  auto est = records_from_gt(gt, 0, [](size_t i, const Eigen::Isometry3d& M) {
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.translation() = Eigen::Vector3d(0.001 * (i > 0), 0, 0);
    return T * M;
  });
  est[5].status = PoseStatus::lost;
  est[6].status = PoseStatus::suspect;
  auto rep = evaluate(gt, est, head_cloud());
  EXPECT_TRUE(rep);
  return *rep;
}

TEST(EvalReport, JsonHasTheDocumentedKeys) {
  const EvalReport rep = perturbed_report();
  ReportInputs in{"poses.csv", "gt.csv", "head", "dataset head_model/brain_points.csv"};
  const auto j = report_to_json(rep, in);
  for (const char* k : {"inputs", "frames", "reference", "cloud", "rmse_mm", "per_dof",
                        "jitter_window_s", "error_motion", "warnings"})
    EXPECT_TRUE(j.contains(k)) << k;
  EXPECT_EQ(j["inputs"]["poses"], "poses.csv");
  EXPECT_EQ(j["frames"]["total"], 40);
  EXPECT_EQ(j["frames"]["lost"], 1);
  EXPECT_EQ(j["frames"]["suspect"], 1);
  EXPECT_EQ(j["frames"]["tracked"], 39);
  EXPECT_NEAR(j["frames"]["tracked_fraction"].get<double>(), 39.0 / 40.0, 1e-12);
  EXPECT_NEAR(j["rmse_mm"]["global"].get<double>(), 1.0, 1e-9);
  for (const char* k : {"mean", "sd", "rms", "p95", "max", "max_frame"})
    EXPECT_TRUE(j["rmse_mm"].contains(k)) << k;
  for (const char* dof : kDofNames)
    for (const char* k : {"mean", "mean_abs", "rms", "max_abs", "jitter"})
      EXPECT_TRUE(j["per_dof"][dof].contains(k)) << dof << "." << k;
  EXPECT_NEAR(j["per_dof"]["tx_mm"]["mean_abs"].get<double>(), 1.0, 1e-9);
  EXPECT_EQ(j["reference"]["frame"], 0);
  EXPECT_EQ(j["cloud"]["centroid_rig_m"].size(), 3u);
}

TEST(EvalReport, UndefinedStatisticsAreNull) {
  const auto gt = make_gt(10, kPeriod30Hz, moving_head);
  auto est = records_from_gt(gt);
  for (auto& r : est) r.status = PoseStatus::lost;
  auto rep = evaluate(gt, est, head_cloud());
  ASSERT_TRUE(rep);
  const auto j = report_to_json(*rep);
  EXPECT_TRUE(j["rmse_mm"]["global"].is_null());
  EXPECT_TRUE(j["rmse_mm"]["p95"].is_null());
  EXPECT_TRUE(j["per_dof"]["rx_deg"]["jitter"].is_null());
  EXPECT_TRUE(j["reference"]["frame"].is_null());
  EXPECT_EQ(j["frames"]["tracked_fraction"], 0.0);
  const std::string text = format_report(*rep);
  EXPECT_NE(text.find("global n/a"), std::string::npos);
  EXPECT_NE(text.find("tracked       0 (0.0 %)"), std::string::npos);
}

TEST(EvalReport, SummaryShowsTheHeadlineNumbers) {
  const std::string text = format_report(perturbed_report(), {"poses.csv", "gt.csv", "head", ""});
  EXPECT_NE(text.find("poses         poses.csv"), std::string::npos);
  EXPECT_NE(text.find("tracked       39 (97.5 %)"), std::string::npos);
  EXPECT_NE(text.find("suspect 1 (2.5 %)"), std::string::npos);
  EXPECT_NE(text.find("global 1.000 mm"), std::string::npos);
  EXPECT_NE(text.find("tx_mm"), std::string::npos);
  EXPECT_EQ(text.back(), '\n');
}

TEST(EvalReport, FramesCsvHasOneRowPerFrame) {
  const EvalReport rep = perturbed_report();
  const std::string csv = format_frames_csv(rep);
  EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), 41);
  EXPECT_EQ(csv.rfind("frame,timestamp_ns,status,", 0), 0u);
  EXPECT_NE(csv.find(",lost,1,0,0,,,,"), std::string::npos);
}

}  // namespace
}  // namespace headtrack::eval
