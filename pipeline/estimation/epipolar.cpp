// Epipolar constraint from the calibration (Hartley & Zisserman 2004 §9.2.2) in ideal pixels.
#include "pipeline/estimation/epipolar.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include <Eigen/SVD>

#include "pipeline/estimation/pinhole.hpp"
#include "pipeline/estimation/se3.hpp"

namespace headtrack::estimation {

namespace {
Eigen::Matrix3d inverse_K(const CameraModel& c) {
  Eigen::Matrix3d Ki;
  Ki << 1.0 / c.fu, 0, -c.cu / c.fu, 0, 1.0 / c.fv, -c.cv / c.fv, 0, 0, 1;
  return Ki;
}
}  // namespace

Eigen::Matrix3d fundamental_from_calibration(const CameraModel& a, const CameraModel& b) {
  const Eigen::Isometry3d T_b_a = b.T_rig_cam.inverse() * a.T_rig_cam;
  const Eigen::Matrix3d E = skew(T_b_a.translation()) * T_b_a.linear();
  Eigen::Matrix3d F = inverse_K(b).transpose() * E * inverse_K(a);
  // Scale is irrelevant to the distances; normalising keeps the numbers O(1) for any focal length.
  const double n = F.norm();
  if (n > 0) F /= n;
  return F;
}

EpipolarIndex::EpipolarIndex(const Eigen::Matrix3d& F) : F_(F) {
  // e spans the null space of F^T: the right singular vector of F^T with the least value.
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(F.transpose(), Eigen::ComputeFullV);
  const Eigen::Vector3d e = svd.matrixV().col(2);
  // Beyond ~1e9 px the bearings of image points no longer differ in double precision.
  parallel_ = std::abs(e.z()) < 1e-9 * e.head<2>().norm();
  if (parallel_)
    normal_ = Eigen::Vector2d(-e.y(), e.x()).normalized();
  else
    epipole_ = e.head<2>() / e.z();
}

void EpipolarIndex::build(const std::vector<Eigen::Vector2d>& points_b) {
  points_ = &points_b;
  const size_t n = points_b.size();
  std::vector<double> key(n);
  min_radius_ = std::numeric_limits<double>::infinity();
  for (size_t j = 0; j < n; ++j) {
    if (parallel_) {
      key[j] = normal_.dot(points_b[j]);
    } else {
      const Eigen::Vector2d d = points_b[j] - epipole_;
      key[j] = std::atan2(d.y(), d.x());
      min_radius_ = std::min(min_radius_, d.norm());
    }
    // A point without finite coordinates is on no line; NaN keys would also break the sort.
    if (!std::isfinite(key[j])) key[j] = std::numeric_limits<double>::infinity();
  }
  order_.resize(n);
  for (size_t j = 0; j < n; ++j) order_[j] = static_cast<int>(j);
  std::sort(order_.begin(), order_.end(), [&](int a, int b) { return key[size_t(a)] < key[size_t(b)]; });
  keys_.resize(n);
  for (size_t k = 0; k < n; ++k) keys_[k] = key[size_t(order_[k])];
}

void EpipolarIndex::append_range(double lo, double hi, std::vector<int>& out) const {
  const auto first = std::lower_bound(keys_.begin(), keys_.end(), lo);
  const auto last = std::upper_bound(first, keys_.end(), hi);
  for (auto it = first; it != last; ++it) out.push_back(order_[size_t(it - keys_.begin())]);
}

void EpipolarIndex::near_line(const Eigen::Vector2d& x_a, double max_px, std::vector<int>& out) const {
  if (!points_ || keys_.empty()) return;
  const Eigen::Vector3d l = F_ * Eigen::Vector3d(x_a.x(), x_a.y(), 1.0);
  const double ln = l.head<2>().norm();
  if (ln < 1e-12) return;
  const size_t begin = out.size();
  // Candidates by key with a margin for rounding (the line through e only to ~1e-12), then the
  // exact test.
  constexpr double kMarginPx = 0.5;
  if (parallel_) {
    // Points on the line: l_xy . x = -l_z, and l_xy is +-normal_ * ln.
    const double s0 = -l.z() / ln * (normal_.dot(l.head<2>()) >= 0 ? 1.0 : -1.0);
    append_range(s0 - max_px - kMarginPx, s0 + max_px + kMarginPx, out);
  } else {
    const double reach = max_px + kMarginPx;
    if (reach >= min_radius_) {
      append_range(-M_PI - 1.0, M_PI + 1.0, out);
    } else {
      const double half = std::asin(reach / min_radius_);
      const double psi = std::atan2(-l.x(), l.y());  // the line's direction (l_y, -l_x)
      for (const double centre : {psi, psi > 0 ? psi - M_PI : psi + M_PI}) {
        const double lo = centre - half, hi = centre + half;
        append_range(std::max(lo, -M_PI), std::min(hi, M_PI), out);
        if (lo < -M_PI) append_range(lo + 2 * M_PI, M_PI, out);
        if (hi > M_PI) append_range(-M_PI, hi - 2 * M_PI, out);
      }
    }
  }
  const double lim = max_px * ln;
  const auto kept = std::remove_if(out.begin() + long(begin), out.end(), [&](int j) {
    const auto& xb = (*points_)[size_t(j)];
    return std::abs(l.x() * xb.x() + l.y() * xb.y() + l.z()) > lim;
  });
  out.erase(kept, out.end());
  std::sort(out.begin() + long(begin), out.end());
  out.erase(std::unique(out.begin() + long(begin), out.end()), out.end());
}

double epipolar_distance_px(const Eigen::Matrix3d& F, const Eigen::Vector2d& xa,
                            const Eigen::Vector2d& xb) {
  const Eigen::Vector3d ha(xa.x(), xa.y(), 1.0), hb(xb.x(), xb.y(), 1.0);
  const Eigen::Vector3d lb = F * ha;              // line in b
  const Eigen::Vector3d la = F.transpose() * hb;  // line in a
  const double e = hb.dot(lb);
  const double nb = lb.head<2>().squaredNorm(), na = la.head<2>().squaredNorm();
  if (nb <= 0 || na <= 0) return std::numeric_limits<double>::infinity();
  return std::sqrt(0.5 * (e * e / nb + e * e / na));
}

bool passes_epipolar(const Eigen::Matrix3d& F, const Eigen::Vector2d& xa, const Eigen::Vector2d& xb,
                     double max_px) {
  const Eigen::Vector3d ha(xa.x(), xa.y(), 1.0), hb(xb.x(), xb.y(), 1.0);
  const Eigen::Vector3d lb = F * ha;
  const Eigen::Vector3d la = F.transpose() * hb;
  const double e2 = hb.dot(lb) * hb.dot(lb);
  const double nb = lb.head<2>().squaredNorm(), na = la.head<2>().squaredNorm();
  if (nb <= 0 || na <= 0) return false;
  // 0.5 * (e2/nb + e2/na) <= max^2, multiplied through by na*nb to avoid divisions.
  return 0.5 * e2 * (na + nb) <= max_px * max_px * na * nb;
}

EpipolarFilter::EpipolarFilter(const CameraModel& a, const CameraModel& b, double max_px_)
    : F(fundamental_from_calibration(a, b)), max_px(max_px_) {}

ViewOverlap view_overlap(const CameraModel& a, const CameraModel& b,
                         const ViewOverlapOptions& options) {
  ViewOverlap out;
  const Eigen::Vector3d za = a.T_rig_cam.linear().col(2), zb = b.T_rig_cam.linear().col(2);
  // atan2 keeps full precision near 0 and 180 deg, where acos of the dot product does not.
  out.axis_angle_deg = std::atan2(za.cross(zb).norm(), za.dot(zb)) * 180.0 / M_PI;

  // Sample rays over a's image and depths along them; a ray counts as shared if some depth puts
  // its point in front of b and inside b's image (a shared volume, not only a shared direction).
  const PinholeCamera pa = make_pinhole_camera(a), pb = make_pinhole_camera(b);
  const int g = std::max(options.grid, 2);
  const int nd = std::max(options.depth_samples, 2);
  const double log_near = std::log(options.near_m), log_far = std::log(options.far_m);
  int shared = 0;
  for (int iy = 0; iy < g; ++iy) {
    for (int ix = 0; ix < g; ++ix) {
      const Eigen::Vector2d px((a.width - 1) * (ix + 0.5) / g, (a.height - 1) * (iy + 0.5) / g);
      const Eigen::Vector2d xn = pa.normalize(px);
      const Eigen::Vector3d ray_cam(xn.x(), xn.y(), 1.0);
      for (int k = 0; k < nd; ++k) {
        const double depth = std::exp(log_near + (log_far - log_near) * k / (nd - 1));
        const Eigen::Vector3d p_rig = a.T_rig_cam * (ray_cam * depth);
        const Eigen::Vector3d p_b = pb.to_cam(p_rig);
        if (p_b.z() <= 0) continue;
        if (b.in_image(pb.project(p_b))) {
          ++shared;
          break;
        }
      }
    }
  }
  out.shared_fraction = static_cast<double>(shared) / (g * g);
  out.overlap = out.axis_angle_deg < options.max_axis_angle_deg &&
                out.shared_fraction >= options.min_shared_fraction;
  return out;
}

}  // namespace headtrack::estimation
