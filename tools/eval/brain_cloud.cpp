// Construction of the §2.4 brain ellipse and its uniform point cloud (seed 000, figure 5).
#include "tools/eval/brain_cloud.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <limits>

namespace headtrack::eval {
namespace {

constexpr double kPi = 3.14159265358979323846;

// A head ellipse in sagittal-plane coordinates: u along the orbit->ear line (posterior), v
// towards the vertex (superior), origin at the forehead.
struct PlaneEllipse {
  double tilt = 0;  // rad, major axis direction measured from +u towards +v
  double a = 0;     // semi-major
  double misfit = std::numeric_limits<double>::infinity();
};

// Smallest ellipse with the forehead as the anterior apex of its major axis (direction d) that
// contains w (the vertex): a >= ((w.d)^2 + (w.d_perp)^2 / r^2) / (2 w.d). Needs w.d > 0.
double semi_major_to_contain(const Eigen::Vector2d& w, const Eigen::Vector2d& d,
                             const Eigen::Vector2d& d_perp, double ratio) {
  const double wd = w.dot(d);
  const double wp = w.dot(d_perp);
  if (wd <= 1e-9) return std::numeric_limits<double>::infinity();
  return (wd * wd + wp * wp / (ratio * ratio)) / (2.0 * wd);
}

// Signed radial distance from the ellipse boundary along the ray from its centre (metres,
// positive outside). Radial rather than normalised-radius residuals so an ever-larger ellipse
// cannot "fit" every landmark by making them all relatively close to its boundary.
double radial_distance(const Eigen::Vector2d& w, const Eigen::Vector2d& center,
                       const Eigen::Vector2d& d, const Eigen::Vector2d& d_perp, double a,
                       double b) {
  const Eigen::Vector2d q = w - center;
  const double x = q.dot(d) / a;
  const double y = q.dot(d_perp) / b;
  const double rho = std::hypot(x, y);
  if (rho < 1e-12) return -std::min(a, b);
  return q.norm() * (1.0 - 1.0 / rho);
}

Eigen::Vector2d direction(double tilt) { return {std::cos(tilt), std::sin(tilt)}; }
Eigen::Vector2d perpendicular(double tilt) { return {-std::sin(tilt), std::cos(tilt)}; }

std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return s;
}

}  // namespace

bool Ellipse3::contains(const Eigen::Vector3d& p) const {
  const Eigen::Vector3d q = p - center;
  const double x = q.dot(major_axis) / semi_major;
  const double y = q.dot(minor_axis) / semi_minor;
  return x * x + y * y <= 1.0 + 1e-12;
}

double Ellipse3::area_m2() const { return kPi * semi_major * semi_minor; }

// The paper grows the ellipse by hand and iterates steps (i)-(iii) until it "is suitably bounded
// by the head marker, orbit and ear landmarks". We solve that directly: with the forehead fixed
// as the anterior apex of the major axis and the minor/major ratio fixed (0.7), only the tilt and
// the size remain. For each tilt, step (ii) gives the size in closed form (the smallest ellipse
// holding the vertex); the tilt is the one whose boundary passes closest (least squares of radial
// distance) to the orbit and ear landmarks projected onto the plane (step iv). A dense 0.01° scan
// of the tilt keeps the result deterministic and free of local-minimum surprises.
std::optional<BrainEllipses> fit_brain_ellipses(const HeadLandmarks& lm,
                                                const BrainCloudOptions& options) {
  const double ratio = options.axis_ratio;
  if (!(ratio > 0 && ratio <= 1) || !(options.brain_scale > 0)) return std::nullopt;

  const Eigen::Vector3d inter_orbital = lm.orbit_right - lm.orbit_left;
  if (inter_orbital.norm() < 1e-6) return std::nullopt;
  const Eigen::Vector3d n = inter_orbital.normalized();
  const Eigen::Vector3d& F = lm.forehead;
  auto project = [&](const Eigen::Vector3d& p) -> Eigen::Vector3d {
    return p - (p - F).dot(n) * n;
  };

  // In-plane axes: posterior along the orbit->ear line (a Frankfurt-like horizontal), superior
  // perpendicular to it on the vertex's side.
  const Eigen::Vector3d orbit_mid = project(0.5 * (lm.orbit_left + lm.orbit_right));
  const Eigen::Vector3d ear_mid = project(0.5 * (lm.ear_left + lm.ear_right));
  const Eigen::Vector3d posterior_raw = ear_mid - orbit_mid;
  if (posterior_raw.norm() < 1e-6) return std::nullopt;
  const Eigen::Vector3d u_axis = posterior_raw.normalized();
  Eigen::Vector3d v_axis = n.cross(u_axis);
  if ((project(lm.vertex) - F).dot(v_axis) < 0) v_axis = -v_axis;

  auto to2d = [&](const Eigen::Vector3d& p) -> Eigen::Vector2d {
    const Eigen::Vector3d q = project(p) - F;
    return {q.dot(u_axis), q.dot(v_axis)};
  };
  const Eigen::Vector2d vertex = to2d(lm.vertex);
  if (vertex.norm() < 1e-3) return std::nullopt;
  const Eigen::Vector2d bounds[] = {to2d(lm.orbit_left), to2d(lm.orbit_right), to2d(lm.ear_left),
                                    to2d(lm.ear_right)};

  PlaneEllipse best;
  for (int step = -9000; step <= 9000; ++step) {
    const double tilt = step * 0.01 * kPi / 180.0;
    const Eigen::Vector2d d = direction(tilt), dp = perpendicular(tilt);
    const double a = semi_major_to_contain(vertex, d, dp, ratio);
    // Reject tilts that only hold the vertex with an absurd ellipse (> 10x the vertex distance).
    if (!std::isfinite(a) || a > 10.0 * vertex.norm()) continue;
    const Eigen::Vector2d center = a * d;
    double misfit = 0;
    for (const auto& w : bounds) {
      const double r = radial_distance(w, center, d, dp, a, ratio * a);
      misfit += r * r;
    }
    if (misfit < best.misfit) best = {tilt, a, misfit};
  }
  if (!std::isfinite(best.misfit)) return std::nullopt;

  const Eigen::Vector2d d = direction(best.tilt), dp = perpendicular(best.tilt);
  Ellipse3 head;
  head.normal = n;
  head.major_axis = (d.x() * u_axis + d.y() * v_axis).normalized();
  head.minor_axis = (dp.x() * u_axis + dp.y() * v_axis).normalized();
  head.semi_major = best.a;
  head.semi_minor = ratio * best.a;
  head.center = F + best.a * head.major_axis;
  head.tilt_deg = best.tilt * 180.0 / kPi;

  Ellipse3 brain = head;
  brain.semi_major *= options.brain_scale;
  brain.semi_minor *= options.brain_scale;
  return BrainEllipses{head, brain};
}

std::vector<Eigen::Vector3d> fill_ellipse(const Ellipse3& e, double density_per_cm2) {
  std::vector<Eigen::Vector3d> points;
  if (!(density_per_cm2 > 0) || !(e.semi_major > 0) || !(e.semi_minor > 0)) return points;
  const double spacing_m = 0.01 / std::sqrt(density_per_cm2);  // 4 /cm^2 -> 5 mm
  const int ni = static_cast<int>(std::floor(e.semi_major / spacing_m));
  const int nj = static_cast<int>(std::floor(e.semi_minor / spacing_m));
  for (int i = -ni; i <= ni; ++i) {
    for (int j = -nj; j <= nj; ++j) {
      const double x = i * spacing_m / e.semi_major;
      const double y = j * spacing_m / e.semi_minor;
      if (x * x + y * y > 1.0) continue;
      points.push_back(e.center + i * spacing_m * e.major_axis + j * spacing_m * e.minor_axis);
    }
  }
  return points;
}

std::vector<Eigen::Vector3d> make_brain_cloud(const HeadLandmarks& landmarks,
                                              const BrainCloudOptions& options) {
  const auto ellipses = fit_brain_ellipses(landmarks, options);
  if (!ellipses) return {};
  return fill_ellipse(ellipses->brain, options.density_per_cm2);
}

// Adult dimensions (metres) from common anthropometry: tragus-to-tragus ~15 cm, inter-pupillary
// ~63 mm, orbit centre ~7.5 cm in front of and ~1.5 cm above the tragi, forehead centre ~4.5 cm
// above the orbits, vertex (top-back, the paper's cap marker) ~11.5 cm above and 4 cm behind the
// tragi. The fitted brain ellipse is ~14 x 10 cm.
HeadLandmarks default_head_landmarks() {
  HeadLandmarks lm;
  lm.forehead = {0.0, 0.060, 0.095};
  lm.orbit_left = {0.0315, 0.015, 0.075};
  lm.orbit_right = {-0.0315, 0.015, 0.075};
  lm.ear_left = {0.075, 0.0, 0.0};
  lm.ear_right = {-0.075, 0.0, 0.0};
  lm.vertex = {0.0, 0.115, -0.040};
  return lm;
}

std::optional<HeadLandmarks> landmarks_from_named(const std::vector<NamedLandmark>& points) {
  auto find = [&](std::initializer_list<const char*> names) -> std::optional<Eigen::Vector3d> {
    for (const auto& p : points) {
      const std::string n = lower(p.name);
      for (const char* want : names)
        if (n == want) return p.p_head;
    }
    return std::nullopt;
  };
  const auto forehead = find({"forehead", "forehead_centre", "forehead_center"});
  const auto orbit_left = find({"orbit_left", "left_orbit", "eye_left", "left_eye"});
  const auto orbit_right = find({"orbit_right", "right_orbit", "eye_right", "right_eye"});
  const auto ear_left =
      find({"ear_left", "left_ear", "earlobe_left", "left_earlobe", "tragus_left", "left_tragus"});
  const auto ear_right = find(
      {"ear_right", "right_ear", "earlobe_right", "right_earlobe", "tragus_right", "right_tragus"});
  const auto vertex = find({"vertex", "head_marker", "marker"});
  if (!forehead || !orbit_left || !orbit_right || !ear_left || !ear_right || !vertex)
    return std::nullopt;
  return HeadLandmarks{*forehead, *orbit_left, *orbit_right, *ear_left, *ear_right, *vertex};
}

std::vector<Eigen::Vector3d> default_cloud_in_rig(const Eigen::Isometry3d& T_rig_cam,
                                                  const Eigen::Vector3d& center_rig,
                                                  const BrainCloudOptions& options) {
  std::vector<Eigen::Vector3d> cloud = make_brain_cloud(default_head_landmarks(), options);
  if (cloud.empty()) return cloud;
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  for (const auto& p : cloud) centroid += p;
  centroid /= static_cast<double>(cloud.size());
  // Head facing the camera: head x (left) = camera x, head y (up) = -camera y (image rows grow
  // downwards), head z (anterior) = -camera z (towards the lens). det = +1.
  const Eigen::Matrix3d R_cam_head = Eigen::Vector3d(1, -1, -1).asDiagonal();
  const Eigen::Matrix3d R_rig_head = T_rig_cam.linear() * R_cam_head;
  for (auto& p : cloud) p = R_rig_head * (p - centroid) + center_rig;
  return cloud;
}

}  // namespace headtrack::eval
