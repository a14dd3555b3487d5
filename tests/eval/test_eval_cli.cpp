// headtrack-eval on real files: the EuRoC micro sequence (GT as poses -> RMSE 0), GT layout
// detection, cloud selection, and the binary's exit codes and messages.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdlib>
#include <fstream>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <sstream>

#include "eval_test_util.hpp"
#include "io/dataset.hpp"
#include "io/pose_csv.hpp"
#include "tests/common/test_data.hpp"
#include "tools/eval/brain_cloud.hpp"
#include "tools/eval/inputs.hpp"
#include "tools/eval/metrics.hpp"

namespace headtrack::eval {
namespace {

namespace fs = std::filesystem;

const char* kEuroc = "euroc_v1_01_easy_micro";

fs::path euroc_dir() { return ::headtrack::test::shared_data_dir() / kEuroc; }
fs::path euroc_gt() { return euroc_dir() / "groundtruth_openvins" / "V1_01_easy.csv"; }

std::string read_text(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

struct CliRun {
  int rc = -1;
  std::string out, err;
};

CliRun run_eval(const std::string& args, const fs::path& dir) {
  const fs::path exe = fs::path(HEADTRACK_BINARY_DIR) / "bin" / "headtrack-eval";
  const std::string cmd = "'" + exe.string() + "' " + args + " > '" + (dir / "out.txt").string() +
                          "' 2> '" + (dir / "err.txt").string() + "'";
  const int status = std::system(cmd.c_str());
  CliRun r;
  r.rc = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  r.out = read_text(dir / "out.txt");
  r.err = read_text(dir / "err.txt");
  return r;
}

// Pose CSV at the dataset's frame sets made from the GT itself (motion since the first frame).
std::vector<PoseRecord> poses_from_gt(const Dataset& ds, const std::vector<PoseSample>& gt) {
  std::vector<PoseRecord> out;
  std::optional<Eigen::Isometry3d> ref_inv;
  for (size_t i = 0; i < ds.frame_sets.size(); ++i) {
    const auto T = groundtruth_at(gt, ds.frame_sets[i].t_ns);
    if (!T) continue;
    if (!ref_inv) ref_inv = T->inverse();
    out.push_back(test::make_record(static_cast<int64_t>(i), ds.frame_sets[i].t_ns, *T * *ref_inv));
  }
  return out;
}

void write_poses(const fs::path& file, const std::vector<PoseRecord>& poses) {
  auto w = PoseCsvWriter::open(file);
  ASSERT_TRUE(w) << w.error().message;
  for (const auto& r : poses) ASSERT_TRUE(w->write(r));
  w->flush();
}

class EvalEuroc : public ::testing::Test {
 protected:
  void SetUp() override {
    HEADTRACK_REQUIRE_SHARED(kEuroc);
    dir_ = ::headtrack::test::temp_dir("eval-cli");
    auto ds = load_dataset(euroc_dir());
    ASSERT_TRUE(ds) << ds.error().message;
    ds_ = std::move(*ds);
    auto gt = load_euroc_body_groundtruth_csv(euroc_gt());
    ASSERT_TRUE(gt) << gt.error().message;
    gt_ = std::move(*gt);
    poses_ = poses_from_gt(ds_, gt_);
    write_poses(dir_ / "perfect.csv", poses_);
  }
  void TearDown() override {
    if (!dir_.empty()) fs::remove_all(dir_);
  }
  std::string base_args() const {
    return "--dataset '" + euroc_dir().string() + "' --groundtruth '" + euroc_gt().string() + "'";
  }

  fs::path dir_;
  Dataset ds_;
  std::vector<PoseSample> gt_;
  std::vector<PoseRecord> poses_;
};

TEST_F(EvalEuroc, GroundTruthAsPosesGivesZeroRmse) {
  ASSERT_EQ(poses_.size(), 95u);  // every frame has GT within 256 ns
  EvalCommand cmd;
  cmd.dataset = euroc_dir();
  cmd.poses = dir_ / "perfect.csv";
  cmd.groundtruth = euroc_gt();
  auto prep = prepare_eval(cmd);
  ASSERT_TRUE(prep) << prep.error().message;
  EXPECT_EQ(prep->options.cloud_frame, CloudFrame::rig_at_reference);
  EXPECT_EQ(prep->options.expected_t_ns.size(), 95u);
  auto rep = evaluate(prep->groundtruth, prep->poses, prep->cloud, prep->options);
  ASSERT_TRUE(rep) << rep.error().message;
  EXPECT_EQ(rep->frames, 95);
  EXPECT_EQ(rep->missing, 0);
  EXPECT_EQ(rep->tracked, 95);
  EXPECT_EQ(rep->evaluated, 94);
  // The pose CSV keeps 1e-6 mm and 1e-12 in the quaternion: round-off only.
  EXPECT_LT(*rep->rmse_global_mm, 1e-5);
  // Default cloud: centred 1 m along cam0's optical axis, in the body (rig) frame.
  const Eigen::Vector3d expected_center = ds_.cams[0].model.T_rig_cam * Eigen::Vector3d(0, 0, 1);
  EXPECT_LT((rep->cloud_centroid_rig - expected_center).norm(), 1e-9);
}

TEST_F(EvalEuroc, CloudCentreAndPointsFileOverrideTheDefault) {
  EvalCommand cmd;
  cmd.dataset = euroc_dir();
  cmd.poses = dir_ / "perfect.csv";
  cmd.groundtruth = euroc_gt();
  cmd.cloud_center_rig = Eigen::Vector3d(0.1, 0.2, 0.8);
  auto prep = prepare_eval(cmd);
  ASSERT_TRUE(prep) << prep.error().message;
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  for (const auto& p : prep->cloud) c += p;
  EXPECT_LT((c / static_cast<double>(prep->cloud.size()) - *cmd.cloud_center_rig).norm(), 1e-9);

  ASSERT_TRUE(save_points_csv(dir_ / "points.csv", {{0, 0, 1}, {0, 0.1, 1}}));
  cmd.brain_points = dir_ / "points.csv";
  cmd.brain_points_frame = CloudFrame::rig_at_reference;
  prep = prepare_eval(cmd);
  ASSERT_TRUE(prep) << prep.error().message;
  EXPECT_EQ(prep->cloud.size(), 2u);
  EXPECT_EQ(prep->options.cloud_frame, CloudFrame::rig_at_reference);
}

TEST_F(EvalEuroc, DetectsGroundTruthLayouts) {
  auto f = detect_groundtruth_format(euroc_gt());
  ASSERT_TRUE(f) << f.error().message;
  EXPECT_EQ(*f, GroundTruthFormat::euroc_body);
  ASSERT_TRUE(save_pose_groundtruth_csv(dir_ / "head_gt.csv", gt_));
  f = detect_groundtruth_format(dir_ / "head_gt.csv");
  ASSERT_TRUE(f) << f.error().message;
  EXPECT_EQ(*f, GroundTruthFormat::head);
  std::ofstream(dir_ / "odd.csv") << "#t,a,b,c\n1,2,3,4\n";
  f = detect_groundtruth_format(dir_ / "odd.csv");
  ASSERT_FALSE(f);
  EXPECT_NE(f.error().message.find("odd.csv"), std::string::npos);
}

TEST_F(EvalEuroc, HeadLayoutGroundTruthGivesTheSameResult) {
  // The same GT saved as head poses (T_rig_head) must evaluate identically.
  ASSERT_TRUE(save_pose_groundtruth_csv(dir_ / "head_gt.csv", gt_));
  const CliRun r = run_eval("--dataset '" + euroc_dir().string() + "' --groundtruth '" +
                                (dir_ / "head_gt.csv").string() + "' --poses '" +
                                (dir_ / "perfect.csv").string() + "' --json",
                            dir_);
  ASSERT_EQ(r.rc, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["inputs"]["groundtruth_format"], "head");
  EXPECT_LT(j["rmse_mm"]["global"].get<double>(), 1e-5);
}

TEST_F(EvalEuroc, BinaryPrintsJsonAndWritesPlot) {
  const CliRun r = run_eval(base_args() + " --poses '" + (dir_ / "perfect.csv").string() +
                                "' --json --plot '" + (dir_ / "p.png").string() +
                                "' --frames-csv '" + (dir_ / "frames.csv").string() + "'",
                            dir_);
  ASSERT_EQ(r.rc, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["frames"]["total"], 95);
  EXPECT_EQ(j["frames"]["tracked_fraction"], 1.0);
  EXPECT_LT(j["rmse_mm"]["global"].get<double>(), 1e-5);
  const cv::Mat img = cv::imread((dir_ / "p.png").string());
  EXPECT_EQ(img.cols, 1600);
  EXPECT_EQ(img.rows, 1400);
  const std::string frames = read_text(dir_ / "frames.csv");
  EXPECT_EQ(std::count(frames.begin(), frames.end(), '\n'), 96);
}

TEST_F(EvalEuroc, HumanSummaryByDefault) {
  auto poses = poses_;
  for (size_t i = 0; i < 3; ++i) poses[i].status = PoseStatus::lost;
  write_poses(dir_ / "late.csv", poses);
  const CliRun r = run_eval(base_args() + " --poses '" + (dir_ / "late.csv").string() + "'", dir_);
  ASSERT_EQ(r.rc, 0) << r.err;
  EXPECT_NE(r.out.find("tracked       92 (96.8 %)"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("reference     frame 3"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("global 0.000 mm"), std::string::npos) << r.out;
}

TEST_F(EvalEuroc, NoTrackedFrameIsExitZeroWithNullRmse) {
  auto poses = poses_;
  for (auto& p : poses) p.status = PoseStatus::lost;
  write_poses(dir_ / "lost.csv", poses);
  const CliRun r =
      run_eval(base_args() + " --poses '" + (dir_ / "lost.csv").string() + "' --json", dir_);
  ASSERT_EQ(r.rc, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["frames"]["tracked"], 0);
  EXPECT_TRUE(j["rmse_mm"]["global"].is_null());
}

TEST_F(EvalEuroc, BadInputsExitOneNamingTheFile) {
  const std::string poses = " --poses '" + (dir_ / "perfect.csv").string() + "'";
  // Missing ground truth file.
  CliRun r = run_eval("--dataset '" + euroc_dir().string() + "' --groundtruth '" +
                          (dir_ / "nope.csv").string() + "'" + poses,
                      dir_);
  EXPECT_EQ(r.rc, 1);
  EXPECT_NE(r.err.find("nope.csv"), std::string::npos) << r.err;
  // The dataset has no GT of its own (EuRoC micro ships none in mav0/).
  r = run_eval("--dataset '" + euroc_dir().string() + "'" + poses, dir_);
  EXPECT_EQ(r.rc, 1);
  EXPECT_NE(r.err.find("no ground truth"), std::string::npos) << r.err;
  // Malformed pose CSV.
  std::ofstream(dir_ / "bad.csv") << kPoseCsvHeader
                                  << "\n0,1403715273262142976,ok,1,0,0,x,0,0,0,1,1,0,\n";
  r = run_eval(base_args() + " --poses '" + (dir_ / "bad.csv").string() + "'", dir_);
  EXPECT_EQ(r.rc, 1);
  EXPECT_NE(r.err.find("bad.csv"), std::string::npos) << r.err;
  // No overlap in time.
  auto shifted = poses_;
  for (auto& p : shifted) p.t_ns -= 3'600'000'000'000;
  write_poses(dir_ / "shifted.csv", shifted);
  r = run_eval(base_args() + " --poses '" + (dir_ / "shifted.csv").string() + "'", dir_);
  EXPECT_EQ(r.rc, 1);
  EXPECT_NE(r.err.find("no overlap in time"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("shifted.csv"), std::string::npos) << r.err;
  // Usage error.
  r = run_eval("--dataset '" + euroc_dir().string() + "'", dir_);
  EXPECT_EQ(r.rc, 2);
  r = run_eval(base_args() + poses + " --cloud-center 1,2", dir_);
  EXPECT_EQ(r.rc, 1);
  EXPECT_NE(r.err.find("cloud-center"), std::string::npos) << r.err;
}

TEST_F(EvalEuroc, DatasetHeadModelAndHeadGroundTruthAreUsed) {
  // A dataset in the simulator's layout: the EuRoC cameras, head_groundtruth/data.csv and a
  // head-frame brain cloud placed where the default cloud would be at the reference. With the
  // same cloud in the rig frame, the head-frame path must give the default path's numbers.
  const fs::path ds = dir_ / "ds";
  fs::create_directories(ds / "head_groundtruth");
  fs::create_directories(ds / "head_model");
  fs::create_directory_symlink(euroc_dir() / "mav0" / "cam0", ds / "cam0");
  fs::create_directory_symlink(euroc_dir() / "mav0" / "cam1", ds / "cam1");
  ASSERT_TRUE(save_pose_groundtruth_csv(ds / "head_groundtruth" / "data.csv", gt_));
  const auto T_ref = groundtruth_at(gt_, poses_.front().t_ns);
  ASSERT_TRUE(T_ref);
  const Eigen::Isometry3d T_rig_cam0 = ds_.cams[0].model.T_rig_cam;
  auto cloud_rig = default_cloud_in_rig(T_rig_cam0, T_rig_cam0 * Eigen::Vector3d(0, 0, 1));
  std::vector<Eigen::Vector3d> cloud_head;
  for (const auto& p : cloud_rig) cloud_head.push_back(T_ref->inverse() * p);
  ASSERT_TRUE(save_points_csv(ds / "head_model" / "brain_points.csv", cloud_head));

  auto perturbed = poses_;
  for (size_t i = 1; i < perturbed.size(); ++i) {
    perturbed[i].t_mm.x() += 0.3 * std::sin(static_cast<double>(i));
    perturbed[i].q =
        perturbed[i].q * Eigen::Quaterniond(Eigen::AngleAxisd(0.002, Eigen::Vector3d::UnitY()));
  }
  write_poses(dir_ / "perturbed.csv", perturbed);

  EvalCommand with_model;
  with_model.dataset = ds;
  with_model.poses = dir_ / "perturbed.csv";
  auto a = prepare_eval(with_model);
  ASSERT_TRUE(a) << a.error().message;
  EXPECT_EQ(a->inputs.groundtruth_format, "dataset");
  EXPECT_EQ(a->inputs.cloud_source, "dataset head_model/brain_points.csv");
  EXPECT_EQ(a->options.cloud_frame, CloudFrame::head);
  auto ra = evaluate(a->groundtruth, a->poses, a->cloud, a->options);
  ASSERT_TRUE(ra) << ra.error().message;

  EvalCommand defaults;
  defaults.dataset = euroc_dir();
  defaults.groundtruth = euroc_gt();
  defaults.poses = dir_ / "perturbed.csv";
  auto b = prepare_eval(defaults);
  ASSERT_TRUE(b) << b.error().message;
  auto rb = evaluate(b->groundtruth, b->poses, b->cloud, b->options);
  ASSERT_TRUE(rb) << rb.error().message;

  ASSERT_TRUE(ra->rmse_global_mm && rb->rmse_global_mm);
  EXPECT_GT(*ra->rmse_global_mm, 0.1);
  // CSV round-off of the saved GT and points only.
  EXPECT_NEAR(*ra->rmse_global_mm, *rb->rmse_global_mm, 1e-4);
  EXPECT_LT((ra->cloud_centroid_rig - rb->cloud_centroid_rig).norm(), 1e-6);

  // The one-call API for integration tests gives the same numbers.
  auto loaded = load_dataset(ds);
  ASSERT_TRUE(loaded) << loaded.error().message;
  auto rc = evaluate_dataset(*loaded, a->poses);  // the poses as read back from the CSV
  ASSERT_TRUE(rc) << rc.error().message;
  EXPECT_NEAR(*rc->rmse_global_mm, *ra->rmse_global_mm, 1e-9);
  EXPECT_EQ(rc->frames, 95);
  EXPECT_FALSE(evaluate_dataset(ds_, perturbed));  // EuRoC micro's mav0/ has no GT of its own
}

TEST(EvalInputs, ParseVector3) {
  auto v = parse_vector3("0.1,-2,3e-1");
  ASSERT_TRUE(v);
  EXPECT_EQ(*v, Eigen::Vector3d(0.1, -2, 0.3));
  EXPECT_TRUE(parse_vector3(" 1, 2 ,3"));
  EXPECT_FALSE(parse_vector3("1,2"));
  EXPECT_FALSE(parse_vector3("1,2,3,4"));
  EXPECT_FALSE(parse_vector3("1,2,x"));
  EXPECT_FALSE(parse_vector3("1,2,nan"));
}

}  // namespace
}  // namespace headtrack::eval
