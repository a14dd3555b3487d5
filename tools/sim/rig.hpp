// Camera rigs: the seed 000 four-camera PET bench (pet4), the seed 001 in-coil MRI stereo pair
// (mri2), or any rig read from a dataset folder's sensor.yaml files.
#pragma once

#include <Eigen/Geometry>
#include <array>
#include <string>
#include <vector>

#include "pipeline/core/camera.hpp"
#include "pipeline/core/result.hpp"
#include "tools/sim/scene.hpp"

namespace headtrack::sim {

struct RigSetup {
  std::string name;  // "pet4", "mri2" or the folder
  Rig rig;
  SceneKind scene = SceneKind::kPet;
  double rate_hz = 30;
  double exposure_s = 0.005;
  std::vector<std::array<int, 2>> pairs;  // stereo pairs (cameras {2P, 2P+1})
  Eigen::Isometry3d T_rig_head_ref = Eigen::Isometry3d::Identity();
  std::string head_placement;  // how T_rig_head_ref was chosen
  SceneOptions scene_options;  // coil window etc. (mri2)
};

// pet4 geometry constants (documented in docs/simulator.md).
struct Pet4Geometry {
  Eigen::Vector3d target = Eigen::Vector3d(0, -0.06, 0.09);  // face centre (head frame)
  double side_offset = 0.035;   // pairs aim at opposite sides of the face: target +-x (m)
  double distance = 0.60;       // camera centre to target, m
  double elevation_deg = 45;    // towards the feet: line of sight 135 deg to the head-feet axis
  double pair_azimuth_deg = 25; // pair centres at +-25 deg about the head's long axis
  double pair_angle_deg = 12;   // angle subtended at the target by the two cameras of a pair
};

struct Mri2Geometry {
  Eigen::Vector3d target = Eigen::Vector3d(0, 0.0, 0.092);  // forehead point
  Eigen::Vector3d view_dir = Eigen::Vector3d(0, 0.25, 1).normalized();  // target -> cameras
  double distance = 0.085;      // baseline centre to target, m
  double baseline = 0.050;      // m (seed 001 §3.A: 50.0 mm)
  double convergence_deg = 37;  // angle between the optical axes (seed 001 §3.A: 37.0 deg)
};

// "pet4", "mri2" (hires: 1284x724 instead of 640x360) or a dataset folder.
Result<RigSetup> make_rig(const std::string& spec, bool hires);

// A camera at centre_rig looking at target_rig, image up along up_rig.
Eigen::Isometry3d look_at(const Eigen::Vector3d& centre_rig, const Eigen::Vector3d& target_rig,
                          const Eigen::Vector3d& up_rig);

}  // namespace headtrack::sim
