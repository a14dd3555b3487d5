// Conversion of calibrated CameraModels into the estimators' flat pinhole form.
#include "pipeline/estimation/pinhole.hpp"

namespace headtrack::estimation {

PinholeCamera make_pinhole_camera(const CameraModel& camera) {
  PinholeCamera p;
  const Eigen::Isometry3d T_cam_rig = camera.T_rig_cam.inverse();
  p.R_cam_rig = T_cam_rig.linear();
  p.t_cam_rig = T_cam_rig.translation();
  p.center_rig = camera.T_rig_cam.translation();
  p.fx = camera.fu;
  p.fy = camera.fv;
  p.cx = camera.cu;
  p.cy = camera.cv;
  p.width = camera.width;
  p.height = camera.height;
  return p;
}

std::vector<PinholeCamera> make_pinhole_cameras(const Rig& rig) {
  std::vector<PinholeCamera> out;
  out.reserve(rig.cameras.size());
  for (const auto& c : rig.cameras) out.push_back(make_pinhole_camera(c));
  return out;
}

}  // namespace headtrack::estimation
