// Offline runner: feeds a dataset's frame sets through the Tracker as fast as possible and
// collects poses and per-stage statistics (headtrack-process, integration tests, benchmarks).
#pragma once

#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "io/dataset.hpp"
#include "io/pose_csv.hpp"
#include "pipeline/engine/config.hpp"
#include "pipeline/engine/tracker.hpp"

namespace headtrack {

struct OfflineOptions {
  std::filesystem::path poses_out;  // pose CSV; empty = do not write
  std::filesystem::path db_in, db_out;
  int64_t max_frames = -1;          // -1 = all
  int64_t start_frame = 0;
  // Called after each frame set: (index, total, result).
  std::function<void(size_t, size_t, const FrameResult&)> on_frame;
};

struct StageSummary {
  double mean_ms = 0, median_ms = 0, p95_ms = 0;
};

struct OfflineSummary {
  size_t frames = 0;
  size_t ok = 0, suspect = 0, lost = 0;
  size_t template_only = 0;  // frame sets tracked without keypoint detection (detector.interval)
  double mean_landmarks = 0, mean_inliers = 0, mean_rms_px = 0;
  double mean_features = 0;
  size_t final_database_size = 0;
  double wall_s = 0;
  double frames_per_s = 0;
  StageSummary load, detect, cross_view, db_match, pose, map, total;
  std::vector<FrameResult> results;
  std::vector<std::string> warnings;  // unreadable images (that view was treated as dropped)

  double tracked_fraction() const {
    return frames ? double(ok + suspect) / double(frames) : 0.0;
  }
};

// Face landmarks for the facial mask: the config's file, else the dataset's head model mapped
// into the rig frame with the first ground-truth pose (the simulated equivalent of a technician
// marking them in the first frame, Kyme 2018 §2.3.1.2).
Result<std::vector<FaceLandmark>> face_landmarks_for(const Dataset& dataset,
                                                    const EngineConfig& config);

Result<OfflineSummary> run_offline(const Dataset& dataset, const EngineConfig& config,
                                   const OfflineOptions& options);

std::string format_summary(const OfflineSummary& s);

}  // namespace headtrack
