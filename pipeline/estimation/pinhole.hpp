// Per-camera pinhole data in ideal-pixel units, precomputed once per rig for the per-frame path.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <vector>

#include "pipeline/core/camera.hpp"

namespace headtrack::estimation {

// Everything the estimators need from a calibrated camera. Measurements are ideal pixels
// (undistorted pinhole pixels, CameraModel::normalized_to_ideal_pixel), so the projection here is
// distortion-free and reprojection errors are in px.
struct PinholeCamera {
  Eigen::Matrix3d R_cam_rig = Eigen::Matrix3d::Identity();  // p_cam = R_cam_rig * p_rig + t_cam_rig
  Eigen::Vector3d t_cam_rig = Eigen::Vector3d::Zero();
  Eigen::Vector3d center_rig = Eigen::Vector3d::Zero();  // optical centre in the rig frame
  double fx = 1, fy = 1, cx = 0, cy = 0;
  int width = 0, height = 0;

  Eigen::Vector3d to_cam(const Eigen::Vector3d& p_rig) const { return R_cam_rig * p_rig + t_cam_rig; }
  // Ideal pixel of a camera-frame point; the caller checks the depth.
  Eigen::Vector2d project(const Eigen::Vector3d& p_cam) const {
    const double iz = 1.0 / p_cam.z();
    return {fx * p_cam.x() * iz + cx, fy * p_cam.y() * iz + cy};
  }
  // d(ideal pixel) / d(rig-frame point) at the camera-frame point p_cam (z > 0).
  Eigen::Matrix<double, 2, 3> pixel_jacobian_rig(const Eigen::Vector3d& p_cam) const {
    const double iz = 1.0 / p_cam.z();
    Eigen::Matrix<double, 2, 3> d_cam;
    d_cam << fx * iz, 0, -fx * p_cam.x() * iz * iz, 0, fy * iz, -fy * p_cam.y() * iz * iz;
    return d_cam * R_cam_rig;
  }
  // Ideal pixel -> normalised coordinates (x/z, y/z).
  Eigen::Vector2d normalize(const Eigen::Vector2d& ideal_px) const {
    return {(ideal_px.x() - cx) / fx, (ideal_px.y() - cy) / fy};
  }
};

PinholeCamera make_pinhole_camera(const CameraModel& camera);
std::vector<PinholeCamera> make_pinhole_cameras(const Rig& rig);

}  // namespace headtrack::estimation
