// End-to-end: headtrack-sim renders a short sequence per preset, the engine tracks it, the
// Kyme 2018 eq. 1 brain-cloud RMSE and the tracked fraction are checked against bounds.
#include <gtest/gtest.h>

#include <cstdlib>

#include "tests/common/test_data.hpp"
#include "tools/eval/inputs.hpp"
#include "tools/process/offline_runner.hpp"

namespace headtrack {
namespace {

struct Outcome {
  double rmse_mm = 1e9;
  double tracked = 0;
};

Outcome render_and_track(const std::string& name, const std::string& sim_args) {
  const auto dir = test::temp_dir("track-" + name);
  const std::string cmd = std::string(HEADTRACK_BINARY_DIR) + "/bin/headtrack-sim " + sim_args +
                          " --out " + (dir / "data").string() + " > " + (dir / "sim.log").string() + " 2>&1";
  EXPECT_EQ(std::system(cmd.c_str()), 0) << cmd;
  auto dataset = load_dataset(dir / "data");
  EXPECT_TRUE(dataset.ok()) << (dataset ? "" : dataset.error().message);
  if (!dataset) return {};
  EngineConfig config;
  OfflineOptions options;
  auto summary = run_offline(*dataset, config, options);
  EXPECT_TRUE(summary.ok());
  if (!summary) return {};
  std::vector<PoseRecord> poses;
  for (const auto& r : summary->results) poses.push_back(r.record);
  auto report = eval::evaluate_dataset(*dataset, poses);
  EXPECT_TRUE(report.ok()) << (report ? "" : report.error().message);
  if (!report || !report->rmse_global_mm) return {};
  std::filesystem::remove_all(dir);
  return {*report->rmse_global_mm, report->tracked_fraction};
}

TEST(TrackingIntegration, Pet4Clinical) {
  // Measured 0.085 mm over 20 frames (issue 3 target for pet4 clinical: 0.20 mm).
  const auto o = render_and_track("pet4-clin", "--rig pet4 --motion clinical --frames 12 --seed 3");
  EXPECT_EQ(o.tracked, 1.0);
  EXPECT_LT(o.rmse_mm, 0.20);
}

TEST(TrackingIntegration, Mri2TranslationStepsWithSkinStamp) {
  // Forehead with strong texture, as with the ink stamps of Kyme 2020 §2.C. Regression guard at
  // the current accuracy (0.39 mm measured over 44 frames); the 0.10 mm target of issue 3 is not
  // reached yet, and the bare default forehead still locks onto the head coil (see issue 3 note).
  const auto o = render_and_track("mri2-z", "--rig mri2 --motion robot-steps-z --frames 30 --seed 5 --skin-detail 0.6");
  EXPECT_EQ(o.tracked, 1.0);
  EXPECT_LT(o.rmse_mm, 1.0);
}

}  // namespace
}  // namespace headtrack
