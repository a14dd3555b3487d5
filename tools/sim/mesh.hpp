// Triangle meshes for the simulator: a glTF 2.0 binary (.glb) reader and the textured Mesh type.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <cstdint>
#include <filesystem>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "pipeline/core/result.hpp"

namespace headtrack::sim {

// An indexed triangle mesh. Winding is counter-clockwise seen from outside (glTF convention), so
// (b - a) x (c - a) points out of the surface.
struct Mesh {
  std::vector<Eigen::Vector3f> positions;
  std::vector<Eigen::Vector3f> normals;  // per vertex, unit length
  std::vector<Eigen::Vector2f> uvs;      // texture coordinates, (0,0) = top-left of the image
  std::vector<std::array<uint32_t, 3>> triangles;
};

// Reads the first primitive of the first mesh of a .glb: POSITION, NORMAL (computed when absent)
// and TEXCOORD_0 (zeros when absent), with the node's scale/rotation/translation applied. glTF
// texture coordinates already have (0,0) at the top-left of the image, so no flip is needed.
Result<Mesh> load_glb(const std::filesystem::path& file);

// Recomputes per-vertex normals as area-weighted face normals.
void compute_normals(Mesh& mesh);

// A grayscale albedo texture (the cameras are monochrome: colour textures are converted with
// Rec. 601 luma). 8-bit keeps the 2048^2 head texture cache-friendly; albedo = value / 255.
struct Texture {
  cv::Mat image;  // CV_8UC1, at least 2 x 2
  // Texture coordinates outside [0, 1] repeat the image mirrored (seamless tiling for large
  // background surfaces); otherwise they clamp to the edge.
  bool mirrored_repeat = false;

  // From a CV_32F albedo in [0, 1] (clamped, rounded).
  static Texture from_albedo(const cv::Mat& albedo);
};

Result<Texture> load_texture(const std::filesystem::path& file);

}  // namespace headtrack::sim
