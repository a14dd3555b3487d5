// Synthetic camera rigs like the papers' (pet4: Kyme 2018 §2.1; mri2: Kyme 2020 §2.B) and
// exact landmark observations for the estimation tests and the benchmark.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <random>
#include <string>
#include <vector>

#include "pipeline/core/camera.hpp"
#include "pipeline/estimation/pose_solver.hpp"

namespace headtrack::test {

// Camera at C looking at `target`; image y points away from `up` (OpenCV convention).
inline CameraModel look_at_camera(const std::string& name, const Eigen::Vector3d& C,
                                  const Eigen::Vector3d& target, const Eigen::Vector3d& up,
                                  int width, int height, double f) {
  const Eigen::Vector3d z = (target - C).normalized();
  const Eigen::Vector3d x = (-up).cross(z).normalized();
  const Eigen::Vector3d y = z.cross(x);
  CameraModel cam;
  cam.name = name;
  cam.width = width;
  cam.height = height;
  cam.fu = cam.fv = f;
  cam.cu = (width - 1) / 2.0 + 3.0;  // slightly off-centre principal point
  cam.cv = (height - 1) / 2.0 - 2.0;
  cam.T_rig_cam.linear().col(0) = x;
  cam.T_rig_cam.linear().col(1) = y;
  cam.T_rig_cam.linear().col(2) = z;
  cam.T_rig_cam.translation() = C;
  return cam;
}

// Landmarks on the front of an ellipsoidal "face", stored in the rig frame (= camera 0's frame,
// as a real calibration would give) at the reference pose, with outward normals.
struct SyntheticScene {
  Rig rig;
  std::vector<Eigen::Vector3d> X_ref;   // rig frame, reference pose
  std::vector<Eigen::Vector3d> normal;  // rig frame, reference pose
  Eigen::Vector3d head_center = Eigen::Vector3d::Zero();  // rig frame
};

inline SyntheticScene make_scene(std::vector<CameraModel> cams_world, const Eigen::Vector3d& radii,
                                 int num_landmarks, std::uint64_t seed) {
  SyntheticScene s;
  // Re-express everything in camera 0's frame.
  const Eigen::Isometry3d T_rig_w = cams_world.front().T_rig_cam.inverse();
  for (auto& c : cams_world) c.T_rig_cam = T_rig_w * c.T_rig_cam;
  s.rig.cameras = std::move(cams_world);
  s.head_center = T_rig_w * Eigen::Vector3d::Zero();
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  while (static_cast<int>(s.X_ref.size()) < num_landmarks) {
    // Front cap (z > 0.35 of the depth radius) of the ellipsoid centred at the world origin.
    Eigen::Vector3d d(u(rng), u(rng), u(rng));
    if (d.norm() > 1.0 || d.norm() < 1e-3) continue;
    d.normalize();
    if (d.z() < 0.35) continue;
    const Eigen::Vector3d X_w = d.cwiseProduct(radii);
    const Eigen::Vector3d n_w = X_w.cwiseQuotient(radii.cwiseProduct(radii)).normalized();
    s.X_ref.push_back(T_rig_w * X_w);
    s.normal.push_back(T_rig_w.linear() * n_w);
  }
  return s;
}

// pet4: two pairs on opposite sides of the face, each pair ~12 deg apart at ~600 mm,
// 1288 x 964, f ~ 3000 px.
inline SyntheticScene make_pet4_scene(int num_landmarks, std::uint64_t seed) {
  std::vector<CameraModel> cams;
  const Eigen::Vector3d up(0, 1, 0), target(0, 0, 0.03);
  int k = 0;
  for (const double side : {-1.0, 1.0}) {
    for (const double offset : {-6.0, 6.0}) {
      const double az = (side * 35.0 + offset) * M_PI / 180.0, el = 15.0 * M_PI / 180.0;
      const Eigen::Vector3d C =
          0.6 * Eigen::Vector3d(std::sin(az) * std::cos(el), std::sin(el), std::cos(az) * std::cos(el));
      cams.push_back(look_at_camera("cam" + std::to_string(k++), C, target, up, 1288, 964, 3000));
    }
  }
  return make_scene(std::move(cams), Eigen::Vector3d(0.075, 0.1, 0.09), num_landmarks, seed);
}

// mri2: 50 mm baseline, 37 deg convergence, face ~90 mm away, 640 x 360, 80 deg horizontal FOV.
inline SyntheticScene make_mri2_scene(int num_landmarks, std::uint64_t seed) {
  const double f = 320.0 / std::tan(40.0 * M_PI / 180.0);
  const double z_cam = 0.09 + 0.09;  // face front at z = 0.09, cameras 90 mm in front of it
  const double toe = 18.5 * M_PI / 180.0;
  std::vector<CameraModel> cams;
  const Eigen::Vector3d up(0, 1, 0);
  for (const double side : {-1.0, 1.0}) {
    const Eigen::Vector3d C(side * 0.025, 0, z_cam);
    const Eigen::Vector3d target = C + Eigen::Vector3d(-side * std::sin(toe), 0, -std::cos(toe));
    cams.push_back(look_at_camera(side < 0 ? "left" : "right", C, target, up, 640, 360, f));
  }
  return make_scene(std::move(cams), Eigen::Vector3d(0.075, 0.1, 0.09), num_landmarks, seed);
}

// Rotation `rotvec` about point c followed by translation t, in the rig frame.
inline Eigen::Isometry3d motion_about(const Eigen::Vector3d& c, const Eigen::Vector3d& rotvec,
                                      const Eigen::Vector3d& t) {
  Eigen::Isometry3d M = Eigen::Isometry3d::Identity();
  const double a = rotvec.norm();
  if (a > 0) M.linear() = Eigen::AngleAxisd(a, rotvec / a).toRotationMatrix();
  M.translation() = c - M.linear() * c + t;
  return M;
}

// Whether landmark i, moved by M, is seen by camera k: in front, facing it, inside the image.
inline bool visible(const SyntheticScene& s, std::size_t i, std::size_t k, const Eigen::Isometry3d& M,
                    Eigen::Vector2d* ideal_px = nullptr) {
  const CameraModel& cam = s.rig.cameras[k];
  const Eigen::Vector3d X = M * s.X_ref[i];
  const Eigen::Vector3d n = M.linear() * s.normal[i];
  const Eigen::Vector3d to_cam = cam.center_rig() - X;
  if (n.dot(to_cam.normalized()) < 0.2) return false;
  const Eigen::Vector3d P = cam.T_rig_cam.inverse() * X;
  if (P.z() <= 0) return false;
  const Eigen::Vector2d px(cam.fu * P.x() / P.z() + cam.cu, cam.fv * P.y() / P.z() + cam.cv);
  if (!cam.in_image(px, 5.0)) return false;
  if (ideal_px) *ideal_px = px;
  return true;
}

struct SyntheticCorrespondences {
  std::vector<estimation::Correspondence> corr;
  std::vector<std::uint8_t> is_outlier;
};

// Up to max_corr correspondences of the scene moved by M (shuffled), Gaussian pixel noise and a
// fraction of gross outliers displaced 20-200 px in a random direction.
inline SyntheticCorrespondences make_correspondences(const SyntheticScene& s,
                                                     const Eigen::Isometry3d& M, int max_corr,
                                                     double noise_px, double outlier_fraction,
                                                     std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> gauss(0.0, 1.0);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  SyntheticCorrespondences out;
  for (std::size_t i = 0; i < s.X_ref.size(); ++i) {
    for (std::size_t k = 0; k < s.rig.cameras.size(); ++k) {
      Eigen::Vector2d px;
      if (!visible(s, i, k, M, &px)) continue;
      out.corr.push_back({static_cast<int>(k), px, s.X_ref[i], static_cast<int>(i)});
    }
  }
  std::shuffle(out.corr.begin(), out.corr.end(), rng);
  if (static_cast<int>(out.corr.size()) > max_corr) out.corr.resize(static_cast<std::size_t>(max_corr));
  const std::size_t n = out.corr.size();
  out.is_outlier.assign(n, 0);
  const auto num_outliers = static_cast<std::size_t>(std::lround(outlier_fraction * n));
  for (std::size_t j = 0; j < n; ++j) {
    auto& c = out.corr[j];
    if (j < num_outliers) {
      const double mag = 20.0 + 180.0 * unit(rng), ang = 2 * M_PI * unit(rng);
      c.ideal_px += mag * Eigen::Vector2d(std::cos(ang), std::sin(ang));
      out.is_outlier[j] = 1;
    } else {
      c.ideal_px += noise_px * Eigen::Vector2d(gauss(rng), gauss(rng));
    }
  }
  return out;
}

inline double rotation_error_rad(const Eigen::Isometry3d& A, const Eigen::Isometry3d& B) {
  return Eigen::AngleAxisd(A.linear() * B.linear().transpose()).angle();
}

}  // namespace headtrack::test
