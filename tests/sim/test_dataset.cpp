// End to end on small sequences: the dataset loads with io, output is deterministic by seed and
// independent of the thread count, the background stays put, leave-pair leaves, CLI exit codes.
#include <gtest/gtest.h>

#include <cstdlib>
#include <sys/wait.h>
#include <fstream>
#include <opencv2/core.hpp>
#include <sstream>

#include "io/dataset.hpp"
#include "tests/common/test_data.hpp"
#include "tools/sim/simulator.hpp"

namespace headtrack::sim {
namespace {

namespace fs = std::filesystem;

SimConfig small_mri2(const fs::path& out, uint64_t seed, int threads) {
  SimConfig c;
  c.rig = "mri2";
  c.motion = "clinical";
  c.frames = 3;
  c.seed = seed;
  c.out = out;
  c.threads = threads;
  c.progress = false;
  c.skin_detail = 0.1;
  return c;
}

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// Every file under dir except sim.yaml (which records timings), relative path -> bytes.
std::map<std::string, std::string> files(const fs::path& dir) {
  std::map<std::string, std::string> out;
  for (const auto& e : fs::recursive_directory_iterator(dir)) {
    if (!e.is_regular_file() || e.path().filename() == "sim.yaml") continue;
    out[fs::relative(e.path(), dir).string()] = slurp(e.path());
  }
  return out;
}

TEST(SimDataset, SameSeedGivesIdenticalBytesWhateverTheThreadCount) {
  const fs::path base = test::temp_dir("sim-determinism");
  ASSERT_TRUE(run_simulation(small_mri2(base / "a", 7, 1), nullptr));
  ASSERT_TRUE(run_simulation(small_mri2(base / "b", 7, 2), nullptr));
  ASSERT_TRUE(run_simulation(small_mri2(base / "c", 8, 2), nullptr));
  const auto a = files(base / "a"), b = files(base / "b"), c = files(base / "c");
  ASSERT_GE(a.size(), 6u + 4u);  // 2 cameras x 3 PNG, CSVs, sensor.yaml, head model
  EXPECT_EQ(a, b);
  int differing_png = 0;
  for (const auto& [name, bytes] : a)
    if (name.size() > 4 && name.substr(name.size() - 4) == ".png" && c.count(name) && c.at(name) != bytes)
      ++differing_png;
  EXPECT_EQ(differing_png, 6);
  fs::remove_all(base);
}

TEST(SimDataset, WritesADatasetThatLoadsWithGroundTruthDropsAndHeadModel) {
  const fs::path dir = test::temp_dir("sim-dataset");
  SimConfig c = small_mri2(dir / "out", 3, 2);
  c.frames = 5;
  c.motion = "robot-steps-z";
  c.events = {"drop:1:2-3", "eyebrow:0-4"};
  auto r = run_simulation(c, nullptr);
  ASSERT_TRUE(r) << r.error().message;
  EXPECT_EQ(r->images_written, 8);
  EXPECT_EQ(r->images_dropped, 2);
  auto ds = load_dataset(dir / "out");
  ASSERT_TRUE(ds) << ds.error().message;
  ASSERT_EQ(ds->cams.size(), 2u);
  EXPECT_EQ(ds->cams[0].images.size(), 5u);
  EXPECT_EQ(ds->cams[1].images.size(), 3u);
  ASSERT_EQ(ds->frame_sets.size(), 5u);
  EXPECT_EQ(ds->frame_sets[2].image[1], -1);
  EXPECT_EQ(ds->frame_sets[3].image[1], -1);
  ASSERT_EQ(ds->groundtruth.size(), 5u);
  for (size_t f = 0; f < 5; ++f) EXPECT_EQ(ds->groundtruth[f].t_ns, ds->frame_sets[f].t_ns);
  EXPECT_EQ(ds->cams[0].model.width, 640);
  EXPECT_NEAR(ds->cams[0].model.rate_hz, 60, 1e-9);
  EXPECT_FALSE(ds->brain_points_head.empty());
  EXPECT_EQ(ds->face_landmarks_head.size(), 16u);
  const std::string yaml = slurp(dir / "out" / "sim.yaml");
  EXPECT_NE(yaml.find("drop:1:2-3"), std::string::npos);
  EXPECT_NE(yaml.find("eyebrow:0-4"), std::string::npos);
  EXPECT_NE(yaml.find("seed: 3"), std::string::npos);
  // The written rig reads back as a rig (--rig DIR).
  auto rig = make_rig((dir / "out").string(), false);
  ASSERT_TRUE(rig) << rig.error().message;
  ASSERT_EQ(rig->rig.cameras.size(), 2u);
  EXPECT_TRUE(rig->rig.cameras[1].T_rig_cam.isApprox(ds->cams[1].model.T_rig_cam, 1e-9));
  // A second run into the same folder needs --overwrite.
  EXPECT_FALSE(run_simulation(c, nullptr));
  c.overwrite = true;
  EXPECT_TRUE(run_simulation(c, nullptr));
  fs::remove_all(dir);
}

TEST(SimDataset, BackgroundDoesNotMoveWithTheHead) {
  SimConfig c;
  c.rig = "pet4";
  c.motion = "laser";
  c.frames = 200;
  c.sensor.noise = false;
  c.progress = false;
  auto sim = Simulator::create(c);
  ASSERT_TRUE(sim) << sim.error().message;
  RenderScratch scratch;
  const auto a = (*sim)->render_frame(0, scratch), b = (*sim)->render_frame(150, scratch);
  for (size_t cam = 0; cam < a.size(); ++cam) {
    // The head moved: plenty of pixels differ.
    EXPECT_GT(cv::countNonZero(a[cam] != b[cam]), 5000) << cam;
    // Far from the head (image corners) nothing changed, to the bit.
    const int w = a[cam].cols, h = a[cam].rows, s = 80;
    for (const cv::Rect r : {cv::Rect(0, 0, s, s), cv::Rect(w - s, 0, s, s), cv::Rect(0, h - s, s, s),
                             cv::Rect(w - s, h - s, s, s)})
      EXPECT_EQ(cv::countNonZero(a[cam](r) != b[cam](r)), 0)
          << "cam" << cam << " corner at " << r.x << "," << r.y;
  }
}

TEST(SimDataset, LeavePairTakesTheFaceOutOfThatPairOnly) {
  SimConfig c;
  c.rig = "pet4";
  c.motion = "static";
  c.frames = 60;
  c.events = {"leave-pair:0:10-50"};
  c.progress = false;
  c.skin_detail = 0;
  auto sim = Simulator::create(c);
  ASSERT_TRUE(sim) << sim.error().message;
  const Simulator& s = **sim;
  auto visible = [&](double t, int cam) {
    const Eigen::Isometry3d T = s.head_pose(t);
    const CameraModel& cm = s.rig().rig.cameras[static_cast<size_t>(cam)];
    int n = 0;
    for (const auto& l : s.head().landmarks) {
      const auto px = cm.project_rig(T * l.p_head);
      if (px && cm.in_image(*px)) ++n;
    }
    return n;
  };
  const double mid = 30 / s.rig().rate_hz, before = 5 / s.rig().rate_hz;
  for (int cam = 0; cam < 4; ++cam) EXPECT_EQ(visible(before, cam), 16) << cam;
  // docs/simulator.md: at most a quarter of the landmarks stay in each camera of the pair,
  // three quarters are in view of another camera.
  EXPECT_LE(std::max(visible(mid, 0), visible(mid, 1)), 6);
  EXPECT_GE(std::max(visible(mid, 2), visible(mid, 3)), 12);
  // The shoulders move with the head (the subject lies off-centre): the neck does not stretch.
  const Eigen::Isometry3d head_shift = s.head_pose(mid) * s.head_pose(0).inverse();
  const Eigen::Isometry3d body_shift = s.body_pose(mid) * s.body_pose(0).inverse();
  EXPECT_LT((head_shift.translation() - body_shift.translation()).norm(), 0.03);
  EXPECT_GT(body_shift.translation().norm(), 0.05);
  EXPECT_TRUE(s.head_pose(55 / s.rig().rate_hz).isApprox(s.head_pose(0), 1e-12));
}

TEST(SimDataset, EventSpecsAreParsedAndChecked) {
  EXPECT_TRUE(parse_event("smile:3-9"));
  EXPECT_TRUE(parse_event("leave-pair:1:0-100"));
  auto d = parse_event("drop:2:5-5");
  ASSERT_TRUE(d);
  EXPECT_EQ(d->index, 2);
  EXPECT_EQ(d->f0, 5);
  for (const char* bad : {"smile", "smile:9-3", "wink:1-2", "drop:x:1-2", "leave-pair:1:2", "talk:1-2-3"})
    EXPECT_FALSE(parse_event(bad)) << bad;
}

int run_cli(const std::string& args) {
  const fs::path exe = fs::path(HEADTRACK_BINARY_DIR) / "bin" / "headtrack-sim";
  const int status = std::system((exe.string() + " " + args + " >/dev/null 2>&1").c_str());
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

TEST(SimCli, ExitCodes) {
  const fs::path dir = test::temp_dir("sim-cli");
  EXPECT_EQ(run_cli("--help"), 0);
  EXPECT_EQ(run_cli(""), 64);
  EXPECT_EQ(run_cli("--rig pet4 --motion wobble --out " + (dir / "x").string()), 64);
  EXPECT_EQ(run_cli("--rig pet4 --motion static --out " + (dir / "x").string() + " --event wink:1-2"), 64);
  EXPECT_EQ(run_cli("--rig " + (dir / "nope").string() + " --motion static --out " + (dir / "x").string()), 1);
  std::ofstream(dir / "occupied.txt") << "x";
  EXPECT_EQ(run_cli("--rig pet4 --motion static --out " + dir.string()), 1);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace headtrack::sim
