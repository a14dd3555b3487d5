// Where the static scene is: rig-frame points of landmarks found to stay put while the head
// moved (head coil, headrest, bed). The rig is fixed to the scanner, so such a point never
// becomes part of the head; new tracks there are not added to the map again.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <cstdint>
#include <unordered_map>
#include <vector>

namespace headtrack {

class StaticScene {
 public:
  // `wide_radius_m`: for points of a separate static object (found by the two-motion split),
  // whose whole surroundings are static scene (a coil's texture between its mapped points).
  explicit StaticScene(double radius_m = 0.004, double wide_radius_m = 0)
      : radius_m_(radius_m),
        wide_radius_m_(std::max(radius_m, wide_radius_m)),
        cell_m_(2 * std::max(radius_m, wide_radius_m)) {}

  void add(const Eigen::Vector3d& X_rig, bool wide = false);
  // True when a registered point lies within its radius of X_rig.
  bool contains(const Eigen::Vector3d& X_rig) const;
  size_t size() const { return count_; }
  void clear() {
    cells_.clear();
    count_ = 0;
  }

 private:
  int64_t key(int64_t i, int64_t j, int64_t k) const;
  double radius_m_, wide_radius_m_, cell_m_;
  std::unordered_map<int64_t, std::vector<Eigen::Vector4f>> cells_;  // x, y, z, radius^2
  size_t count_ = 0;
};

}  // namespace headtrack
