#include "pipeline/estimation/robust.hpp"
#include "pipeline/estimation/surface_icp.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <nanoflann.hpp>
#include <utility>

#include "pipeline/estimation/se3.hpp"

namespace headtrack::estimation {

namespace {

struct CloudAdaptor {
  std::span<const Eigen::Vector3d> points;
  size_t kdtree_get_point_count() const { return points.size(); }
  double kdtree_get_pt(size_t i, size_t dim) const { return points[i][static_cast<Eigen::Index>(dim)]; }
  template <class Box>
  bool kdtree_get_bbox(Box&) const {
    return false;
  }
};

using KdTree = nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<double, CloudAdaptor>, CloudAdaptor, 3, size_t>;

}  // namespace

std::optional<Eigen::Vector3d> plane_normal(std::span<const Eigen::Vector3d> points) {
  if (points.empty()) return std::nullopt;
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& X : points) mean += X;
  mean /= double(points.size());
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (const auto& X : points) cov += (X - mean) * (X - mean).transpose();
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov);
  if (eig.eigenvalues()(0) > 0.3 * eig.eigenvalues()(1)) return std::nullopt;
  return eig.eigenvectors().col(0).normalized();
}

struct SurfaceModel::Index {
  CloudAdaptor cloud;
  KdTree tree;
  explicit Index(std::span<const Eigen::Vector3d> model)
      : cloud{model}, tree(3, cloud, nanoflann::KDTreeSingleIndexAdaptorParams(10)) {
    tree.buildIndex();
  }
};

SurfaceModel::SurfaceModel(std::span<const Eigen::Vector3d> model, const SurfaceIcpOptions& options)
    : model_(model),
      options_(options),
      index_(model.size() >= 3 ? std::make_unique<Index>(model) : nullptr),
      normal_fitted_(model.size(), 0),
      normals_(model.size(), Eigen::Vector3d::Zero()) {}

SurfaceModel::~SurfaceModel() = default;

const Eigen::Vector3d& SurfaceModel::normal(size_t i) {
  if (!normal_fitted_[i]) {
    normal_fitted_[i] = 1;
    std::vector<std::pair<size_t, double>> near;
    index_->tree.radiusSearch(model_[i].data(), options_.normal_radius_m * options_.normal_radius_m, near,
                              nanoflann::SearchParams(32, 0, false));
    if (static_cast<int>(near.size()) >= options_.normal_min_neighbours) {
      std::vector<Eigen::Vector3d> points;
      points.reserve(near.size());
      for (const auto& [j, d2] : near) points.push_back(model_[j]);
      if (const auto n = plane_normal(points)) normals_[i] = *n;
    }
  }
  return normals_[i];
}

SurfaceIcpResult align_surface(std::span<const Eigen::Vector3d> model, std::span<const Eigen::Vector3d> data,
                               const Eigen::Isometry3d& M0, const SurfaceIcpOptions& options) {
  return SurfaceModel(model, options).align(data, M0);
}

SurfaceIcpResult SurfaceModel::align(std::span<const Eigen::Vector3d> data, const Eigen::Isometry3d& M0) {
  const SurfaceIcpOptions& o = options_;
  const auto& model = model_;
  SurfaceIcpResult res;
  res.M = M0;
  if (!index_ || data.size() < 3 || o.iterations < 1) return res;
  const KdTree& tree = index_->tree;

  // Pairs at M within radius r: (data index, model index).
  std::vector<std::pair<size_t, size_t>> pairs;
  const auto find_pairs = [&](const Eigen::Isometry3d& M, double r) {
    pairs.clear();
    const Eigen::Isometry3d M_inv = M.inverse();
    for (size_t i = 0; i < data.size(); ++i) {
      if (!data[i].allFinite()) continue;
      const Eigen::Vector3d q = M_inv * data[i];
      size_t j = 0;
      double d2 = 0;
      nanoflann::KNNResultSet<double, size_t> nn(1);
      nn.init(&j, &d2);
      tree.findNeighbors(nn, q.data(), nanoflann::SearchParams());
      if (nn.size() == 1 && d2 <= r * r) pairs.emplace_back(i, j);
    }
  };
  // Point-to-plane distance where the model has a normal there, else the point distance.
  const auto residual = [&](const Eigen::Isometry3d& M, size_t i, size_t j) {
    const Eigen::Vector3d d = data[i] - M * model[j];
    const Eigen::Vector3d& n = normal(j);
    return n.isZero() ? d.norm() : std::abs(n.dot(M.linear().transpose() * d));
  };

  const int shrink = std::max(1, o.iterations / 2);
  Eigen::Isometry3d M = M0;
  for (int it = 0; it < o.iterations; ++it) {
    const double f = std::min(1.0, double(it) / double(std::max(1, shrink - 1)));
    const double r = o.initial_radius_m * std::pow(o.final_radius_m / o.initial_radius_m, f);
    find_pairs(M, r);
    if (pairs.size() < 6) return res;
    // Updates about the paired data's centre: y' = c + R(w) (y - c) + v.
    Eigen::Vector3d c = Eigen::Vector3d::Zero();
    for (const auto& [i, j] : pairs) c += data[i];
    c /= double(pairs.size());
    double lever2 = 0;
    Matrix6d H = Matrix6d::Zero();
    Vector6d g = Vector6d::Zero();
    const auto huber = [&](double e) { return huber_weight(std::abs(e), o.huber_m); };
    for (const auto& [i, j] : pairs) {
      const Eigen::Vector3d y = M * model[j];
      const Eigen::Vector3d a = y - c;
      lever2 += a.squaredNorm();
      const Eigen::Vector3d d = data[i] - y;  // residual before the update
      const Eigen::Vector3d& n_model = normal(j);
      if (!n_model.isZero()) {
        const Eigen::Vector3d n = M.linear() * n_model;
        const double e = n.dot(d);
        Eigen::Matrix<double, 1, 6> J;
        J << -(a.cross(n)).transpose(), -n.transpose();
        const double w = huber(e);
        H += w * J.transpose() * J;
        g += w * J.transpose() * e;
      } else {
        Eigen::Matrix<double, 3, 6> J;
        J << skew(a), -Eigen::Matrix3d::Identity();
        const double w = huber(d.norm());
        H += w * J.transpose() * J;
        g += w * J.transpose() * d;
      }
    }
    // Condition with rotation scaled by the data's extent, so both halves are in metres.
    const double lever = std::sqrt(lever2 / double(pairs.size()));
    Vector6d s;
    s << lever, lever, lever, 1, 1, 1;
    const Matrix6d Hs = s.asDiagonal().inverse() * H * s.asDiagonal().inverse();
    const Eigen::SelfAdjointEigenSolver<Matrix6d> eig(Hs);
    const double lo = eig.eigenvalues()(0), hi = eig.eigenvalues()(5);
    res.condition = lo > 0 ? hi / lo : std::numeric_limits<double>::infinity();
    if (!(lo > 0) || res.condition > 1e12) return res;
    const Vector6d delta = -H.ldlt().solve(g);
    if (!delta.allFinite()) return res;
    const Eigen::Vector3d w = delta.head<3>(), v = delta.tail<3>();
    const double angle = w.norm();
    const Eigen::Matrix3d R = angle > 0 ? Eigen::AngleAxisd(angle, w / angle).toRotationMatrix() : Eigen::Matrix3d::Identity();
    Eigen::Isometry3d G = Eigen::Isometry3d::Identity();
    G.linear() = R;
    G.translation() = c - R * c + v;
    M = G * M;
    if (it + 1 >= shrink && v.norm() + angle * lever < o.stop_displacement_m) {
      res.converged = true;
      break;
    }
  }
  res.M = M;
  find_pairs(M, o.initial_radius_m);
  res.candidates = static_cast<int>(pairs.size());
  double sum2 = 0;
  for (const auto& [i, j] : pairs) {
    if ((data[i] - M * model[j]).norm() > o.final_radius_m) continue;
    const double e = residual(M, i, j);
    sum2 += e * e;
    ++res.inliers;
  }
  res.rms_m = res.inliers > 0 ? std::sqrt(sum2 / res.inliers) : 0;
  return res;
}

}  // namespace headtrack::estimation
