// Closed forms of the SO(3)/SE(3) exponential and logarithm (e.g. Barfoot 2017 §7.1), with
// Taylor series near zero angle.
#include "pipeline/estimation/se3.hpp"

#include <cmath>

namespace headtrack::estimation {

Eigen::Matrix3d skew(const Eigen::Vector3d& v) {
  Eigen::Matrix3d S;
  S << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return S;
}

Eigen::Matrix3d so3_exp(const Eigen::Vector3d& omega) {
  const double theta = omega.norm();
  if (theta < 1e-12) return Eigen::Matrix3d::Identity() + skew(omega);
  return Eigen::AngleAxisd(theta, omega / theta).toRotationMatrix();
}

Eigen::Vector3d so3_log(const Eigen::Matrix3d& R) {
  // Via the quaternion: accurate at both small angles and near pi.
  Eigen::Quaterniond q(R);
  q.normalize();
  if (q.w() < 0) q.coeffs() = -q.coeffs();
  const double s = q.vec().norm();
  if (s < 1e-12) return 2.0 * q.vec();  // first order, angle ~ 2 s
  const double theta = 2.0 * std::atan2(s, q.w());
  return q.vec() * (theta / s);
}

namespace {
// V = I + (1 - cos t)/t^2 W + (t - sin t)/t^3 W^2 maps v to the translation of exp(xi).
Eigen::Matrix3d left_jacobian(const Eigen::Vector3d& omega) {
  const double t = omega.norm();
  const Eigen::Matrix3d W = skew(omega);
  if (t < 1e-6) return Eigen::Matrix3d::Identity() + 0.5 * W + (1.0 / 6.0) * W * W;
  const double t2 = t * t;
  return Eigen::Matrix3d::Identity() + ((1.0 - std::cos(t)) / t2) * W +
         ((t - std::sin(t)) / (t2 * t)) * W * W;
}

Eigen::Matrix3d left_jacobian_inverse(const Eigen::Vector3d& omega) {
  const double t = omega.norm();
  const Eigen::Matrix3d W = skew(omega);
  if (t < 1e-6) return Eigen::Matrix3d::Identity() - 0.5 * W + (1.0 / 12.0) * W * W;
  const double t2 = t * t;
  const double c = (1.0 - (t * std::sin(t)) / (2.0 * (1.0 - std::cos(t)))) / t2;
  return Eigen::Matrix3d::Identity() - 0.5 * W + c * W * W;
}
}  // namespace

Eigen::Isometry3d se3_exp(const Vector6d& xi) {
  const Eigen::Vector3d omega = xi.head<3>(), v = xi.tail<3>();
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = so3_exp(omega);
  T.translation() = left_jacobian(omega) * v;
  return T;
}

Vector6d se3_log(const Eigen::Isometry3d& T) {
  Vector6d xi;
  const Eigen::Vector3d omega = so3_log(T.linear());
  xi.head<3>() = omega;
  xi.tail<3>() = left_jacobian_inverse(omega) * T.translation();
  return xi;
}

}  // namespace headtrack::estimation
