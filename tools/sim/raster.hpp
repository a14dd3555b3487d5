// Triangle rasteriser with a z-buffer, perspective-correct texture coordinates and shading, in an
// ideal (undistorted) pinhole pixel space; lens distortion is applied afterwards (camera_view.hpp).
#pragma once

#include <Eigen/Core>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "tools/sim/mesh.hpp"

namespace headtrack::sim {

// Pinhole projection of camera-frame points straight into canvas pixel coordinates:
// x = fx * X / Z + cx. Pixel (0,0) is the centre of the canvas's top-left pixel.
struct PinholeCanvas {
  double fx = 1, fy = 1, cx = 0, cy = 0;
  int width = 0, height = 0;
  double near_z = 0.005;  // metres; geometry closer to the camera plane is clipped away
};

// The part of a canvas that is rendered into: canvas pixels [ox, ox + cols) x [oy, oy + rows).
// color is CV_32F radiance; inv_z is CV_32F 1/Z (0 = empty, larger = nearer).
struct RasterBuffer {
  cv::Mat color;
  cv::Mat inv_z;
  int ox = 0, oy = 0;
};

// One mesh to draw: vertex positions already in the camera frame, one shade factor per vertex
// (lighting, multiplied with the texture), texture coordinates and triangles from `mesh`.
struct DrawItem {
  const std::vector<Eigen::Vector3f>* p_cam = nullptr;
  const std::vector<float>* shade = nullptr;
  const Mesh* mesh = nullptr;
  const Texture* texture = nullptr;
  bool cull_back_faces = true;
};

struct RasterStats {
  long triangles_drawn = 0;
  long pixels_written = 0;
};

// Draws the item into buf with a depth test (nearest wins). Triangles crossing the near plane are
// clipped; the rest are rasterised at pixel centres with incremental plane equations.
RasterStats rasterize(const PinholeCanvas& canvas, const DrawItem& item, RasterBuffer& buf);

// Bilinear texture lookup, uv in [0,1] with (0,0) at the top-left of the image, clamped at edges.
float sample_texture(const Texture& tex, float u, float v);

}  // namespace headtrack::sim
