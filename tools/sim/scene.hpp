// The static world around the head (room, bed, headrest, gown, head coil) and its lighting, fixed
// in the rig frame; built per rig preset with seeded procedural textures.
#pragma once

#include <Eigen/Core>
#include <memory>
#include <string>
#include <vector>

#include "tools/sim/head_model.hpp"
#include "tools/sim/mesh.hpp"

namespace headtrack::sim {

// Directional lights plus ambient, fixed in the rig frame: radiance = albedo * shade, with
// shade = ambient + sum_k intensity_k * max(0, n . to_light_k).
struct Lighting {
  double ambient = 0.3;
  std::vector<Eigen::Vector3d> to_light;  // unit vectors towards each light, rig frame
  std::vector<double> intensity;

  float shade(const Eigen::Vector3d& n_rig) const;
};

struct SceneObject {
  std::string name;
  Mesh mesh;  // rig frame, metres
  std::shared_ptr<const Texture> texture;
  bool cull_back_faces = true;
};

struct Scene {
  std::vector<SceneObject> objects;
  Lighting lighting;
};

enum class SceneKind { kPet, kMriCoil };

struct SceneOptions {
  SceneKind kind = SceneKind::kPet;
  uint64_t seed = 0;
  // The head's reference pose: the body of the scan (shoulders) and the headrest are placed for
  // the head at this pose.
  Eigen::Isometry3d T_rig_head_ref = Eigen::Isometry3d::Identity();
  // mri2: the coil window (head frame at the reference): centre on the forehead and half-size.
  Eigen::Vector3d window_centre_head = Eigen::Vector3d(0, 0.05, 0.1);
  double window_half_width = 0.045, window_half_height = 0.032;
  double coil_radius = 0.135;  // metres from the head's long axis
  // The scan's shoulders as static background; false when they move (leave-pair events shift
  // the whole subject) and are rendered with the head instead.
  bool include_body = true;
};

Scene build_scene(const HeadModel& head, const SceneOptions& options);

// A seeded procedural texture with detail at many scales (blobs, strokes, speckle), in [0, 1].
std::shared_ptr<Texture> procedural_texture(uint64_t seed, int size, double mean, double contrast,
                                            int style);

}  // namespace headtrack::sim
