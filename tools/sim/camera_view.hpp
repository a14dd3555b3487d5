// One simulated camera: the ideal-pixel canvas that covers its distorted image, the distortion
// map, the cached static background, and per-frame head rendering plus sensor exposure.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <map>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "pipeline/core/camera.hpp"
#include "pipeline/core/result.hpp"
#include "tools/sim/raster.hpp"
#include "tools/sim/scene.hpp"

namespace headtrack::sim {

class CameraView;

// The head at one instant (a sub-frame of the exposure): vertices in the rig frame and their
// shade.
struct HeadInstant {
  std::vector<Eigen::Vector3f> p_rig;
  std::vector<float> shade;
};

struct SensorModel {
  double gain_dn = 210;        // DN per unit radiance (albedo 1 under shade 1)
  double read_noise_dn = 2.0;  // Gaussian read noise, sigma in DN
  double electrons_per_dn = 40;  // shot noise: variance = DN / electrons_per_dn; <= 0 disables
  bool noise = true;
};

// Per-thread scratch memory reused from frame to frame (no allocation in steady state), including
// a private copy of each camera's 1x background canvas into which the head is composited.
struct RenderScratch {
  struct Canvas {
    cv::Mat image;    // 1x canvas: background with the last head patch
    cv::Rect dirty;   // where it differs from the background
    uint64_t background_id = 0;  // which render_background() the copy was taken from
  };
  std::map<const CameraView*, Canvas> canvases;
  std::vector<float> color, inv_z, accum;
  std::vector<Eigen::Vector3f> p_cam;
  cv::Mat patch;
  // Accumulated stage CPU times (profiling; docs/simulator.md "Speed").
  double raster_s = 0, filter_s = 0, distort_s = 0, expose_s = 0;
};

// The head's contribution to one output image: radiance (gain not applied) of the distorted
// pixels in out_roi; every other pixel shows the cached background.
struct HeadPatch {
  cv::Rect out_roi;
  cv::Mat radiance;  // CV_32F, out_roi.size(); header over scratch memory
};

class CameraView {
 public:
  // supersample: canvas pixels per ideal pixel (anti-aliasing). vignetting: relative darkening
  // at the image corners (0 = none).
  static Result<CameraView> create(const CameraModel& cam, int supersample, double vignetting);

  // Renders the static scene once into the cached background.
  void render_background(const Scene& scene);

  // Renders the head averaged over the given instants (exposure motion blur).
  HeadPatch render_head(const Mesh& head, const Texture& texture,
                        const std::vector<HeadInstant>& instants, RenderScratch& scratch) const;

  // Background + head patch -> 8-bit image with sensor noise drawn from a generator seeded by
  // noise_seed.
  cv::Mat expose(const HeadPatch& patch, const SensorModel& sensor, uint64_t noise_seed,
                 RenderScratch* scratch = nullptr) const;

  const CameraModel& camera() const { return cam_; }
  const PinholeCanvas& canvas() const { return hi_; }
  int supersample() const { return ss_; }
  // Ideal (undistorted) pixel of the 1x canvas origin.
  int canvas_u0() const { return u0_; }
  int canvas_v0() const { return v0_; }
  const cv::Mat& background_radiance() const { return bg_out_; }

 private:
  CameraModel cam_;
  int ss_ = 2;
  double vignetting_ = 0;
  int u0_ = 0, v0_ = 0, w1_ = 0, h1_ = 0;  // 1x canvas in ideal pixels
  PinholeCanvas hi_;
  Eigen::Matrix3f R_cam_rig_;
  Eigen::Vector3f t_cam_rig_;
  cv::Mat map1_, map2_;     // output pixel -> 1x canvas, OpenCV fixed-point remap maps
  cv::Mat vignette_;        // output-size gain
  cv::Mat bg_color_hi_, bg_invz_hi_;
  cv::Mat bg_1x_;           // box-filtered background canvas
  cv::Mat bg_out_;          // distorted, vignetted background radiance
  // Unique per render_background() call over all views, so a scratch canvas never outlives the
  // background it copied (even if another view reuses this address).
  uint64_t bg_id_ = 0;
};

// Undistorted normalised coordinates of a distorted normalised point by Newton's method with the
// analytic Jacobian, started from guess (warm starts make whole-image maps fast).
Eigen::Vector2d undistort_newton(const CameraModel& cam, const Eigen::Vector2d& xd,
                                 Eigen::Vector2d guess);

}  // namespace headtrack::sim
