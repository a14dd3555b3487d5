// Pinhole camera with radial-tangential (k1 k2 p1 p2) distortion, as in EuRoC sensor.yaml.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <optional>
#include <string>
#include <vector>

namespace headtrack {

struct CameraModel {
  std::string name;  // "cam0", ...
  int width = 0;
  int height = 0;
  double fu = 0, fv = 0, cu = 0, cv = 0;
  std::array<double, 4> distortion{0, 0, 0, 0};  // k1, k2, p1, p2
  Eigen::Isometry3d T_rig_cam = Eigen::Isometry3d::Identity();  // p_rig = T_rig_cam * p_cam
  double rate_hz = 0;

  // Normalised image coordinates (x/z, y/z) -> distorted normalised coordinates.
  Eigen::Vector2d distort(const Eigen::Vector2d& xn) const;
  // Inverse of distort(), by fixed-point iteration refined with Newton steps.
  Eigen::Vector2d undistort(const Eigen::Vector2d& xd) const;

  // Point in the camera frame -> distorted pixel. nullopt behind the camera (z <= 1e-9).
  std::optional<Eigen::Vector2d> project_cam(const Eigen::Vector3d& p_cam) const;
  // Point in the rig frame -> distorted pixel.
  std::optional<Eigen::Vector2d> project_rig(const Eigen::Vector3d& p_rig) const;
  // Distorted pixel -> undistorted normalised coordinates (a ray x, y, 1 in the camera frame).
  Eigen::Vector2d pixel_to_normalized(const Eigen::Vector2d& px) const;
  // Undistorted normalised -> pixel without distortion (ideal pinhole).
  Eigen::Vector2d normalized_to_ideal_pixel(const Eigen::Vector2d& xn) const;
  // Ideal pixel -> distorted pixel (the image position of an ideal-pinhole projection).
  Eigen::Vector2d ideal_pixel_to_pixel(const Eigen::Vector2d& ideal) const;

  bool in_image(const Eigen::Vector2d& px, double margin = 0) const {
    return px.x() >= -0.5 + margin && px.y() >= -0.5 + margin && px.x() < width - 0.5 - margin &&
           px.y() < height - 0.5 - margin;
  }
  Eigen::Vector3d center_rig() const { return T_rig_cam.translation(); }
  Eigen::Matrix3d K() const;
};

struct Rig {
  std::vector<CameraModel> cameras;
};

}  // namespace headtrack
