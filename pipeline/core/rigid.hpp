// Rigid transforms: construction from quaternion + translation, interpolation, conversions.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>

namespace headtrack {

// Quaternion w,x,y,z and translation -> transform.
Eigen::Isometry3d make_isometry(const Eigen::Quaterniond& q, const Eigen::Vector3d& t);
// Rotation vector (axis * angle, rad) and translation -> transform.
Eigen::Isometry3d make_isometry_rotvec(const Eigen::Vector3d& rotvec, const Eigen::Vector3d& t);
// Log map of the rotation: axis * angle (rad).
Eigen::Vector3d rotation_vector(const Eigen::Matrix3d& R);
// Rotation angle of R in radians, in [0, pi].
double rotation_angle(const Eigen::Matrix3d& R);
// Geodesic interpolation between a and b, s in [0, 1].
Eigen::Isometry3d interpolate(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b, double s);
// Intrinsic x-y-z Euler angles (deg) as reported per degree of freedom (rotation about rig x, y, z
// for small motions). R = Rz * Ry * Rx.
Eigen::Vector3d euler_xyz_deg(const Eigen::Matrix3d& R);
Eigen::Matrix3d from_euler_xyz_deg(const Eigen::Vector3d& deg);

// Head motion since the reference, per the brief: p_rig_now = M * p_rig_ref, where
// M = T_rig_head(now) * T_rig_head(ref)^-1.
inline Eigen::Isometry3d motion_since(const Eigen::Isometry3d& T_rig_head_ref,
                                      const Eigen::Isometry3d& T_rig_head_now) {
  return T_rig_head_now * T_rig_head_ref.inverse();
}

}  // namespace headtrack
