// A synthetic rig of identical pinhole cameras in a row along x, for tests that need sizes and
// names more than geometry.
#pragma once

#include <Eigen/Geometry>
#include <array>
#include <cmath>
#include <string>

#include "pipeline/core/camera.hpp"

namespace headtrack::test {

inline Rig make_rig(int cameras, int width, int height, double rate_hz, double focal_px = 400,
                    double baseline_m = 0.1) {
  Rig rig;
  for (int c = 0; c < cameras; ++c) {
    CameraModel m;
    m.name = "cam" + std::to_string(c);
    m.width = width;
    m.height = height;
    m.fu = m.fv = focal_px;
    m.cu = 0.5 * (width - 1);
    m.cv = 0.5 * (height - 1);
    m.rate_hz = rate_hz;
    m.T_rig_cam.translation() = Eigen::Vector3d(baseline_m * c, 0, 0);
    rig.cameras.push_back(m);
  }
  return rig;
}

// A 640x480 camera (f = 600 px) at `centre`, turned by yaw_deg about the rig's y axis: two of
// them with opposite yaws make a converging stereo pair.
inline CameraModel yawed_camera(const std::string& name, double yaw_deg, const Eigen::Vector3d& centre,
                                const std::array<double, 4>& distortion = {0, 0, 0, 0}) {
  CameraModel c;
  c.name = name;
  c.width = 640;
  c.height = 480;
  c.fu = c.fv = 600;
  c.cu = 320;
  c.cv = 240;
  c.distortion = distortion;
  c.T_rig_cam.linear() =
      Eigen::AngleAxisd(yaw_deg * M_PI / 180, Eigen::Vector3d::UnitY()).toRotationMatrix();
  c.T_rig_cam.translation() = centre;
  return c;
}

}  // namespace headtrack::test
