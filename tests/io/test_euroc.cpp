// The real EuRoC V1_01_easy micro dataset loads unchanged (../shared/data).
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <fstream>

#include <opencv2/core.hpp>

#include "io/dataset.hpp"
#include "tests/common/test_data.hpp"

namespace headtrack {
namespace {

using ::testing::AllOf;
using ::testing::HasSubstr;

const char* kEuroc = "euroc_v1_01_easy_micro";

TEST(EurocDataset, LoadsMicroDatasetUnchanged) {
  HEADTRACK_REQUIRE_SHARED(kEuroc);
  const auto dir = test::shared_data_dir() / kEuroc;
  for (const auto& path : {dir, dir / "mav0"}) {
    auto ds = load_dataset(path);
    ASSERT_TRUE(ds.ok()) << ds.error().message;
    EXPECT_EQ(ds->root.filename(), "mav0");
    ASSERT_EQ(ds->cams.size(), 2u);
    EXPECT_EQ(ds->cams[0].images.size(), 95u);
    EXPECT_EQ(ds->cams[1].images.size(), 95u);
    EXPECT_EQ(ds->cams[0].skipped_missing, 0);
    EXPECT_EQ(ds->cams[1].skipped_missing, 4);
    ASSERT_EQ(ds->warnings.size(), 1u);
    EXPECT_THAT(ds->warnings[0], AllOf(HasSubstr("cam1/data.csv"), HasSubstr("skipped 4")));
    ASSERT_EQ(ds->frame_sets.size(), 95u);
    for (const FrameSet& s : ds->frame_sets) {
      EXPECT_GE(s.image[0], 0);
      EXPECT_GE(s.image[1], 0);
    }
    EXPECT_EQ(ds->frame_sets.front().t_ns, 1403715273262142976);
    EXPECT_EQ(ds->frame_sets.back().t_ns, 1403715277962142976);
    EXPECT_TRUE(ds->groundtruth.empty());  // state_groundtruth_estimate0/data.csv not shipped

    const CameraModel& c0 = ds->cams[0].model;
    const CameraModel& c1 = ds->cams[1].model;
    EXPECT_EQ(c0.width, 752);
    EXPECT_EQ(c0.height, 480);
    EXPECT_EQ(c0.rate_hz, 20.0);
    EXPECT_EQ(c0.fu, 458.654);
    EXPECT_EQ(c0.fv, 457.296);
    EXPECT_EQ(c0.cu, 367.215);
    EXPECT_EQ(c0.cv, 248.375);
    EXPECT_EQ(c0.distortion,
              (std::array<double, 4>{-0.28340811, 0.07395907, 0.00019359, 1.76187114e-05}));
    EXPECT_EQ(c1.fu, 457.587);
    EXPECT_EQ(c1.cv, 255.238);
    EXPECT_EQ(c1.distortion[3], -3.55590700e-05);
    Eigen::Matrix4d T_BS0;
    T_BS0 << 0.0148655429818, -0.999880929698, 0.00414029679422, -0.0216401454975, 0.999557249008,
        0.0149672133247, 0.025715529948, -0.064676986768, -0.0257744366974, 0.00375618835797,
        0.999660727178, 0.00981073058949, 0.0, 0.0, 0.0, 1.0;
    EXPECT_TRUE(c0.T_rig_cam.matrix() == T_BS0);
    const double baseline = (c0.center_rig() - c1.center_rig()).norm();
    EXPECT_NEAR(baseline, 0.1101, 2e-4);
  }
}

TEST(EurocDataset, FirstImageDecodes) {
  HEADTRACK_REQUIRE_SHARED(kEuroc);
  auto ds = load_dataset(test::shared_data_dir() / kEuroc);
  ASSERT_TRUE(ds.ok()) << ds.error().message;
  const CameraStream& cam = ds->cams[1];
  auto img = load_image(cam.images.front().path, cam.model.width, cam.model.height);
  ASSERT_TRUE(img.ok()) << img.error().message;
  EXPECT_EQ(img->cols, 752);
  EXPECT_EQ(img->rows, 480);
}

TEST(EurocBodyGroundtruth, LoadsOpenVinsFile) {
  HEADTRACK_REQUIRE_SHARED(kEuroc);
  const auto file = test::shared_data_dir() / kEuroc / "groundtruth_openvins" / "V1_01_easy.csv";
  auto gt = load_euroc_body_groundtruth_csv(file);
  ASSERT_TRUE(gt.ok()) << gt.error().message;
  ASSERT_EQ(gt->size(), 2895u);
  EXPECT_EQ(gt->front().t_ns, 1403715273262142976);
  // First row: p = (0.878895, 2.1834, 0.948427), q = (0.069433, -0.824237, -0.106942, -0.551702).
  Eigen::Isometry3d T_W_B = Eigen::Isometry3d::Identity();
  T_W_B.linear() =
      Eigen::Quaterniond(0.069433, -0.824237, -0.106942, -0.551702).normalized().toRotationMatrix();
  T_W_B.translation() = Eigen::Vector3d(0.878895, 2.1834, 0.948427);
  EXPECT_LT((gt->front().T_rig_head.matrix() - T_W_B.inverse().matrix()).norm(), 1e-12);
  EXPECT_LT((gt->front().T_rig_head * T_W_B.translation()).norm(), 1e-12);
}

TEST(EurocBodyGroundtruth, LoadsTheOriginalViconFileInTumLayout) {
  HEADTRACK_REQUIRE_SHARED(kEuroc);
  const auto file = test::shared_data_dir() / kEuroc / "groundtruth_openvins" / "V1_01_easy_original.txt";
  auto gt = load_tum_body_groundtruth_txt(file);
  ASSERT_TRUE(gt.ok()) << gt.error().message;
  ASSERT_EQ(gt->size(), 28712u);
  // First row: 1403715274.30214 0.878612 2.142470 0.947262 -0.828459 -0.058956 -0.553641 0.060514
  EXPECT_NEAR(double(gt->front().t_ns), 1403715274302140000.0, 512.0);
  Eigen::Isometry3d T_W_B = Eigen::Isometry3d::Identity();
  T_W_B.linear() =
      Eigen::Quaterniond(0.060514, -0.828459, -0.058956, -0.553641).normalized().toRotationMatrix();
  T_W_B.translation() = Eigen::Vector3d(0.878612, 2.142470, 0.947262);
  EXPECT_LT((gt->front().T_rig_head.matrix() - T_W_B.inverse().matrix()).norm(), 1e-9);
}

TEST(EurocBodyGroundtruth, MalformedTumRowsAreErrorsNamingFileAndLine) {
  const auto dir = test::temp_dir("tum-bad");
  const auto write = [&](const std::string& text) {
    std::ofstream(dir / "gt.txt") << text;
    return load_tum_body_groundtruth_txt(dir / "gt.txt");
  };
  const std::string ok_row = "1.0 0 0 0 0 0 0 1\n";
  EXPECT_TRUE(write("# timestamp(s) tx ty tz qx qy qz qw\n" + ok_row).ok());
  for (const auto& [text, message] : std::vector<std::pair<std::string, std::string>>{
           {ok_row + "2.0 0 0 0 0 0 0\n", ":2: expected 8 numbers"},
           {ok_row + "2.0 0 0 0 0 0 0 1 9\n", ":2: more than 8 fields"},
           {ok_row + "0.5 0 0 0 0 0 0 1\n", ":2: timestamp"},
           {ok_row + "2.0 0 0 nan 0 0 0 1\n", ":2: expected 8 numbers"},
           {"3.0 0 0 0 0 0 0 0\n", ":1: quaternion has zero norm"},
           {"# only a comment\n", "no pose rows"}}) {
    auto r = write(text);
    ASSERT_FALSE(r.ok()) << text;
    EXPECT_NE(r.error().message.find((dir / "gt.txt").string()), std::string::npos) << r.error().message;
    EXPECT_NE(r.error().message.find(message), std::string::npos) << r.error().message;
  }
}

}  // namespace
}  // namespace headtrack
