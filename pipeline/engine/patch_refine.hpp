// Photometric refinement of matched keypoints: a landmark keeps the image patch around its
// keypoint from the frame that defined it (per camera), and later observations are placed by
// aligning that template to the new image (Lucas-Kanade, translation with gain and bias) instead
// of taking the re-detected SIFT position. Why: the SIFT extremum of low-contrast skin texture
// jitters by ~0.8 px from frame to frame under sensor noise, while the aligned template fixes
// the observation to the same surface point the landmark was triangulated from, to a fraction
// of that. Kyme 2018 §2.1.3 uses the SIFT positions directly; this is our addition, gated so it
// falls back to them whenever the alignment is not trustworthy.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <opencv2/core.hpp>
#include <vector>

namespace headtrack {

struct PatchGeometry {
  int template_radius = 7;  // template: (2r+1)^2 pixels
  int search_px = 3;        // extra border of the frame's patch: the largest correction
  double blur_sigma = 0;    // Gaussian pre-filter of the image before sampling (0 = none)
  // Photometric model of align_template: gain and bias (false), or gain, bias and a linear
  // intensity ramp across the window (true), so a change of shading across the patch (a head
  // turning under lights fixed in the room) does not pull the alignment.
  bool illumination_ramp = false;
  int template_size() const { return 2 * template_radius + 1; }
  int patch_size() const { return 2 * (template_radius + search_px) + 1; }
};

// Samples one (patch_size x patch_size) 8-bit patch per point, centred on it with bilinear
// interpolation, into the rows of `out` (N x patch_size^2, CV_8U). Points too close to the border
// get an all-zero row (alignment rejects it: no texture).
void extract_patches(const cv::Mat& gray, const std::vector<cv::Point2f>& points,
                     const PatchGeometry& geometry, cv::Mat& out);

// One patch sampled through an affine warp: out[(y, x)] = gray(centre + A * (x - c, y - c)) with
// c the patch centre, bilinear, rounded to 8 bit. A maps template pixels to image pixels (the
// template's view of the surface to this frame's, Tracker::template_warp), so aligning the
// template inside it by a translation d places the point at centre + A * d. All zero near the
// border, as extract_patches.
void extract_warped_patch(const cv::Mat& gray, const Eigen::Vector2d& centre, const Eigen::Matrix2d& A,
                          const PatchGeometry& geometry, uint8_t* out);

// Normalises v in place to zero mean, unit RMS; false when it is flat (under half a grey level
// of contrast).
bool normalise(std::vector<float>& v);

// The centre template (template_size^2 bytes) of a patch row.
std::vector<float> template_of(const uint8_t* patch_row, const PatchGeometry& geometry);

struct PatchAlignment {
  enum class Failure { none, flat, ill_posed, diverged, no_convergence, low_correlation };
  bool ok = false;
  Failure failure = Failure::flat;
  Eigen::Vector2d offset = Eigen::Vector2d::Zero();  // template centre in the patch, minus patch centre (px)
  double zncc = 0;  // zero-mean normalised cross-correlation at the solution
  double sigma_px = 0;  // predicted standard deviation of the offset (largest axis), from the residual
};

// Aligns `templ` inside `patch` (both from extract_patches' layout), starting at the centre,
// with both windows normalised to zero mean (and zero ramp, geometry.illumination_ramp) and unit
// variance.
// Fails (ok = false) on flat templates, divergence, a correction beyond search_px - 0.5, a
// correlation below min_zncc or a predicted uncertainty above max_sigma_px.
PatchAlignment align_template(const float* templ, const uint8_t* patch, const PatchGeometry& geometry,
                              double min_zncc, double max_sigma_px);

}  // namespace headtrack
