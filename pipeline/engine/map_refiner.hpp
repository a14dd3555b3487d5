// Map refinement by windowed bundle adjustment (estimation/bundle_adjustment.hpp): the tracker
// grows its map from every trusted frame set (Kyme 2018 fig. 1), each new landmark placed with
// the pose error of the set that added it. This keeps each map-updating set's pose and inlier
// observations (and the defining observations of the landmarks it added), and after each update
// refines the last `window` sets' poses together with the landmarks they added, on every kept
// observation of those landmarks; the reference set, its landmarks, the older kept sets and the
// older landmarks hold still (local mapping as in PTAM and ORB-SLAM, with the established map as
// the anchor). Experimental, off by default (database.bundle_adjustment; README for figures).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <deque>
#include <unordered_map>
#include <unordered_set>
#include <vector>

#include "pipeline/engine/landmark_db.hpp"
#include "pipeline/estimation/bundle_adjustment.hpp"
#include "pipeline/estimation/pinhole.hpp"

namespace headtrack {

struct MapRefinerOptions {
  bool enabled = true;  // database.bundle_adjustment (off there by default)
  int window = 20;      // sets whose poses are refined
  int kept_sets = 40;   // sets kept for their observations (the reference sets besides)
  int iterations = 3;
  double sigma_px = 0.5;  // the pixel noise of observation weight 1 (pose.detector_sigma_px)
  // The reference set's landmarks hold still: they define the head frame (their templates were
  // cut there), and only what later sets added moves.
  bool hold_reference = true;
  // Only landmarks added by the window's sets move; older ones hold still. A landmark is refined
  // while its placement error is young, and the established map anchors the window's poses, so a
  // deformation at the onset of a facial expression is not bent into the map.
  bool young_only = true;
};

struct MapRefinement {
  bool ran = false;
  int sets = 0, free_sets = 0, landmarks = 0, observations = 0;
  double initial_rms_px = 0, final_rms_px = 0;
  // The newest set's refined pose (valid when ran).
  Eigen::Isometry3d M_newest = Eigen::Isometry3d::Identity();
};

class MapRefiner {
 public:
  explicit MapRefiner(MapRefinerOptions options) : options_(options) {}

  bool enabled() const { return options_.enabled; }
  void clear() {
    sets_.clear();
    reference_ids_.clear();
    added_in_.clear();
  }
  // Starts the record of a map-updating set at head motion M; a reference set (the pose that
  // defines the map) is fixed for good.
  void begin_set(int64_t frame, const Eigen::Isometry3d& M, bool reference);
  // An observation of landmark `landmark_id` in the set begun last: ideal px and relative weight
  // (estimation::Correspondence::weight).
  void observe(int64_t landmark_id, int camera, const Eigen::Vector2d& ideal_px, double weight);
  // Landmark `landmark_id` was added by the set begun last (only such landmarks move, young_only).
  void added(int64_t landmark_id);
  // Bundle adjustment of the window (the rig's cameras); moves the landmarks' X_ref in `db` and
  // the kept poses.
  MapRefinement refine(const std::vector<estimation::PinholeCamera>& cameras, LandmarkDatabase& db);
  size_t kept_sets() const { return sets_.size(); }

 private:
  struct Observation {
    int64_t landmark_id;
    Eigen::Vector2d ideal_px;
    float weight;
    int camera;
  };
  struct Set {
    int64_t frame = 0;
    Eigen::Isometry3d M = Eigen::Isometry3d::Identity();
    bool reference = false;
    std::vector<Observation> observations;
  };
  MapRefinerOptions options_;
  std::deque<Set> sets_;  // oldest first
  std::unordered_set<int64_t> reference_ids_;  // landmarks the reference set defined
  std::unordered_map<int64_t, int64_t> added_in_;  // landmark -> frame of the kept set that added it
};

}  // namespace headtrack
