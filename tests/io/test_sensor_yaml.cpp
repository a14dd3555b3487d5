// sensor.yaml: EuRoC quirks accepted, every malformed case an Error naming file, line and key.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "io/dataset.hpp"
#include "tests/io/io_test_util.hpp"

namespace headtrack {
namespace {

using ::testing::AllOf;
using ::testing::HasSubstr;

class SensorYaml : public ::testing::Test {
 protected:
  void SetUp() override { file_ = test::temp_dir("sensor-yaml") / "sensor.yaml"; }
  void TearDown() override { std::filesystem::remove_all(file_.parent_path()); }

  // Loads a sensor.yaml whose text is the good one with one substitution; returns the error.
  std::string error_for(const std::string& from, const std::string& to) {
    test::write_file(file_, test::replaced(test::sensor_yaml_text(), from, to));
    auto cam = load_sensor_yaml(file_, "cam0");
    EXPECT_FALSE(cam.ok()) << "accepted " << to;
    return cam.ok() ? std::string() : cam.error().message;
  }

  std::filesystem::path file_;
};

TEST_F(SensorYaml, LoadsEurocStyleFileWithDirectiveAndComments) {
  test::write_file(file_, test::sensor_yaml_text(0.25));
  auto cam = load_sensor_yaml(file_, "cam3");
  ASSERT_TRUE(cam.ok()) << cam.error().message;
  EXPECT_EQ(cam->name, "cam3");
  EXPECT_EQ(cam->width, 16);
  EXPECT_EQ(cam->height, 12);
  EXPECT_EQ(cam->fu, 20.0);
  EXPECT_EQ(cam->fv, 21.0);
  EXPECT_EQ(cam->cu, 7.5);
  EXPECT_EQ(cam->cv, 5.5);
  EXPECT_EQ(cam->distortion, (std::array<double, 4>{-0.1, 0.01, 0.001, -0.002}));
  EXPECT_EQ(cam->rate_hz, 20.0);
  EXPECT_EQ(cam->T_rig_cam.translation(), Eigen::Vector3d(0.25, 0, 0));
}

TEST_F(SensorYaml, SaveLoadRoundTripIsExact) {
  CameraModel cam;
  cam.name = "cam1";
  cam.width = 752;
  cam.height = 480;
  cam.fu = 458.654;
  cam.fv = 457.29600000000005;
  cam.cu = 367.215;
  cam.cv = 248.375;
  cam.distortion = {-0.28340811, 0.07395907, 0.00019359, 1.76187114e-05};
  cam.rate_hz = 1.0 / 3.0;
  cam.T_rig_cam.linear() =
      Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  cam.T_rig_cam.translation() = Eigen::Vector3d(0.1 / 3, -0.2, 1e-17);
  ASSERT_TRUE(save_sensor_yaml(file_, cam, "a \"quoted\" comment: with colon").ok());
  EXPECT_EQ(test::read_file(file_).find("%YAML"), std::string::npos);
  auto back = load_sensor_yaml(file_, "cam1");
  ASSERT_TRUE(back.ok()) << back.error().message;
  EXPECT_EQ(back->width, cam.width);
  EXPECT_EQ(back->height, cam.height);
  EXPECT_EQ(back->fu, cam.fu);
  EXPECT_EQ(back->fv, cam.fv);
  EXPECT_EQ(back->cu, cam.cu);
  EXPECT_EQ(back->cv, cam.cv);
  EXPECT_EQ(back->distortion, cam.distortion);
  EXPECT_EQ(back->rate_hz, cam.rate_hz);
  EXPECT_TRUE(back->T_rig_cam.matrix() == cam.T_rig_cam.matrix());
}

TEST_F(SensorYaml, SaveRefusesInvalidCamera) {
  CameraModel cam;  // zero resolution and focal length
  auto r = save_sensor_yaml(file_, cam);
  ASSERT_FALSE(r.ok());
  EXPECT_THAT(r.error().message, HasSubstr("sensor.yaml"));
}

TEST_F(SensorYaml, MissingFileNamesFile) {
  auto cam = load_sensor_yaml(file_, "cam0");
  ASSERT_FALSE(cam.ok());
  EXPECT_THAT(cam.error().message, AllOf(HasSubstr("sensor.yaml"), HasSubstr("not found")));
}

TEST_F(SensorYaml, MissingKeyNamesKey) {
  EXPECT_THAT(error_for("intrinsics: [20.0, 21.0, 7.5, 5.5] #fu, fv, cu, cv\n", ""),
              AllOf(HasSubstr("sensor.yaml"), HasSubstr("missing key 'intrinsics'")));
  EXPECT_THAT(error_for("T_BS:", "T_XX:"), HasSubstr("missing key 'T_BS'"));
  EXPECT_THAT(error_for("  rows: 4\n", ""), HasSubstr("missing key 'T_BS.rows'"));
  EXPECT_THAT(error_for("camera_model: pinhole\n", ""), HasSubstr("'camera_model'"));
  EXPECT_THAT(error_for("distortion_model: radial-tangential\n", ""),
              HasSubstr("'distortion_model'"));
  EXPECT_THAT(error_for("distortion_coefficients", "distortion_coeffs"),
              HasSubstr("'distortion_coefficients'"));
}

TEST_F(SensorYaml, MatrixDataNot16Numbers) {
  EXPECT_THAT(error_for("0.0, 0.0, 0.0, 1.0]", "0.0, 0.0, 1.0]"),
              AllOf(HasSubstr("sensor.yaml:10:"), HasSubstr("'T_BS.data'"), HasSubstr("16"),
                    HasSubstr("found 15")));
}

TEST_F(SensorYaml, MatrixRowsColsNot4) {
  EXPECT_THAT(error_for("  rows: 4", "  rows: 3"),
              AllOf(HasSubstr("sensor.yaml:9:"), HasSubstr("'T_BS.rows'"), HasSubstr("must be 4")));
  EXPECT_THAT(
      error_for("  cols: 4", "  cols: four"),
      AllOf(HasSubstr("sensor.yaml:8:"), HasSubstr("'T_BS.cols'"), HasSubstr("not an integer")));
}

TEST_F(SensorYaml, NonNumericField) {
  EXPECT_THAT(error_for("[20.0, 21.0,", "[20.0, abc,"),
              AllOf(HasSubstr("sensor.yaml:19:"), HasSubstr("'intrinsics[1]'"),
                    HasSubstr("'abc' is not a number")));
  EXPECT_THAT(error_for("0.0, 1.0, 0.0, 0.0,", "0.0, 1.0, x, 0.0,"),
              AllOf(HasSubstr("sensor.yaml:11:"), HasSubstr("'T_BS.data[6]'")));
  EXPECT_THAT(error_for("rate_hz: 20", "rate_hz: fast"),
              AllOf(HasSubstr("sensor.yaml:16:"), HasSubstr("'rate_hz'")));
}

TEST_F(SensorYaml, NonFiniteNumber) {
  EXPECT_THAT(error_for("[-0.1, 0.01", "[.nan, 0.01"),
              AllOf(HasSubstr("sensor.yaml:21:"), HasSubstr("'distortion_coefficients[0]'"),
                    HasSubstr("not finite")));
  EXPECT_THAT(
      error_for("7.5, 5.5]", "7.5, .inf]"),
      AllOf(HasSubstr("sensor.yaml:19:"), HasSubstr("'intrinsics[3]'"), HasSubstr("not finite")));
}

TEST_F(SensorYaml, NonPositiveFocalLength) {
  EXPECT_THAT(
      error_for("[20.0, 21.0,", "[-20.0, 21.0,"),
      AllOf(HasSubstr("sensor.yaml:19:"), HasSubstr("'intrinsics'"), HasSubstr("positive")));
  EXPECT_THAT(error_for("[20.0, 21.0,", "[20.0, 0,"), HasSubstr("'intrinsics'"));
  EXPECT_THAT(error_for("[20.0, 21.0, 7.5, 5.5]", "[20.0, 21.0, 7.5]"),
              AllOf(HasSubstr("'intrinsics'"), HasSubstr("expected 4 numbers")));
}

TEST_F(SensorYaml, ResolutionMissingOrNonPositive) {
  EXPECT_THAT(error_for("resolution: [16, 12]\n", ""),
              AllOf(HasSubstr("sensor.yaml"), HasSubstr("missing key 'resolution'")));
  EXPECT_THAT(
      error_for("resolution: [16, 12]", "resolution: [0, 12]"),
      AllOf(HasSubstr("sensor.yaml:17:"), HasSubstr("'resolution'"), HasSubstr("positive")));
  EXPECT_THAT(error_for("resolution: [16, 12]", "resolution: [16]"),
              AllOf(HasSubstr("sensor.yaml:17:"), HasSubstr("'resolution'")));
  EXPECT_THAT(error_for("resolution: [16, 12]", "resolution: [16, 12.5]"),
              AllOf(HasSubstr("sensor.yaml:17:"), HasSubstr("'resolution[1]'")));
}

TEST_F(SensorYaml, UnsupportedModels) {
  EXPECT_THAT(error_for("camera_model: pinhole", "camera_model: omni"),
              AllOf(HasSubstr("sensor.yaml:18:"), HasSubstr("'camera_model'"),
                    HasSubstr("unsupported 'omni'")));
  EXPECT_THAT(error_for("distortion_model: radial-tangential", "distortion_model: equidistant"),
              AllOf(HasSubstr("sensor.yaml:20:"), HasSubstr("'distortion_model'"),
                    HasSubstr("unsupported 'equidistant'")));
}

TEST_F(SensorYaml, RotationNotOrthonormal) {
  EXPECT_THAT(
      error_for("data: [1.0, 0.0,", "data: [1.001, 0.0,"),
      AllOf(HasSubstr("sensor.yaml:10:"), HasSubstr("'T_BS.data'"), HasSubstr("not orthonormal")));
  // A reflection is orthonormal but not a rotation.
  EXPECT_THAT(error_for("0.0, 0.0, 1.0, 0.0,", "0.0, 0.0, -1.0, 0.0,"),
              HasSubstr("not orthonormal"));
}

TEST_F(SensorYaml, LastRowNot0001) {
  EXPECT_THAT(error_for("0.0, 0.0, 0.0, 1.0]", "0.0, 0.0, 0.5, 1.0]"),
              AllOf(HasSubstr("sensor.yaml:10:"), HasSubstr("'T_BS.data'"),
                    HasSubstr("last row must be 0 0 0 1")));
}

TEST_F(SensorYaml, SyntaxErrorKeepsLineNumbersDespiteDirective) {
  const std::string msg = error_for("rate_hz: 20\n", "rate_hz: [20\n");
  EXPECT_THAT(msg, AllOf(HasSubstr("sensor.yaml:"), HasSubstr("YAML error")));
  // A key error after the rewritten directive line reports the real line.
  EXPECT_THAT(error_for("camera_model: pinhole", "camera_model: [pinhole]"),
              AllOf(HasSubstr("sensor.yaml:18:"), HasSubstr("'camera_model'")));
}

TEST_F(SensorYaml, WrongSensorType) {
  EXPECT_THAT(error_for("sensor_type: camera", "sensor_type: imu"),
              AllOf(HasSubstr("sensor.yaml:3:"), HasSubstr("'sensor_type'")));
}

TEST_F(SensorYaml, AcceptsPlainYamlAndMissingRate) {
  test::write_file(
      file_, test::replaced(test::replaced(test::sensor_yaml_text(), "%YAML:1.0\n", "# plain\n"),
                            "rate_hz: 20\n", ""));
  auto cam = load_sensor_yaml(file_, "cam0");
  ASSERT_TRUE(cam.ok()) << cam.error().message;
  EXPECT_EQ(cam->rate_hz, 0.0);
}

}  // namespace
}  // namespace headtrack
