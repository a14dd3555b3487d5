// Cross-view matching and triangulation (Kyme 2018 §2.1.3–2.1.4, Kyme 2020 §2.A): ratio test,
// mutual check, multiple-match filter and epipolar constraint per overlapping camera pair; pairwise
// matches are joined into tracks and triangulated from every view that sees them.
#pragma once

#include <Eigen/Core>
#include <array>
#include <vector>

#include "pipeline/core/camera.hpp"
#include "pipeline/engine/config.hpp"
#include "pipeline/engine/features.hpp"
#include "pipeline/estimation/epipolar.hpp"
#include "pipeline/estimation/pinhole.hpp"
#include "pipeline/estimation/triangulation.hpp"

namespace headtrack {

// A feature seen in several views and triangulated in the rig frame at the current time.
struct Track {
  static constexpr int kMaxViews = 8;
  int num_views = 0;
  std::array<int, kMaxViews> camera{};
  std::array<int, kMaxViews> feature{};  // index into that camera's FrameFeatures
  Eigen::Vector3d X_rig = Eigen::Vector3d::Zero();
  double max_reprojection_px = 0;
};

struct CrossViewStats {
  int pair_matches = 0;      // accepted pairwise matches over all pairs
  int tracks_built = 0;
  int tracks_inconsistent = 0;  // two features of one camera in a track
  int triangulation_failed = 0;
};

class CrossViewMatcher {
 public:
  CrossViewMatcher(const Rig& rig, const CrossViewConfig& config);

  // Matches every overlapping pair and returns the triangulated tracks.
  void match(const std::vector<FrameFeatures>& features, std::vector<Track>& tracks,
             CrossViewStats& stats) const;

  const std::vector<std::pair<int, int>>& pairs() const { return pairs_; }
  const std::vector<estimation::PinholeCamera>& cameras() const { return cameras_; }

 private:
  void match_pair(size_t pair, const FrameFeatures& a, const FrameFeatures& b,
                  std::vector<std::pair<int, int>>& out) const;

  CrossViewConfig config_;
  std::vector<estimation::PinholeCamera> cameras_;
  std::vector<std::pair<int, int>> pairs_;
  std::vector<estimation::EpipolarFilter> filters_;
  std::vector<estimation::EpipolarIndex> indices_;  // per pair, its epipole found once; points per frame set
  estimation::TriangulationOptions tri_options_;
};

}  // namespace headtrack
