// Where the static scene is: rig-frame points of landmarks found to stay put while the head
// moved (head coil, headrest, bed). The rig is fixed to the scanner, so such a point never
// becomes part of the head; new tracks there are not added to the map again.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <unordered_map>
#include <vector>

namespace headtrack {

class StaticScene {
 public:
  explicit StaticScene(double radius_m = 0.004) : radius_m_(radius_m), cell_m_(2 * radius_m) {}

  void add(const Eigen::Vector3d& X_rig);
  // True when a registered point lies within the radius of X_rig.
  bool contains(const Eigen::Vector3d& X_rig) const;
  size_t size() const { return count_; }
  void clear() {
    cells_.clear();
    count_ = 0;
  }

 private:
  int64_t key(int64_t i, int64_t j, int64_t k) const;
  double radius_m_, cell_m_;
  std::unordered_map<int64_t, std::vector<Eigen::Vector3f>> cells_;
  size_t count_ = 0;
};

}  // namespace headtrack
