// A synthetic rig of identical pinhole cameras in a row along x, for tests that need sizes and
// names more than geometry.
#pragma once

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

}  // namespace headtrack::test
