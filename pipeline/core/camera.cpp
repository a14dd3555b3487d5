// Camera model: pixel convention is OpenCV's/EuRoC's, (0,0) the centre of the top-left pixel.
#include "pipeline/core/camera.hpp"

#include <cmath>

namespace headtrack {

Eigen::Vector2d CameraModel::distort(const Eigen::Vector2d& xn) const {
  const auto [k1, k2, p1, p2] = distortion;
  const double x = xn.x(), y = xn.y();
  const double r2 = x * x + y * y;
  const double radial = 1.0 + k1 * r2 + k2 * r2 * r2;
  return {x * radial + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x),
          y * radial + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y};
}

Eigen::Vector2d CameraModel::undistort(const Eigen::Vector2d& xd) const {
  if (distortion == std::array<double, 4>{0, 0, 0, 0}) return xd;
  // Newton iterations on f(x) = distort(x) - xd with a numeric 2x2 Jacobian; converges in a few
  // steps for the moderate distortion of machine-vision lenses (EuRoC k1 = -0.28).
  Eigen::Vector2d x = xd;
  for (int it = 0; it < 20; ++it) {
    const Eigen::Vector2d f = distort(x) - xd;
    if (f.squaredNorm() < 1e-24) break;
    constexpr double h = 1e-7;
    Eigen::Matrix2d J;
    J.col(0) = (distort(x + Eigen::Vector2d(h, 0)) - distort(x)) / h;
    J.col(1) = (distort(x + Eigen::Vector2d(0, h)) - distort(x)) / h;
    const Eigen::Vector2d step = J.partialPivLu().solve(f);
    if (!step.allFinite()) break;
    x -= step;
  }
  return x;
}

std::optional<Eigen::Vector2d> CameraModel::project_cam(const Eigen::Vector3d& p_cam) const {
  if (p_cam.z() <= 1e-9) return std::nullopt;
  const Eigen::Vector2d xd = distort(p_cam.head<2>() / p_cam.z());
  return Eigen::Vector2d(fu * xd.x() + cu, fv * xd.y() + cv);
}

std::optional<Eigen::Vector2d> CameraModel::project_rig(const Eigen::Vector3d& p_rig) const {
  return project_cam(T_rig_cam.inverse() * p_rig);
}

Eigen::Vector2d CameraModel::pixel_to_normalized(const Eigen::Vector2d& px) const {
  return undistort(Eigen::Vector2d((px.x() - cu) / fu, (px.y() - cv) / fv));
}

Eigen::Vector2d CameraModel::normalized_to_ideal_pixel(const Eigen::Vector2d& xn) const {
  return {fu * xn.x() + cu, fv * xn.y() + cv};
}

Eigen::Vector2d CameraModel::ideal_pixel_to_pixel(const Eigen::Vector2d& ideal) const {
  const Eigen::Vector2d xd = distort(Eigen::Vector2d((ideal.x() - cu) / fu, (ideal.y() - cv) / fv));
  return {fu * xd.x() + cu, fv * xd.y() + cv};
}

Eigen::Matrix3d CameraModel::K() const {
  Eigen::Matrix3d k;
  k << fu, 0, cu, 0, fv, cv, 0, 0, 1;
  return k;
}

}  // namespace headtrack
