// Guided stereo for keypoints the descriptor matching left unmatched (faint texture).
//
// Why: SIFT descriptors of the same patch of bare skin, seen by two cameras 30-40 deg apart
// under sensor noise, rarely pass the ratio test. On the mri2 forehead 49 landmarks triangulate
// at the reference from ~2200 keypoints per view, against 316 from the same images without
// noise, so the map that defines the head frame starts thin and grows from sets that each add
// their pose error. The texture is there: the template alignment of patch_refine.hpp locates
// these patches over time to a fraction of a pixel.
//
// How: each unmatched keypoint of one view is looked for in the other view of every overlapping
// pair (Kyme 2018 §2.1.4 restricts matches to the epipolar line; here the line is searched
// instead of its detections). Its triangulated neighbours in this frame bound the depth and
// give the local surface plane, so only a short epipolar segment is correlated (ZNCC of the
// keypoint's template warped by that plane, as Tracker::template_warp warps over time); a
// unique peak is placed to sub-pixel by align_template and triangulated with the usual checks.
// The found position becomes a keypoint of the partner view carrying the source keypoint's
// descriptor and patch, so the tracks, the map's templates and the database need no second path.
// Seed-and-grow matching in the manner of quasi-dense stereo (Lhuillier & Quan, PAMI 2005).
#pragma once

#include <cstdint>
#include <functional>
#include <utility>
#include <vector>

#include "pipeline/core/camera.hpp"
#include "pipeline/engine/config.hpp"
#include "pipeline/engine/cross_view.hpp"
#include "pipeline/engine/features.hpp"
#include "pipeline/engine/patch_refine.hpp"
#include "pipeline/estimation/pinhole.hpp"
#include "pipeline/estimation/triangulation.hpp"

namespace headtrack {

struct GuidedStereoStats {
  int searched = 0;     // unmatched keypoints with enough neighbours to bound a search
  int no_peak = 0;      // no unique correlation peak inside the segment
  int not_aligned = 0;  // the peak did not align (patch_refine gates) or triangulate
  int added = 0;        // tracks found
  bool kept = true;     // false: fewer than cross_view.guided_min_gain per matched track, taken back
};

class GuidedStereo {
 public:
  GuidedStereo(const Rig& rig, const CrossViewConfig& config, std::vector<std::pair<int, int>> pairs);

  // Appends tracks for unmatched keypoints of `features` (which need patches and images: pose.
  // patch_refinement and pose.template_tracking); each adds one keypoint to the partner view's
  // features. Does nothing when cross_view.guided is "off" or the features lack patches or
  // images; the caller decides which sets it runs for. The tracks found are taken back unless
  // they are at least cross_view.guided_min_gain times those matched, both counted where
  // `counts` holds (all when empty).
  GuidedStereoStats densify(std::vector<FrameFeatures>& features, std::vector<Track>& tracks,
                            const PatchGeometry& geometry,
                            const std::function<bool(const Eigen::Vector3d&)>& counts = {}) const;
  // Whether cross_view.guided asks for it at all (densify may still find nothing to do).
  bool enabled() const { return config_.guided != "off"; }

 private:
  struct Anchor {
    Eigen::Vector2d px;  // ideal pixel in the source view
    Eigen::Vector3d X_rig;
    double depth;  // along the source camera's axis (m)
  };
  // Searches the unused keypoints [0, source_count) of view a in view b: phase 0 every
  // kSampleEvery-th of them, phase 1 the others.
  void search_direction(int a, int b, size_t source_count, int phase, const std::vector<Anchor>& anchors, std::vector<FrameFeatures>& features,
                        std::vector<std::vector<uint8_t>>& used, std::vector<Track>& tracks,
                        const PatchGeometry& geometry, GuidedStereoStats& stats) const;

  std::vector<CameraModel> models_;  // distortion: the images are searched in raw pixels
  CrossViewConfig config_;
  std::vector<std::pair<int, int>> pairs_;
  std::vector<estimation::PinholeCamera> cameras_;
  estimation::TriangulationOptions tri_options_;
};

}  // namespace headtrack
