#include <gtest/gtest.h>

#include "pipeline/core/rigid.hpp"

namespace headtrack {
namespace {

TEST(Rigid, EulerRoundTrip) {
  const Eigen::Vector3d deg(10, -20, 35);
  EXPECT_LT((euler_xyz_deg(from_euler_xyz_deg(deg)) - deg).norm(), 1e-9);
}

TEST(Rigid, RotationVectorRoundTrip) {
  const Eigen::Vector3d rv(0.1, -0.3, 0.2);
  const auto T = make_isometry_rotvec(rv, Eigen::Vector3d(1, 2, 3));
  EXPECT_LT((rotation_vector(T.linear()) - rv).norm(), 1e-12);
  EXPECT_NEAR(rotation_angle(T.linear()), rv.norm(), 1e-12);
}

TEST(Rigid, MotionSinceMapsReferencePointsToCurrentPoints) {
  const auto ref = make_isometry_rotvec(Eigen::Vector3d(0, 0.2, 0), Eigen::Vector3d(0, 0, 0.6));
  const auto now = make_isometry_rotvec(Eigen::Vector3d(0.1, 0.25, 0), Eigen::Vector3d(0.01, 0, 0.6));
  const Eigen::Vector3d p_head(0.05, 0.02, 0.1);
  const auto M = motion_since(ref, now);
  EXPECT_LT((M * (ref * p_head) - now * p_head).norm(), 1e-12);
}

TEST(Rigid, InterpolateEndpoints) {
  const auto a = make_isometry_rotvec(Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(0, 0, 0));
  const auto b = make_isometry_rotvec(Eigen::Vector3d(0, 0, 0.4), Eigen::Vector3d(1, 0, 0));
  const auto m = interpolate(a, b, 0.5);
  EXPECT_NEAR(rotation_angle(m.linear()), 0.2, 1e-12);
  EXPECT_NEAR(m.translation().x(), 0.5, 1e-12);
}

}  // namespace
}  // namespace headtrack
