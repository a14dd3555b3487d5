// render_plot writes a readable PNG of the right size, also for degenerate reports.
#include <gtest/gtest.h>

#include <filesystem>
#include <opencv2/imgcodecs.hpp>

#include "eval_test_util.hpp"
#include "tests/common/test_data.hpp"
#include "tools/eval/plot.hpp"

namespace headtrack::eval {
namespace {

using test::head_cloud;
using test::kPeriod30Hz;
using test::make_gt;
using test::moving_head;
using test::records_from_gt;

TEST(EvalPlot, WritesPngOfTheRequestedSize) {
  const auto gt = make_gt(300, kPeriod30Hz, moving_head);
  auto est = records_from_gt(gt, 0, [](size_t i, const Eigen::Isometry3d& M) {
    const double s = 0.001 * std::sin(0.05 * static_cast<double>(i));
    return make_isometry_rotvec({0, s, 0}, {s * 0.3, 0, 0}) * M;
  });
  for (size_t i = 100; i < 115; ++i) est[i].status = PoseStatus::lost;
  for (size_t i = 200; i < 205; ++i) est[i].status = PoseStatus::suspect;
  est.erase(est.begin() + 250, est.begin() + 256);
  auto rep = evaluate(gt, est, head_cloud());
  ASSERT_TRUE(rep) << rep.error().message;

  const auto dir = ::headtrack::test::temp_dir("eval-plot");
  const auto file = dir / "eval.png";
  auto ok = render_plot(*rep, file);
  ASSERT_TRUE(ok) << ok.error().message;
  ASSERT_TRUE(std::filesystem::exists(file));
  EXPECT_GT(std::filesystem::file_size(file), 10'000u);
  const cv::Mat img = cv::imread(file.string(), cv::IMREAD_COLOR);
  ASSERT_FALSE(img.empty());
  EXPECT_EQ(img.cols, 1600);
  EXPECT_EQ(img.rows, 1400);

  PlotOptions small;
  small.width = 800;
  small.height = 700;
  ASSERT_TRUE(render_plot(*rep, dir / "small.png", small));
  EXPECT_EQ(cv::imread((dir / "small.png").string()).cols, 800);
  std::filesystem::remove_all(dir);
}

TEST(EvalPlot, PerfectAndAllLostReportsStillPlot) {
  const auto gt = make_gt(50, kPeriod30Hz, moving_head);
  auto est = records_from_gt(gt);
  const auto dir = ::headtrack::test::temp_dir("eval-plot-degenerate");
  auto perfect = evaluate(gt, est, head_cloud());
  ASSERT_TRUE(perfect);
  EXPECT_TRUE(render_plot(*perfect, dir / "perfect.png"));
  for (auto& r : est) r.status = PoseStatus::lost;
  auto lost = evaluate(gt, est, head_cloud());
  ASSERT_TRUE(lost);
  EXPECT_TRUE(render_plot(*lost, dir / "lost.png"));
  EXPECT_GT(std::filesystem::file_size(dir / "lost.png"), 0u);
  auto empty = evaluate(gt, {}, head_cloud());
  ASSERT_TRUE(empty);
  EXPECT_TRUE(render_plot(*empty, dir / "empty.png"));
  std::filesystem::remove_all(dir);
}

TEST(EvalPlot, UnwritablePathIsAnErrorNamingIt) {
  const auto gt = make_gt(10, kPeriod30Hz, moving_head);
  auto rep = evaluate(gt, records_from_gt(gt), head_cloud());
  ASSERT_TRUE(rep);
  auto r = render_plot(*rep, "/nonexistent-folder/x.png");
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("/nonexistent-folder/x.png"), std::string::npos);
}

}  // namespace
}  // namespace headtrack::eval
