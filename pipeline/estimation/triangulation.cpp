// Triangulation (Hartley & Zisserman 2004 §12.2 linear, then §12.1 reprojection-error refinement).
#include "pipeline/estimation/triangulation.hpp"

#include <algorithm>
#include <cmath>

#include <Eigen/Cholesky>

namespace headtrack::estimation {

const char* to_string(TriangulationStatus status) {
  switch (status) {
    case TriangulationStatus::ok: return "ok";
    case TriangulationStatus::too_few_views: return "too_few_views";
    case TriangulationStatus::too_many_views: return "too_many_views";
    case TriangulationStatus::invalid_camera: return "invalid_camera";
    case TriangulationStatus::degenerate: return "degenerate";
    case TriangulationStatus::behind_camera: return "behind_camera";
    case TriangulationStatus::reprojection_error: return "reprojection_error";
    case TriangulationStatus::small_angle: return "small_angle";
  }
  return "unknown";
}

namespace {

// Linear triangulation in normalised coordinates with the point's w fixed to 1 (our landmarks
// are finite, so the inhomogeneous form of the DLT suffices): per view
//   (x r3 - r1) . X = t1 - x t3,   (y r3 - r2) . X = t2 - y t3,
// accumulated straight into the 3x3 normal equations.
bool linear_triangulation(std::span<const PinholeCamera> cameras,
                          std::span<const ViewObservation> views, Eigen::Vector3d& X) {
  Eigen::Matrix3d A = Eigen::Matrix3d::Zero();
  Eigen::Vector3d b = Eigen::Vector3d::Zero();
  for (const auto& v : views) {
    const PinholeCamera& c = cameras[static_cast<std::size_t>(v.camera)];
    const Eigen::Vector2d xn = c.normalize(v.ideal_px);
    const Eigen::Matrix3d& R = c.R_cam_rig;
    const Eigen::Vector3d& t = c.t_cam_rig;
    const Eigen::Vector3d row_x = xn.x() * R.row(2).transpose() - R.row(0).transpose();
    const Eigen::Vector3d row_y = xn.y() * R.row(2).transpose() - R.row(1).transpose();
    const double bx = t.x() - xn.x() * t.z(), by = t.y() - xn.y() * t.z();
    A.noalias() += row_x * row_x.transpose() + row_y * row_y.transpose();
    b += row_x * bx + row_y * by;
  }
  const Eigen::LDLT<Eigen::Matrix3d> ldlt(A);
  // Parallel rays make A rank 2; rcond is cheap for 3x3.
  if (ldlt.info() != Eigen::Success || !(ldlt.rcond() > 1e-14)) return false;
  X = ldlt.solve(b);
  return X.allFinite();
}

}  // namespace

Triangulation triangulate(std::span<const PinholeCamera> cameras,
                          std::span<const ViewObservation> views,
                          const TriangulationOptions& options) {
  Triangulation out;
  const int n = static_cast<int>(views.size());
  out.num_views = std::min(n, kMaxTriangulationViews);
  if (n < 2) return out;
  if (n > kMaxTriangulationViews) {
    out.status = TriangulationStatus::too_many_views;
    return out;
  }
  for (int i = 0; i < n; ++i) {
    const int ci = views[static_cast<std::size_t>(i)].camera;
    if (ci < 0 || static_cast<std::size_t>(ci) >= cameras.size()) {
      out.status = TriangulationStatus::invalid_camera;
      return out;
    }
    for (int j = 0; j < i; ++j) {
      if (views[static_cast<std::size_t>(j)].camera == ci) {
        out.status = TriangulationStatus::invalid_camera;
        return out;
      }
    }
  }

  Eigen::Vector3d X;
  if (!linear_triangulation(cameras, views, X)) {
    out.status = TriangulationStatus::degenerate;
    return out;
  }
  const auto cam_of = [&](const ViewObservation& v) -> const PinholeCamera& {
    return cameras[static_cast<std::size_t>(v.camera)];
  };
  const auto in_front = [&](const Eigen::Vector3d& P) {
    for (const auto& v : views)
      if (cam_of(v).to_cam(P).z() <= options.min_depth_m) return false;
    return true;
  };
  // Cheirality before refinement too: a DLT point behind a camera is a mismatch, and refining it
  // would only move it along the wrong ray.
  if (!in_front(X)) {
    out.X_rig = X;
    out.status = TriangulationStatus::behind_camera;
    return out;
  }

  // Gauss-Newton on the reprojection error: the DLT minimises an algebraic error weighted by
  // depth; the refinement gives the pixel-error optimum the thresholds below are stated in.
  for (int it = 0; it < options.refine_iterations; ++it) {
    Eigen::Matrix3d H = Eigen::Matrix3d::Zero();
    Eigen::Vector3d g = Eigen::Vector3d::Zero();
    for (const auto& v : views) {
      const PinholeCamera& c = cam_of(v);
      const Eigen::Vector3d P = c.to_cam(X);
      const double iz = 1.0 / P.z();
      const Eigen::Vector2d r(c.fx * P.x() * iz + c.cx - v.ideal_px.x(),
                              c.fy * P.y() * iz + c.cy - v.ideal_px.y());
      const Eigen::Matrix<double, 2, 3> J = c.pixel_jacobian_rig(P);
      H.noalias() += J.transpose() * J;
      g.noalias() += J.transpose() * r;
    }
    const Eigen::LDLT<Eigen::Matrix3d> ldlt(H);
    if (ldlt.info() != Eigen::Success) break;
    const Eigen::Vector3d step = ldlt.solve(g);
    if (!step.allFinite()) break;
    const Eigen::Vector3d X_new = X - step;
    if (!in_front(X_new)) break;  // keep the last point in front; the check below reports it
    X = X_new;
    out.iterations = it + 1;
    if (step.norm() < 1e-12 * (1.0 + X.norm())) break;
  }
  out.X_rig = X;

  out.max_reprojection_px = 0;
  for (int i = 0; i < n; ++i) {
    const ViewObservation& v = views[static_cast<std::size_t>(i)];
    const PinholeCamera& c = cam_of(v);
    const double e = (c.project(c.to_cam(X)) - v.ideal_px).norm();
    out.reprojection_px[static_cast<std::size_t>(i)] = e;
    out.max_reprojection_px = std::max(out.max_reprojection_px, e);
  }
  double min_cos = 1.0;
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector3d di = (X - cam_of(views[static_cast<std::size_t>(i)]).center_rig).normalized();
    for (int j = 0; j < i; ++j) {
      const Eigen::Vector3d dj =
          (X - cam_of(views[static_cast<std::size_t>(j)]).center_rig).normalized();
      min_cos = std::min(min_cos, di.dot(dj));
    }
  }
  out.angle_deg = std::acos(std::clamp(min_cos, -1.0, 1.0)) * 180.0 / M_PI;

  if (!in_front(X)) {
    out.status = TriangulationStatus::behind_camera;
  } else if (!(out.max_reprojection_px <= options.max_reprojection_px)) {
    out.status = TriangulationStatus::reprojection_error;
  } else if (out.angle_deg < options.min_angle_deg) {
    out.status = TriangulationStatus::small_angle;
  } else {
    out.status = TriangulationStatus::ok;
  }
  return out;
}

Triangulation triangulate(const Rig& rig, std::span<const ViewObservation> views,
                          const TriangulationOptions& options) {
  const std::vector<PinholeCamera> cameras = make_pinhole_cameras(rig);
  return triangulate(cameras, views, options);
}

}  // namespace headtrack::estimation
