#include "pipeline/engine/static_scene.hpp"

#include <cmath>

namespace headtrack {

int64_t StaticScene::key(int64_t i, int64_t j, int64_t k) const {
  // 21 bits per axis: +-1 M cells of 8 mm or more, far beyond any rig.
  constexpr int64_t kMask = (int64_t(1) << 21) - 1;
  return ((i & kMask) << 42) | ((j & kMask) << 21) | (k & kMask);
}

void StaticScene::add(const Eigen::Vector3d& X_rig, bool wide) {
  if (!(radius_m_ > 0) || !X_rig.allFinite()) return;
  const auto c = (X_rig / cell_m_).array().floor().cast<int64_t>();
  const double r = wide ? wide_radius_m_ : radius_m_;
  cells_[key(c.x(), c.y(), c.z())].push_back(
      Eigen::Vector4f(float(X_rig.x()), float(X_rig.y()), float(X_rig.z()), float(r * r)));
  ++count_;
}

bool StaticScene::contains(const Eigen::Vector3d& X_rig) const {
  if (cells_.empty() || !X_rig.allFinite()) return false;
  const Eigen::Vector3f x = X_rig.cast<float>();
  const auto c = (X_rig / cell_m_).array().floor().cast<int64_t>();
  for (int64_t di = -1; di <= 1; ++di)
    for (int64_t dj = -1; dj <= 1; ++dj)
      for (int64_t dk = -1; dk <= 1; ++dk) {
        const auto it = cells_.find(key(c.x() + di, c.y() + dj, c.z() + dk));
        if (it == cells_.end()) continue;
        for (const auto& p : it->second)
          if ((p.head<3>() - x).squaredNorm() <= p.w()) return true;
      }
  return false;
}

}  // namespace headtrack
