// Rig presets from the papers' geometry, and rigs read from sensor.yaml files.
#include "tools/sim/rig.hpp"

#include <cmath>
#include <filesystem>

#include "io/dataset.hpp"

namespace headtrack::sim {
namespace {

constexpr double kDeg = M_PI / 180.0;

// Rotation of v about axis (unit) by angle (rad).
Eigen::Vector3d rotate(const Eigen::Vector3d& v, const Eigen::Vector3d& axis, double angle) {
  return Eigen::AngleAxisd(angle, axis) * v;
}

RigSetup make_pet4() {
  RigSetup s;
  s.name = "pet4";
  s.scene = SceneKind::kPet;
  s.rate_hz = 30;
  s.exposure_s = 0.005;
  s.pairs = {{0, 1}, {2, 3}};
  s.head_placement = "preset: head centre at the rig origin, head axes = rig axes";
  const Pet4Geometry g;
  // Flea2-like 1288x964 sensor (3.75 um pixels) with an 8 mm lens: fu = 2100 px, so a 15 cm face
  // spans ~525 px (41 % of the width) at 600 mm, leaving room for the laser protocol's motion. Small per-camera differences as a real
  // calibration would show; mild barrel distortion.
  const double dfu[] = {0, 3.1, -2.4, 1.7}, dcu[] = {2.3, -1.8, 3.1, -0.7},
               dcv[] = {-1.6, 2.2, 0.9, -2.5}, dk1[] = {0, 0.006, -0.004, 0.003};
  const double el = g.elevation_deg * kDeg;
  for (int p = 0; p < 2; ++p) {
    // Pair 0 on the subject's left (+x), pair 1 on the right.
    const double az = (p == 0 ? 1 : -1) * g.pair_azimuth_deg * kDeg;
    const Eigen::Vector3d v(std::cos(el) * std::sin(az), -std::sin(el), std::cos(el) * std::cos(az));
    const Eigen::Vector3d up = (Eigen::Vector3d::UnitY() - Eigen::Vector3d::UnitY().dot(v) * v).normalized();
    // "Two pairs directed at opposite sides of the face" (seed 000 §2.1.1).
    const Eigen::Vector3d target = g.target + Eigen::Vector3d((p == 0 ? 1 : -1) * g.side_offset, 0, 0);
    for (int k = 0; k < 2; ++k) {
      // The left camera of a pair (k = 0) sits at the image-left end of the baseline.
      const double half = 0.5 * g.pair_angle_deg * kDeg * (k == 0 ? -1 : 1);
      const Eigen::Vector3d vc = rotate(v, up, half);
      const int i = 2 * p + k;
      CameraModel c;
      c.name = "cam" + std::to_string(i);
      c.width = 1288;
      c.height = 964;
      c.fu = 2100 + dfu[i];
      c.fv = c.fu * 1.0004;
      c.cu = 643.5 + dcu[i];
      c.cv = 481.5 + dcv[i];
      c.distortion = {-0.15 + dk1[i], 0.12, 0.0004, -0.0003};
      c.rate_hz = s.rate_hz;
      c.T_rig_cam = look_at(target + g.distance * vc, target, Eigen::Vector3d::UnitY());
      s.rig.cameras.push_back(c);
    }
  }
  return s;
}

RigSetup make_mri2(bool hires) {
  RigSetup s;
  s.name = hires ? "mri2 (hires)" : "mri2";
  s.scene = SceneKind::kMriCoil;
  s.rate_hz = 60;
  s.exposure_s = 0.004;
  s.pairs = {{0, 1}};
  s.head_placement = "preset: head centre at the rig origin, head axes = rig axes";
  const Mri2Geometry g;
  const Eigen::Vector3d n = g.view_dir.normalized();
  const Eigen::Vector3d centre = g.target + g.distance * n;
  const Eigen::Vector3d up = (Eigen::Vector3d::UnitY() - Eigen::Vector3d::UnitY().dot(n) * n).normalized();
  const Eigen::Vector3d side = up.cross(n).normalized();  // towards the subject's left (+x)
  // Both optical axes pass through the convergence point: 37 deg between them.
  const double half = 0.5 * g.convergence_deg * kDeg;
  const Eigen::Vector3d converge = centre - n * (0.5 * g.baseline / std::tan(half));
  // 80 deg horizontal field of view through strong barrel distortion (k1 -0.28, k2 0.07):
  // fu = 320 / (tan 40 deg * (1 + k1 r^2 + k2 r^4)) = 455.3 at r = tan 40 deg.
  const double scale = hires ? 1284.0 / 640.0 : 1.0;
  const double dfu[] = {0, -1.4}, dcu[] = {1.2, -2.1}, dcv[] = {-0.8, 1.5};
  for (int k = 0; k < 2; ++k) {
    CameraModel c;
    c.name = "cam" + std::to_string(k);
    c.width = hires ? 1284 : 640;
    c.height = hires ? 724 : 360;
    c.fu = (455.3 + dfu[k]) * scale;
    c.fv = c.fu * 1.0008;
    c.cu = (319.5 + dcu[k]) * scale;
    c.cv = (179.5 + dcv[k]) * scale;
    c.distortion = {-0.28, 0.07, 0.0006, -0.0004};
    c.rate_hz = s.rate_hz;
    const Eigen::Vector3d pos = centre + (k == 0 ? -1 : 1) * 0.5 * g.baseline * side;
    c.T_rig_cam = look_at(pos, converge, Eigen::Vector3d::UnitY());
    s.rig.cameras.push_back(c);
  }
  // The coil's channel opening: where the view from the baseline centre to the forehead
  // crosses the coil shell.
  SceneOptions& so = s.scene_options;
  so.kind = SceneKind::kMriCoil;
  const Eigen::Vector3d d = (g.target - centre).normalized();
  double lo = 0, hi = (g.target - centre).norm();
  for (int it = 0; it < 60; ++it) {  // bisection on the radius about the long axis
    const double mid = 0.5 * (lo + hi);
    const Eigen::Vector3d p = centre + mid * d;
    (std::hypot(p.x(), p.z()) > so.coil_radius ? lo : hi) = mid;
  }
  so.window_centre_head = centre + lo * d;
  // A channel opening between coil elements, ~4.4 x 3.6 cm (seed 001 fig. 2a).
  so.window_half_width = 0.022;
  so.window_half_height = 0.018;
  return s;
}

// For a rig without a head pose: the point closest to all optical axes (in front of the
// cameras), facing the cameras with its top along the images' up direction.
Eigen::Isometry3d place_head(const Rig& rig, std::string& how) {
  Eigen::Matrix3d A = Eigen::Matrix3d::Zero();
  Eigen::Vector3d b = Eigen::Vector3d::Zero(), mean_axis = Eigen::Vector3d::Zero(),
                  mean_up = Eigen::Vector3d::Zero(), mean_c = Eigen::Vector3d::Zero();
  for (const auto& c : rig.cameras) {
    const Eigen::Vector3d o = c.T_rig_cam.translation();
    const Eigen::Vector3d d = c.T_rig_cam.linear().col(2);
    const Eigen::Matrix3d P = Eigen::Matrix3d::Identity() - d * d.transpose();
    A += P;
    b += P * o;
    mean_axis += d;
    mean_up -= c.T_rig_cam.linear().col(1);
    mean_c += o;
  }
  const double n = static_cast<double>(rig.cameras.size());
  mean_c /= n;
  mean_axis.normalize();
  Eigen::Vector3d centre = mean_c + 0.5 * mean_axis;
  how = "auto: 0.5 m along the mean optical axis";
  if (rig.cameras.size() > 1 && std::abs(A.determinant()) > 1e-6) {
    const Eigen::Vector3d p = A.ldlt().solve(b);
    const double depth = (p - mean_c).dot(mean_axis);
    if (depth > 0.05 && depth < 3.0) {
      centre = p + 0.09 * mean_axis;  // the cameras converge on the face, ~9 cm before the centre
      how = "auto: face at the point nearest to all optical axes";
    }
  }
  const Eigen::Vector3d z = -mean_axis;
  const Eigen::Vector3d y = (mean_up - mean_up.dot(z) * z).normalized();
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear().col(0) = y.cross(z);
  T.linear().col(1) = y;
  T.linear().col(2) = z;
  T.translation() = centre;
  return T;
}

Result<RigSetup> load_rig_dir(const std::filesystem::path& dir) {
  RigSetup s;
  s.name = dir.string();
  s.scene = SceneKind::kPet;
  std::filesystem::path base = dir;
  if (!std::filesystem::exists(dir / "cam0" / "sensor.yaml") &&
      std::filesystem::exists(dir / "mav0" / "cam0" / "sensor.yaml"))
    base = dir / "mav0";
  for (int i = 0; i < 16; ++i) {
    const auto file = base / ("cam" + std::to_string(i)) / "sensor.yaml";
    if (!std::filesystem::exists(file)) break;
    auto cam = load_sensor_yaml(file, "cam" + std::to_string(i));
    if (!cam) return cam.error();
    s.rig.cameras.push_back(*cam);
  }
  if (s.rig.cameras.empty())
    return make_error(dir.string() + ": no camN/sensor.yaml or mav0/camN/sensor.yaml found");
  s.rate_hz = s.rig.cameras[0].rate_hz > 0 ? s.rig.cameras[0].rate_hz : 30;
  s.exposure_s = 0.005;
  for (size_t i = 0; i + 1 < s.rig.cameras.size(); i += 2)
    s.pairs.push_back({static_cast<int>(i), static_cast<int>(i + 1)});
  s.T_rig_head_ref = place_head(s.rig, s.head_placement);
  return s;
}

}  // namespace

Eigen::Isometry3d look_at(const Eigen::Vector3d& centre, const Eigen::Vector3d& target,
                          const Eigen::Vector3d& up) {
  // Camera frame: z forward, x right, y down (image rows).
  const Eigen::Vector3d z = (target - centre).normalized();
  const Eigen::Vector3d y = (-up + up.dot(z) * z).normalized();
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear().col(0) = y.cross(z);
  T.linear().col(1) = y;
  T.linear().col(2) = z;
  T.translation() = centre;
  return T;
}

Result<RigSetup> make_rig(const std::string& spec, bool hires) {
  if (spec == "pet4") {
    if (hires) return make_error("--hires applies to --rig mri2 only");
    return make_pet4();
  }
  if (spec == "mri2") return make_mri2(hires);
  if (hires) return make_error("--hires applies to --rig mri2 only");
  if (!std::filesystem::is_directory(spec))
    return make_error("--rig '" + spec + "': neither pet4, mri2 nor a dataset folder");
  return load_rig_dir(spec);
}

}  // namespace headtrack::sim
