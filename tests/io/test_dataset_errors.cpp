// Malformed datasets: each case is an Error naming the file, the line and the field.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "io/dataset.hpp"
#include "tests/io/io_test_util.hpp"

namespace headtrack {
namespace {

using ::testing::AllOf;
using ::testing::HasSubstr;

class DatasetErrors : public ::testing::Test {
 protected:
  void SetUp() override { dir_ = test::good_dataset("errors"); }
  void TearDown() override { std::filesystem::remove_all(dir_); }

  std::string load_error() {
    auto ds = load_dataset(dir_);
    EXPECT_FALSE(ds.ok());
    return ds.ok() ? std::string() : ds.error().message;
  }
  std::string gt_error(const std::string& text) {
    test::write_file(dir_ / "head_groundtruth" / "data.csv", text);
    return load_error();
  }

  std::filesystem::path dir_;
};

constexpr const char* kGtHeader =
    "#timestamp [ns],p_x [m],p_y [m],p_z [m],q_w [],q_x [],q_y [],q_z []\n";

TEST_F(DatasetErrors, GoodDatasetLoads) {
  auto ds = load_dataset(dir_);
  ASSERT_TRUE(ds.ok()) << ds.error().message;
  EXPECT_EQ(ds->frame_sets.size(), 3u);
  EXPECT_TRUE(ds->groundtruth.empty());
  EXPECT_TRUE(ds->groundtruth_source.empty());
}

TEST_F(DatasetErrors, MissingFolder) {
  auto ds = load_dataset(dir_ / "nope");
  ASSERT_FALSE(ds.ok());
  EXPECT_THAT(ds.error().message, AllOf(HasSubstr("nope"), HasSubstr("not found")));
}

TEST_F(DatasetErrors, NoCameraFolder) {
  std::filesystem::remove_all(dir_ / "cam0");
  std::filesystem::remove_all(dir_ / "cam1");
  EXPECT_THAT(load_error(), HasSubstr("no camera folder cam0/"));
}

TEST_F(DatasetErrors, NonConsecutiveCameraFolders) {
  std::filesystem::rename(dir_ / "cam1", dir_ / "cam2");
  EXPECT_THAT(load_error(), AllOf(HasSubstr("cam1"), HasSubstr("camera folder missing"),
                                  HasSubstr("found cam2")));
}

TEST_F(DatasetErrors, MissingSensorYaml) {
  std::filesystem::remove(dir_ / "cam1" / "sensor.yaml");
  EXPECT_THAT(load_error(), AllOf(HasSubstr("cam1/sensor.yaml"), HasSubstr("not found")));
}

TEST_F(DatasetErrors, SensorYamlErrorPropagates) {
  test::write_file(dir_ / "cam0" / "sensor.yaml",
                   test::replaced(test::sensor_yaml_text(), "[20.0, 21.0", "[20.0, 0.0"));
  EXPECT_THAT(load_error(), AllOf(HasSubstr("cam0/sensor.yaml:19:"), HasSubstr("'intrinsics'")));
}

TEST_F(DatasetErrors, MissingDataCsv) {
  std::filesystem::remove(dir_ / "cam0" / "data.csv");
  EXPECT_THAT(load_error(), AllOf(HasSubstr("cam0/data.csv"), HasSubstr("not found")));
}

TEST_F(DatasetErrors, EmptyDataCsv) {
  test::write_file(dir_ / "cam1" / "data.csv", "#timestamp [ns],filename\n\n");
  EXPECT_THAT(load_error(), AllOf(HasSubstr("cam1/data.csv"), HasSubstr("empty")));
}

TEST_F(DatasetErrors, NonMonotonicDataCsvTimestamps) {
  test::write_file(dir_ / "cam0" / "data.csv",
                   "#timestamp [ns],filename\n1000000000,1000000000.png\n"
                   "1100000000,1100000000.png\n1050000000,1050000000.png\n");
  EXPECT_THAT(load_error(), AllOf(HasSubstr("cam0/data.csv:4:"), HasSubstr("'timestamp [ns]'"),
                                  HasSubstr("must increase")));
  test::write_file(dir_ / "cam0" / "data.csv",
                   "#timestamp [ns],filename\n1000000000,1000000000.png\n"
                   "1000000000,1050000000.png\n");
  EXPECT_THAT(load_error(), HasSubstr("cam0/data.csv:3:"));
}

TEST_F(DatasetErrors, WrongColumnCountInDataCsv) {
  test::write_file(dir_ / "cam0" / "data.csv",
                   "#timestamp [ns],filename\n1000000000,1000000000.png\n1050000000\n");
  EXPECT_THAT(load_error(), AllOf(HasSubstr("cam0/data.csv:3:"), HasSubstr("expected 2 columns"),
                                  HasSubstr("found 1")));
}

TEST_F(DatasetErrors, NonNumericTimestamp) {
  test::write_file(dir_ / "cam0" / "data.csv",
                   "#timestamp [ns],filename\n1000000000,1000000000.png\n10x0,1050000000.png\n");
  EXPECT_THAT(load_error(), AllOf(HasSubstr("cam0/data.csv:3:"), HasSubstr("'timestamp [ns]'"),
                                  HasSubstr("'10x0' is not an integer")));
}

TEST_F(DatasetErrors, EmptyFilename) {
  test::write_file(dir_ / "cam0" / "data.csv", "#timestamp [ns],filename\n1000000000,\n");
  EXPECT_THAT(load_error(), AllOf(HasSubstr("cam0/data.csv:2:"), HasSubstr("'filename'")));
}

TEST_F(DatasetErrors, MissingImagesAreSkippedWithOneWarning) {
  test::write_file(dir_ / "cam1" / "data.csv",
                   "#timestamp [ns],filename\n1000000000,1000000000.png\n"
                   "1050000000,1050000000.png\n1100000000,1100000000.png\n"
                   "1150000000,1150000000.png\n1200000000,1200000000.png\n");
  auto ds = load_dataset(dir_);
  ASSERT_TRUE(ds.ok()) << ds.error().message;
  EXPECT_EQ(ds->cams[1].skipped_missing, 2);
  EXPECT_EQ(ds->cams[1].images.size(), 3u);
  ASSERT_EQ(ds->warnings.size(), 1u);
  EXPECT_THAT(ds->warnings[0],
              AllOf(HasSubstr("cam1/data.csv"), HasSubstr("skipped 2 of 5"), HasSubstr("line 5")));
}

TEST_F(DatasetErrors, AllImagesMissing) {
  std::filesystem::remove_all(dir_ / "cam0" / "data");
  EXPECT_THAT(load_error(), AllOf(HasSubstr("cam0/data.csv"), HasSubstr("none of the 3")));
}

TEST_F(DatasetErrors, CheckImagesFindsTruncatedPng) {
  const auto png = dir_ / "cam1" / "data" / "1050000000.png";
  std::filesystem::resize_file(png, std::filesystem::file_size(png) - 20);
  EXPECT_TRUE(load_dataset(dir_).ok());  // not decoded by default
  auto ds = load_dataset(dir_, DatasetOptions{.sync_tolerance_ns = {}, .check_images = true});
  ASSERT_FALSE(ds.ok());
  EXPECT_THAT(ds.error().message, AllOf(HasSubstr("1050000000.png"), HasSubstr("truncated"),
                                        HasSubstr("cam1/data.csv:3")));
}

TEST_F(DatasetErrors, CheckImagesFindsWrongSize) {
  cv::imwrite((dir_ / "cam0" / "data" / "1100000000.png").string(), test::test_image(0, 10, 12));
  auto ds = load_dataset(dir_, DatasetOptions{.sync_tolerance_ns = {}, .check_images = true});
  ASSERT_FALSE(ds.ok());
  EXPECT_THAT(ds.error().message,
              AllOf(HasSubstr("1100000000.png"), HasSubstr("10x12"), HasSubstr("expected 16x12")));
}

TEST_F(DatasetErrors, GroundtruthZeroNormQuaternion) {
  EXPECT_THAT(gt_error(std::string(kGtHeader) + "1000000000,0,0,0.5,1,0,0,0\n"
                                                "1050000000,0,0,0.5,0,0,0,0\n"),
              AllOf(HasSubstr("head_groundtruth/data.csv:3:"), HasSubstr("q_w []"),
                    HasSubstr("zero norm")));
}

TEST_F(DatasetErrors, GroundtruthNonMonotonicTimestamps) {
  EXPECT_THAT(gt_error(std::string(kGtHeader) + "1000000000,0,0,0.5,1,0,0,0\n"
                                                "1000000000,0,0,0.5,1,0,0,0\n"),
              AllOf(HasSubstr("head_groundtruth/data.csv:3:"), HasSubstr("'timestamp [ns]'"),
                    HasSubstr("must increase")));
}

TEST_F(DatasetErrors, GroundtruthWrongColumnCount) {
  EXPECT_THAT(gt_error(std::string(kGtHeader) + "1000000000,0,0,0.5,1,0,0\n"),
              AllOf(HasSubstr("head_groundtruth/data.csv:2:"), HasSubstr("at least 8 columns"),
                    HasSubstr("found 7")));
}

TEST_F(DatasetErrors, GroundtruthNonNumericAndNonFinite) {
  EXPECT_THAT(gt_error(std::string(kGtHeader) + "1000000000,0,abc,0.5,1,0,0,0\n"),
              AllOf(HasSubstr("head_groundtruth/data.csv:2:"), HasSubstr("'p_y [m]'"),
                    HasSubstr("not a number")));
  EXPECT_THAT(gt_error(std::string(kGtHeader) + "1000000000,0,0,nan,1,0,0,0\n"),
              AllOf(HasSubstr("head_groundtruth/data.csv:2:"), HasSubstr("'p_z [m]'"),
                    HasSubstr("not finite")));
  EXPECT_THAT(gt_error(std::string(kGtHeader) + "1000000000,0,0,0,1,0,0,inf\n"),
              AllOf(HasSubstr("'q_z []'"), HasSubstr("not finite")));
}

TEST_F(DatasetErrors, GroundtruthEmpty) {
  EXPECT_THAT(gt_error(kGtHeader),
              AllOf(HasSubstr("head_groundtruth/data.csv"), HasSubstr("no pose rows")));
}

TEST_F(DatasetErrors, BrainPointsMalformed) {
  test::write_file(dir_ / "head_model" / "brain_points.csv",
                   "#x [m],y [m],z [m]\n0.1,0.2,0.3\n0.1,0.2\n");
  EXPECT_THAT(load_error(), AllOf(HasSubstr("brain_points.csv:3:"), HasSubstr("expected 3")));
  test::write_file(dir_ / "head_model" / "brain_points.csv", "#x [m],y [m],z [m]\n0.1,y,0.3\n");
  EXPECT_THAT(load_error(), AllOf(HasSubstr("brain_points.csv:2:"), HasSubstr("'y [m]'")));
}

TEST_F(DatasetErrors, FaceLandmarksMalformed) {
  test::write_file(dir_ / "head_model" / "face_landmarks.csv",
                   "#name,x [m],y [m],z [m]\nnose,0,0,0.1\nnose,0,0,0.2\n");
  EXPECT_THAT(load_error(), AllOf(HasSubstr("face_landmarks.csv:3:"), HasSubstr("'name'"),
                                  HasSubstr("duplicate")));
  test::write_file(dir_ / "head_model" / "face_landmarks.csv",
                   "#name,x [m],y [m],z [m]\nnose,0,0,1e999\n");
  EXPECT_THAT(load_error(), AllOf(HasSubstr("face_landmarks.csv:2:"), HasSubstr("'z [m]'")));
}

}  // namespace
}  // namespace headtrack
