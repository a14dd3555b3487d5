// SE(3)/SO(3) exponential and logarithm for the solver's retraction, predictor and tests.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace headtrack::estimation {

using Vector6d = Eigen::Matrix<double, 6, 1>;
using Matrix6d = Eigen::Matrix<double, 6, 6>;

Eigen::Matrix3d skew(const Eigen::Vector3d& v);
// Rotation vector (axis * angle) <-> rotation matrix; log returns an angle in [0, pi].
Eigen::Matrix3d so3_exp(const Eigen::Vector3d& omega);
Eigen::Vector3d so3_log(const Eigen::Matrix3d& R);

// Twist xi = [omega; v] (rad; m) <-> rigid transform, the exact SE(3) exponential (screw
// motion), so a constant twist is origin-independent "constant velocity".
Eigen::Isometry3d se3_exp(const Vector6d& xi);
Vector6d se3_log(const Eigen::Isometry3d& T);

}  // namespace headtrack::estimation
