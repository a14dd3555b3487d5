// Scanner-frame conversion: file formats, rigidity checks, and the conjugation
// M_scanner = T_s_t M T_s_t^-1 against points mapped by hand.
#include <gtest/gtest.h>

#include <fstream>

#include "io/outputs/scanner_frame.hpp"
#include "tests/common/test_data.hpp"
#include "tests/outputs/sample_pose.hpp"

namespace headtrack {
namespace {

namespace fs = std::filesystem;

fs::path write(const fs::path& dir, const std::string& name, const std::string& text) {
  std::ofstream(dir / name) << text;
  return dir / name;
}

// 90 degrees about z, translation (0.1, 0.2, 0.3) m.
const char* kRotZ90 =
    "T_scanner_tracker:\n  rows: 4\n  cols: 4\n"
    "  data: [0, -1, 0, 0.1,  1, 0, 0, 0.2,  0, 0, 1, 0.3,  0, 0, 0, 1]\n";

TEST(ScannerFrame, LoadsEurocStyleMatrixInMetres) {
  const auto dir = test::temp_dir("scanner-frame-load");
  auto cal = load_scanner_calibration(write(dir, "cal.yaml", kRotZ90));
  ASSERT_TRUE(cal) << cal.error().message;
  EXPECT_NEAR((cal->T_scanner_tracker_mm.translation() - Eigen::Vector3d(100, 200, 300)).norm(), 0, 1e-9);
  EXPECT_NEAR(cal->T_scanner_tracker_mm.rotation()(0, 1), -1, 1e-12);

  auto list = load_scanner_calibration(write(dir, "list.yaml",
      "translation_unit: mm\nT_scanner_tracker: [1,0,0,5, 0,1,0,6, 0,0,1,7, 0,0,0,1]\n"));
  ASSERT_TRUE(list) << list.error().message;
  EXPECT_NEAR((list->T_scanner_tracker_mm.translation() - Eigen::Vector3d(5, 6, 7)).norm(), 0, 1e-12);
  fs::remove_all(dir);
}

TEST(ScannerFrame, BadFilesNameFileAndProblem) {
  const auto dir = test::temp_dir("scanner-frame-bad");
  auto expect_error = [&](const std::string& name, const std::string& text, const std::string& needle) {
    auto r = load_scanner_calibration(write(dir, name, text));
    ASSERT_FALSE(r) << name;
    EXPECT_NE(r.error().message.find(name), std::string::npos) << r.error().message;
    EXPECT_NE(r.error().message.find(needle), std::string::npos) << r.error().message;
  };
  expect_error("scaled.yaml", "T_scanner_tracker: [2,0,0,0, 0,1,0,0, 0,0,1,0, 0,0,0,1]\n", "not orthonormal");
  expect_error("mirror.yaml", "T_scanner_tracker: [-1,0,0,0, 0,1,0,0, 0,0,1,0, 0,0,0,1]\n", "determinant");
  expect_error("row.yaml", "T_scanner_tracker: [1,0,0,0, 0,1,0,0, 0,0,1,0, 0,0,1,1]\n", "last row");
  expect_error("short.yaml", "T_scanner_tracker: [1,0,0,0]\n", "16 numbers");
  expect_error("text.yaml", "T_scanner_tracker: [1,0,0,a, 0,1,0,0, 0,0,1,0, 0,0,0,1]\n", "element 3");
  expect_error("dims.yaml", "T_scanner_tracker: {rows: 3, cols: 4, data: [1]}\n", "rows/cols");
  expect_error("missing.yaml", "T_BS: [1]\n", "unknown key 'T_BS'");
  expect_error("unit.yaml", std::string(kRotZ90) + "translation_unit: inch\n", "translation_unit");
  expect_error("syntax.yaml", "T_scanner_tracker: [1, 2\n", "line");
  auto none = load_scanner_calibration(dir / "absent.yaml");
  ASSERT_FALSE(none);
  EXPECT_NE(none.error().message.find("absent.yaml: cannot read"), std::string::npos);
  fs::remove_all(dir);
}

TEST(ScannerFrame, IdentityCalibrationChangesOnlyTheFrame) {
  PublishedPose p = test::sample_pose();
  p.frame = PoseFrame::tracker;
  const PublishedPose before = p;
  to_scanner_frame(p, ScannerCalibration{});
  EXPECT_EQ(p.frame, PoseFrame::scanner);
  EXPECT_NEAR(p.q.angularDistance(before.q), 0, 1e-12);
  EXPECT_NEAR((p.t_mm - before.t_mm).norm(), 0, 1e-12);
  for (size_t i = 0; i < 6; ++i) EXPECT_FLOAT_EQ(p.covariance_diag[i], before.covariance_diag[i]);
}

TEST(ScannerFrame, ConjugationMovesScannerPointsLikeTrackerPoints) {
  const auto dir = test::temp_dir("scanner-frame-math");
  auto cal = load_scanner_calibration(write(dir, "cal.yaml", kRotZ90));
  ASSERT_TRUE(cal);
  PublishedPose p = test::sample_pose();
  p.frame = PoseFrame::tracker;
  const Eigen::Isometry3d M_t = Eigen::Translation3d(p.t_mm) * p.q;
  to_scanner_frame(p, *cal);
  const Eigen::Isometry3d M_s = Eigen::Translation3d(p.t_mm) * p.q;
  const Eigen::Isometry3d& T = cal->T_scanner_tracker_mm;
  // A point of the head, moved in the tracker frame and then mapped, lands where the scanner
  // frame motion moves the mapped point.
  for (const Eigen::Vector3d& x_t : {Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(80, -40, 500), Eigen::Vector3d(-90, 100, 700)}) {
    const Eigen::Vector3d expected = T * (M_t * x_t);
    const Eigen::Vector3d got = M_s * (T * x_t);
    EXPECT_NEAR((expected - got).norm(), 0, 1e-9);
  }
  // Rotation about z by 90 degrees swaps x and y variances.
  EXPECT_FLOAT_EQ(p.covariance_diag[0], 2e-8f);
  EXPECT_FLOAT_EQ(p.covariance_diag[1], 1e-8f);
  EXPECT_FLOAT_EQ(p.covariance_diag[5], 3e-4f);
  // Known case: rotation of 90 degrees about tracker x becomes rotation about scanner y.
  PublishedPose r;
  r.q = Eigen::Quaterniond(Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitX()));
  r.t_mm = Eigen::Vector3d(1, 0, 0);
  ScannerCalibration rot_only;
  rot_only.T_scanner_tracker_mm.linear() = cal->T_scanner_tracker_mm.linear();
  to_scanner_frame(r, rot_only);
  EXPECT_NEAR(r.q.angularDistance(Eigen::Quaterniond(Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitY()))), 0, 1e-12);
  EXPECT_NEAR((r.t_mm - Eigen::Vector3d(0, 1, 0)).norm(), 0, 1e-12);
  // Already converted: untouched.
  const PublishedPose again = r;
  to_scanner_frame(r, *cal);
  EXPECT_EQ(r.t_mm, again.t_mm);
  fs::remove_all(dir);
}

TEST(ScannerFrame, LostIdentityPoseStaysIdentity) {
  const auto dir = test::temp_dir("scanner-frame-lost");
  auto cal = load_scanner_calibration(write(dir, "cal.yaml", kRotZ90));
  ASSERT_TRUE(cal);
  PublishedPose p;  // lost, identity
  to_scanner_frame(p, *cal);
  EXPECT_NEAR(p.q.angularDistance(Eigen::Quaterniond::Identity()), 0, 1e-12);
  EXPECT_NEAR(p.t_mm.norm(), 0, 1e-9);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace headtrack
