#include "pipeline/estimation/surface_icp.hpp"

#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <nanoflann.hpp>
#include <utility>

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

Eigen::Matrix3d skew(const Eigen::Vector3d& a) {
  Eigen::Matrix3d S;
  S << 0, -a.z(), a.y(), a.z(), 0, -a.x(), -a.y(), a.x(), 0;
  return S;
}

// Unit normal of the model's surface at point i (a plane fit to its neighbours), computed once.
class ModelNormals {
 public:
  ModelNormals(const KdTree& tree, std::span<const Eigen::Vector3d> model, const SurfaceIcpOptions& o)
      : tree_(tree), model_(model), o_(o), state_(model.size(), 0), normal_(model.size(), Eigen::Vector3d::Zero()) {}

  // Zero when the neighbourhood is no surface patch (too few points, a line, a blob).
  const Eigen::Vector3d& at(size_t i) {
    if (state_[i] == 0) {
      state_[i] = 1;
      std::vector<std::pair<size_t, double>> near;
      tree_.radiusSearch(model_[i].data(), o_.normal_radius_m * o_.normal_radius_m, near, nanoflann::SearchParams(32, 0, false));
      if (static_cast<int>(near.size()) >= o_.normal_min_neighbours) {
        Eigen::Vector3d mean = Eigen::Vector3d::Zero();
        for (const auto& [j, d2] : near) mean += model_[j];
        mean /= double(near.size());
        Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
        for (const auto& [j, d2] : near) cov += (model_[j] - mean) * (model_[j] - mean).transpose();
        const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov);
        if (eig.eigenvalues()(0) <= 0.3 * eig.eigenvalues()(1)) normal_[i] = eig.eigenvectors().col(0).normalized();
      }
    }
    return normal_[i];
  }

 private:
  const KdTree& tree_;
  std::span<const Eigen::Vector3d> model_;
  const SurfaceIcpOptions& o_;
  std::vector<std::uint8_t> state_;
  std::vector<Eigen::Vector3d> normal_;
};

}  // namespace

SurfaceIcpResult align_surface(std::span<const Eigen::Vector3d> model, std::span<const Eigen::Vector3d> data,
                               const Eigen::Isometry3d& M0, const SurfaceIcpOptions& o) {
  SurfaceIcpResult res;
  res.M = M0;
  if (model.size() < 3 || data.size() < 3 || o.iterations < 1) return res;
  CloudAdaptor cloud{model};
  KdTree tree(3, cloud, nanoflann::KDTreeSingleIndexAdaptorParams(10));
  tree.buildIndex();
  ModelNormals normals(tree, model, o);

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
    const Eigen::Vector3d& n = normals.at(j);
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
    Eigen::Matrix<double, 6, 6> H = Eigen::Matrix<double, 6, 6>::Zero();
    Eigen::Matrix<double, 6, 1> g = Eigen::Matrix<double, 6, 1>::Zero();
    const auto huber = [&](double e) { return std::abs(e) <= o.huber_m ? 1.0 : o.huber_m / std::abs(e); };
    for (const auto& [i, j] : pairs) {
      const Eigen::Vector3d y = M * model[j];
      const Eigen::Vector3d a = y - c;
      lever2 += a.squaredNorm();
      const Eigen::Vector3d d = data[i] - y;  // residual before the update
      const Eigen::Vector3d& n_model = normals.at(j);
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
    Eigen::Matrix<double, 6, 1> s;
    s << lever, lever, lever, 1, 1, 1;
    const Eigen::Matrix<double, 6, 6> Hs = s.asDiagonal().inverse() * H * s.asDiagonal().inverse();
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 6, 6>> eig(Hs);
    const double lo = eig.eigenvalues()(0), hi = eig.eigenvalues()(5);
    res.condition = lo > 0 ? hi / lo : std::numeric_limits<double>::infinity();
    if (!(lo > 0) || res.condition > 1e12) return res;
    const Eigen::Matrix<double, 6, 1> delta = -H.ldlt().solve(g);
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
