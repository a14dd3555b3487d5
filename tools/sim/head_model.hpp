// The simulated subject: the Lee Perry-Smith head scan scaled to an adult head, its head frame,
// facial landmarks, the neck blend to the static body, and non-rigid facial deformations.
#pragma once

#include <Eigen/Core>
#include <filesystem>
#include <string>
#include <vector>

#include "pipeline/core/result.hpp"
#include "tools/eval/brain_cloud.hpp"
#include "tools/sim/mesh.hpp"

namespace headtrack::sim {

struct Landmark {
  std::string name;
  Eigen::Vector3d p_head = Eigen::Vector3d::Zero();  // metres, on the skin surface
  Eigen::Vector2f uv = Eigen::Vector2f::Zero();      // texture coordinate of that surface point
};

// Non-rigid facial motion (events eyebrow/smile/talk): a per-vertex displacement field at full
// amplitude, in the head frame (metres).
enum class FaceAction { kEyebrow, kSmile, kTalk };

struct HeadModel {
  // Head part: moves with the head pose (neck vertices blend towards the body, see weight).
  Mesh head;
  std::vector<float> weight;  // per head vertex: 1 rigid with the head, 0 attached to the body
  // Body part (shoulders/chest of the scan): static, rendered into the cached background.
  Mesh body;
  Texture texture;
  std::vector<Landmark> landmarks;  // the 16 facial landmarks of seed 000 §2.3.1.2
  eval::HeadLandmarks eval_landmarks;
  // Full-amplitude displacement of every head vertex for each FaceAction (index = enum value).
  std::vector<std::vector<Eigen::Vector3f>> action_displacement;

  // How the head frame was built (recorded in sim.yaml).
  double metres_per_unit = 0;
  Eigen::Vector3d origin_mesh = Eigen::Vector3d::Zero();  // head-frame origin in mesh units
  Eigen::Vector3d tmj_head = Eigen::Vector3d::Zero();     // jaw hinge used by "talk"
  Eigen::Vector3d neck_pivot_head = Eigen::Vector3d::Zero();  // pivot for clinical/laser motion
  std::filesystem::path mesh_file, texture_file;
};

struct HeadModelOptions {
  std::filesystem::path mesh_file;
  std::filesystem::path texture_file;
  // Fine procedural skin detail (pores, blemishes) multiplied into the albedo so close-up views
  // (mri2, 0.2 mm pixels) have texture; 0 disables. Seeded.
  double skin_detail = 0.12;
  uint64_t seed = 0;
  int texture_size = 2048;  // albedo is resampled to this size before adding the detail
  bool mark_landmarks = false;  // paint a dark dot at each landmark (visual check)
};

// The default asset folder (compile-time HEADTRACK_ASSET_DIR, or next to the executable).
std::filesystem::path default_asset_dir();

Result<HeadModel> load_head_model(const HeadModelOptions& options);

// Head vertices (head frame) with the facial actions applied at the given amplitudes
// (0 = neutral, 1 = full).
void deform_head(const HeadModel& model, const std::array<float, 3>& action_amplitude,
                 std::vector<Eigen::Vector3f>& out);

// Finds the landmark by name (throws nothing; nullptr when absent).
const Landmark* find_landmark(const HeadModel& model, const std::string& name);

}  // namespace headtrack::sim
