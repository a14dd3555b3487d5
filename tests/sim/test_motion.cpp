// Motion programmes stay within their documented ranges; robot steps are exact.
#include <gtest/gtest.h>

#include <cmath>

#include "pipeline/core/rigid.hpp"
#include "tools/sim/motion.hpp"

namespace headtrack::sim {
namespace {

constexpr double kDeg = M_PI / 180.0;

Motion make(const std::string& name, double seconds, uint64_t seed = 1, double scale = 1.0) {
  MotionOptions o;
  o.name = name;
  o.sequence_s = seconds;
  o.seed = seed;
  o.scale = scale;
  auto m = make_motion(o);
  EXPECT_TRUE(m) << (m ? "" : m.error().message);
  return *m;
}

TEST(Motion, ClinicalStaysWithinFiveDegreesAndSevenMillimetres) {
  for (uint64_t seed : {1u, 2u, 3u, 42u}) {
    const Motion m = make("clinical", 300, seed);
    double max_deg = 0, max_mm = 0;
    for (double t = 0; t <= 300; t += 0.01) {
      const Eigen::Isometry3d T = m.pose(t);
      max_deg = std::max(max_deg, rotation_angle(T.linear()) / kDeg);
      max_mm = std::max(max_mm, T.translation().norm() * 1e3);
    }
    EXPECT_LE(max_deg, 5.0) << "seed " << seed;
    EXPECT_LE(max_mm, 7.0) << "seed " << seed;
    EXPECT_GT(max_deg, 0.5) << "seed " << seed << ": should actually move";
  }
  EXPECT_TRUE(make("clinical", 10).pose(0).isApprox(Eigen::Isometry3d::Identity(), 1e-12));
}

TEST(Motion, RobotTranslationStepsAreExactUnitIncrementsAlongHeadFeetAxis) {
  const double rate = 30, seconds = 110 / rate;
  const Motion m = make("robot-steps-z", seconds);
  const double block = seconds / 11, move = std::min(0.25 * block, 1.0);
  std::vector<bool> seen(11, false);
  for (int f = 0; f < 110; ++f) {
    const double t = f / rate;
    const int b = std::min(10, static_cast<int>(t / block));
    if (b > 0 && t - b * block < move) continue;  // the robot is moving
    const Eigen::Isometry3d T = m.pose(t);
    EXPECT_EQ(T.linear(), Eigen::Matrix3d::Identity()) << f;
    EXPECT_NEAR(T.translation().x(), 0.0, 1e-15);
    EXPECT_NEAR(T.translation().y(), 0.001 * b, 1e-15) << "frame " << f;
    EXPECT_NEAR(T.translation().z(), 0.0, 1e-15);
    seen[static_cast<size_t>(b)] = true;
  }
  for (int b = 0; b <= 10; ++b) EXPECT_TRUE(seen[static_cast<size_t>(b)]) << b << " mm never held";
}

TEST(Motion, RobotRotationStepsAreExactUnitDegreesAboutHeadFeetAxis) {
  const double rate = 60, seconds = 220 / rate;
  const Motion m = make("robot-steps-rot", seconds);
  const double block = seconds / 11, move = std::min(0.25 * block, 1.0);
  for (int f = 0; f < 220; ++f) {
    const double t = f / rate;
    const int b = std::min(10, static_cast<int>(t / block));
    if (b > 0 && t - b * block < move) continue;
    const Eigen::Isometry3d T = m.pose(t);
    const Eigen::AngleAxisd aa(T.linear());
    EXPECT_NEAR(aa.angle(), b * kDeg, 1e-12) << "frame " << f;
    if (b > 0) {
      EXPECT_NEAR(aa.axis().y(), 1.0, 1e-12);
    }
    // About the head centre: the origin does not move.
    EXPECT_LT(T.translation().norm(), 1e-15);
  }
}

TEST(Motion, RobotPosesAreNineteenHeldPosesWithinTenMillimetresAndDegrees) {
  const double seconds = 200 / 30.0;
  const Motion m = make("robot-poses", seconds, 5);
  const double block = seconds / 20, move = std::min(0.25 * block, 1.0);
  int distinct = 0;
  for (int b = 0; b < 20; ++b) {
    const Eigen::Isometry3d a = m.pose(b * block + move + 1e-3), c = m.pose((b + 1) * block - 1e-3);
    EXPECT_TRUE(a.isApprox(c, 0)) << "pose " << b << " is not held";
    const Eigen::Vector3d e = euler_xyz_deg(a.linear());
    for (int k = 0; k < 3; ++k) {
      EXPECT_LE(std::abs(e[k]), 10.0 + 1e-9);
      EXPECT_LE(std::abs(a.translation()[k]), 0.010 + 1e-12);
    }
    if (b == 0) {
      EXPECT_TRUE(a.isApprox(Eigen::Isometry3d::Identity()));
    }
    if (b > 0 && !a.isApprox(m.pose((b - 1) * block + move + 1e-3))) ++distinct;
  }
  EXPECT_EQ(distinct, 19);
}

TEST(Motion, LaserProtocolCoversAToHWithinItsDocumentedRanges) {
  const Motion m = make("laser", 1.0);
  EXPECT_TRUE(m.loops());
  EXPECT_NEAR(m.duration(), 122.0, 1e-9);
  std::vector<std::string> labels;
  for (const auto& s : m.segments()) labels.push_back(s.label.substr(0, 1));
  EXPECT_EQ(labels, (std::vector<std::string>{"r", "a", "b", "c", "d", "e", "f", "g", "h", "r"}));
  // docs/simulator.md: at scale 1, |yaw| <= 19, |pitch| <= 12, |roll| <= 12.5 deg,
  // |translation| <= 50 mm, peak angular speed 100..200 deg/s.
  double max_yaw = 0, max_pitch = 0, max_roll = 0, max_t = 0, max_speed = 0;
  Eigen::Isometry3d prev = m.pose(0);
  const double dt = 0.005;
  for (double t = dt; t < m.duration(); t += dt) {
    const Eigen::Isometry3d T = m.pose(t);
    // The head centre rotates about the neck pivot; measure the rotation itself.
    const Eigen::AngleAxisd aa(T.linear());
    const Eigen::Vector3d rv = aa.axis() * aa.angle() / kDeg;
    max_pitch = std::max(max_pitch, std::abs(rv.x()));
    max_yaw = std::max(max_yaw, std::abs(rv.y()));
    max_roll = std::max(max_roll, std::abs(rv.z()));
    max_t = std::max(max_t, T.translation().norm());
    max_speed = std::max(max_speed, rotation_angle(T.linear() * prev.linear().transpose()) / kDeg / dt);
    prev = T;
  }
  EXPECT_LE(max_yaw, 19.0);
  EXPECT_GT(max_yaw, 12.0);
  EXPECT_LE(max_pitch, 12.0);
  EXPECT_LE(max_roll, 12.5);
  EXPECT_LE(max_t, 0.050);
  EXPECT_GT(max_speed, 100.0);
  EXPECT_LT(max_speed, 200.0);
  // Looping is continuous: the programme starts and ends at rest.
  EXPECT_TRUE(m.pose(m.duration() - 1e-3).isApprox(m.pose(1e-3), 1e-6));
}

TEST(Motion, ScaleAndFitChangeAmplitudeAndTime) {
  MotionOptions o;
  o.name = "laser";
  o.scale = 2.0;
  o.fit = true;
  o.sequence_s = 61.0;
  auto m = make_motion(o);
  ASSERT_TRUE(m);
  EXPECT_NEAR(m->time_scale(), 2.0, 1e-12);
  const Motion ref = make("laser", 1.0);
  // Doubling every channel doubles the rotation (to first order: yaw and pitch compose).
  const Eigen::AngleAxisd a(m->pose(10.0).linear()), b(ref.pose(20.0).linear());
  EXPECT_GT(b.angle(), 0.05);
  EXPECT_NEAR(a.angle(), 2 * b.angle(), 0.02 * b.angle());
}

TEST(Motion, StaticIsTheReferenceAndUnknownNamesAreErrors) {
  const Motion m = make("static", 10);
  EXPECT_TRUE(m.pose(3.3).isApprox(Eigen::Isometry3d::Identity(), 0));
  MotionOptions o;
  o.name = "wobble";
  auto bad = make_motion(o);
  ASSERT_FALSE(bad);
  EXPECT_NE(bad.error().message.find("wobble"), std::string::npos);
}

}  // namespace
}  // namespace headtrack::sim
