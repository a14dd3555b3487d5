#include <gtest/gtest.h>

#include "pipeline/core/camera.hpp"

namespace headtrack {
namespace {

CameraModel euroc_cam0() {
  CameraModel c;
  c.width = 752;
  c.height = 480;
  c.fu = 458.654;
  c.fv = 457.296;
  c.cu = 367.215;
  c.cv = 248.375;
  c.distortion = {-0.28340811, 0.07395907, 0.00019359, 1.76187114e-05};
  return c;
}

TEST(CameraModel, UndistortInvertsDistortAcrossTheImage) {
  const CameraModel c = euroc_cam0();
  for (double x = -0.7; x <= 0.7; x += 0.1) {
    for (double y = -0.5; y <= 0.5; y += 0.1) {
      const Eigen::Vector2d xn(x, y);
      EXPECT_LT((c.undistort(c.distort(xn)) - xn).norm(), 1e-9) << x << "," << y;
    }
  }
}

TEST(CameraModel, ProjectsAndBackProjects) {
  CameraModel c = euroc_cam0();
  c.T_rig_cam.translation() = Eigen::Vector3d(0.1, 0, 0);
  const Eigen::Vector3d p_rig(0.3, -0.2, 2.0);
  const auto px = c.project_rig(p_rig);
  ASSERT_TRUE(px.has_value());
  const Eigen::Vector2d xn = c.pixel_to_normalized(*px);
  const Eigen::Vector3d p_cam = c.T_rig_cam.inverse() * p_rig;
  EXPECT_NEAR(xn.x(), p_cam.x() / p_cam.z(), 1e-9);
  EXPECT_NEAR(xn.y(), p_cam.y() / p_cam.z(), 1e-9);
  EXPECT_FALSE(c.project_cam(Eigen::Vector3d(0, 0, -1)).has_value());
}

TEST(CameraModel, PrincipalPointProjectsToCentre) {
  const CameraModel c = euroc_cam0();
  const auto px = c.project_cam(Eigen::Vector3d(0, 0, 1));
  ASSERT_TRUE(px);
  EXPECT_DOUBLE_EQ(px->x(), c.cu);
  EXPECT_DOUBLE_EQ(px->y(), c.cv);
}

}  // namespace
}  // namespace headtrack
