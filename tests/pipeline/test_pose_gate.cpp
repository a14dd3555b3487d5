// Pose-jump gate, velocity flag, constant-velocity predictor and the SE(3) helpers.
#include <gtest/gtest.h>

#include "pipeline/estimation/pose_gate.hpp"
#include "pipeline/estimation/se3.hpp"
#include "synthetic_rig.hpp"

namespace headtrack::estimation {
namespace {

using test::motion_about;

const Eigen::Vector3d kHead(0.05, -0.02, 0.6);  // head centre, rig frame (camera 0 at origin)

TEST(PoseGate, FlagsFifteenDegreeJumpPassesTwo) {
  const Eigen::Isometry3d prev = motion_about(kHead, Eigen::Vector3d(0.02, 0.01, 0), Eigen::Vector3d(0.001, 0, 0));
  // Rotations about the head centre where it is now (prev moved it by 1 mm).
  const Eigen::Vector3d head_now = prev * kHead;
  const Eigen::Isometry3d jump =
      motion_about(head_now, Eigen::Vector3d(0, 15.0 * M_PI / 180.0, 0), Eigen::Vector3d::Zero()) * prev;
  const Eigen::Isometry3d small =
      motion_about(head_now, Eigen::Vector3d(0, 2.0 * M_PI / 180.0, 0), Eigen::Vector3d::Zero()) * prev;
  PoseGateOptions o;
  o.pivot_ref_rig = kHead;
  const PoseGateResult j = check_pose_jump(prev, jump, 1.0 / 30, o);
  EXPECT_TRUE(j.jump);
  EXPECT_NEAR(j.delta_deg.y(), 15.0, 1e-9);
  const PoseGateResult s = check_pose_jump(prev, small, 1.0, o);
  EXPECT_FALSE(s.jump);
  EXPECT_FALSE(s.high_velocity);  // 2 deg/s
  EXPECT_NEAR(s.angular_speed_deg_s, 2.0, 1e-9);
  EXPECT_LT(s.delta_m.norm(), 1e-12);  // rotation about the pivot itself
}

TEST(PoseGate, TranslationLimitsAndVelocity) {
  const Eigen::Isometry3d prev = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d t25 = prev, t5 = prev;
  t25.translation() = Eigen::Vector3d(0, 0.025, 0);
  t5.translation() = Eigen::Vector3d(0.005, 0, 0);
  EXPECT_TRUE(check_pose_jump(prev, t25, 0.1).jump);
  const PoseGateResult r = check_pose_jump(prev, t5, 1.0 / 30);
  EXPECT_FALSE(r.jump);
  EXPECT_NEAR(r.linear_speed_m_s, 0.15, 1e-9);
  EXPECT_FALSE(r.high_velocity);
  const PoseGateResult fast = check_pose_jump(prev, t5, 1.0 / 100);  // 0.5 m/s
  EXPECT_TRUE(fast.high_velocity);
  EXPECT_FALSE(check_pose_jump(prev, t5, 0.0).high_velocity);  // no dt, no velocity
  // 5 deg in one 30 Hz frame = 150 deg/s: plausible step, high velocity.
  const Eigen::Isometry3d rot5 = motion_about(kHead, Eigen::Vector3d(0.0872665, 0, 0), Eigen::Vector3d::Zero());
  PoseGateOptions o;
  o.pivot_ref_rig = kHead;
  const PoseGateResult v = check_pose_jump(prev, rot5, 1.0 / 30, o);
  EXPECT_FALSE(v.jump);
  EXPECT_TRUE(v.high_velocity);
}

TEST(Predictor, ExtrapolatesConstantVelocityExactly) {
  // Constant angular rate about the (moving) head centre plus constant drift: a constant twist.
  Vector6d xi;
  xi << 0.2, -0.5, 0.1, 0, 0, 0;  // rad/s
  xi.tail<3>() = Eigen::Vector3d(0.01, 0.02, -0.015) - xi.head<3>().cross(kHead);  // m/s
  const Eigen::Isometry3d M0 = motion_about(kHead, Eigen::Vector3d(0.1, 0, 0), Eigen::Vector3d(0.003, 0, 0));
  const auto at = [&](double t) { return se3_exp(xi * t) * M0; };
  const double t1 = 0.100, t2 = 0.133, t3 = 0.171;  // uneven frame times
  const Eigen::Isometry3d p = predict(at(t1), t1, at(t2), t2, t3);
  EXPECT_LT((p.matrix() - at(t3).matrix()).norm(), 1e-12);
  // Backwards (a camera frame stamped before t2) works the same way.
  EXPECT_LT((predict(at(t1), t1, at(t2), t2, 0.120).matrix() - at(0.120).matrix()).norm(), 1e-12);
  // No time difference: no velocity.
  EXPECT_TRUE(predict(at(t1), t2, at(t2), t2, t3).isApprox(at(t2)));
}

TEST(Predictor, CapsVelocityAndHorizon) {
  Vector6d xi = Vector6d::Zero();
  xi(2) = 20.0;  // rad/s = 1146 deg/s, beyond the 300 deg/s cap
  const Eigen::Isometry3d a = Eigen::Isometry3d::Identity(), b = se3_exp(xi * 0.01);
  const Eigen::Isometry3d p = predict(a, 0.0, b, 0.01, 0.02);
  EXPECT_NEAR(Eigen::AngleAxisd((p * b.inverse()).linear()).angle(), 300.0 * M_PI / 180.0 * 0.01, 1e-9);
  Vector6d slow = Vector6d::Zero();
  slow(3) = 0.1;  // 0.1 m/s
  const Eigen::Isometry3d far = predict(a, 0.0, se3_exp(slow * 0.1), 0.1, 10.0);
  EXPECT_NEAR(far.translation().x(), 0.01 + 0.1 * 0.25, 1e-12);  // horizon capped at 0.25 s
}

TEST(Se3, ExpLogRoundTrip) {
  Vector6d xi;
  xi << 0.3, -1.1, 2.0, 0.1, -0.2, 0.5;
  EXPECT_LT((se3_log(se3_exp(xi)) - xi).norm(), 1e-12);
  xi.head<3>() << 1e-9, 0, -2e-9;
  EXPECT_LT((se3_log(se3_exp(xi)) - xi).norm(), 1e-15);
  const Eigen::Vector3d w(0, 0, M_PI - 1e-7);
  EXPECT_LT((so3_log(so3_exp(w)) - w).norm(), 1e-8);
}

}  // namespace
}  // namespace headtrack::estimation
