#include "pipeline/engine/map_refiner.hpp"

#include <algorithm>
#include <unordered_map>
#include <unordered_set>

namespace headtrack {

void MapRefiner::begin_set(int64_t frame, const Eigen::Isometry3d& M, bool reference) {
  if (!options_.enabled) return;
  if (reference) clear();  // a new reference pose begins a new map
  sets_.push_back({frame, M, reference, {}});
  size_t others = static_cast<size_t>(std::count_if(sets_.begin(), sets_.end(), [](const Set& s) { return !s.reference; }));
  while (others > static_cast<size_t>(std::max(options_.kept_sets, options_.window))) {
    const auto oldest = std::find_if(sets_.begin(), sets_.end(), [](const Set& s) { return !s.reference; });
    sets_.erase(oldest);
    --others;
  }
  // Landmarks added by sets no longer kept are out of any window for good.
  const auto oldest = std::find_if(sets_.begin(), sets_.end(), [](const Set& s) { return !s.reference; });
  if (oldest != sets_.end())
    std::erase_if(added_in_, [&](const auto& entry) { return entry.second < oldest->frame; });
}

void MapRefiner::added(int64_t landmark_id) {
  if (options_.enabled && !sets_.empty() && !sets_.back().reference) added_in_[landmark_id] = sets_.back().frame;
}

void MapRefiner::observe(int64_t landmark_id, int camera, const Eigen::Vector2d& ideal_px, double weight) {
  if (!options_.enabled || sets_.empty() || !ideal_px.allFinite() || !(weight > 0)) return;
  if (sets_.back().reference) reference_ids_.insert(landmark_id);
  sets_.back().observations.push_back({landmark_id, ideal_px, static_cast<float>(weight), camera});
}

MapRefinement MapRefiner::refine(const std::vector<estimation::PinholeCamera>& cameras, LandmarkDatabase& db) {
  MapRefinement out;
  if (!options_.enabled || sets_.size() < 2 || sets_.back().reference) return out;
  // The window: the newest non-reference sets, from frame window_start on.
  std::vector<std::uint8_t> in_window(sets_.size(), 0);
  int free_sets = 0;
  int64_t window_start = sets_.back().frame;
  for (size_t s = sets_.size(); s-- > 0 && free_sets < options_.window;)
    if (!sets_[s].reference) {
      in_window[s] = 1;
      ++free_sets;
      window_start = sets_[s].frame;
    }
  // Its landmarks, still in the map.
  std::vector<int64_t> ids;
  std::unordered_set<int64_t> seen;
  for (size_t s = 0; s < sets_.size(); ++s)
    if (in_window[s])
      for (const Observation& o : sets_[s].observations)
        if (seen.insert(o.landmark_id).second) ids.push_back(o.landmark_id);
  std::vector<int> indices;
  db.remap(ids, indices);
  estimation::BundleProblem problem;
  std::unordered_map<int64_t, int> point_of;
  std::vector<int> point_landmark;
  for (size_t k = 0; k < ids.size(); ++k) {
    if (indices[k] < 0) continue;  // removed since
    point_of.emplace(ids[k], static_cast<int>(problem.points.size()));
    problem.points.push_back(db[size_t(indices[k])].X_ref);
    // Added by a set in the window (a landmark from a loaded map never was).
    const auto added = added_in_.find(ids[k]);
    const bool young = added != added_in_.end() && added->second >= window_start;
    const bool held = (options_.hold_reference && reference_ids_.count(ids[k])) || (options_.young_only && !young);
    problem.fixed_points.push_back(held ? 1 : 0);
    point_landmark.push_back(indices[k]);
  }
  if (problem.points.empty()) return out;
  // Every kept set that saw one of them; those out of the window hold still.
  std::vector<int> pose_set;
  for (size_t s = 0; s < sets_.size(); ++s) {
    const int pose = static_cast<int>(problem.poses.size());
    bool used = false;
    for (const Observation& o : sets_[s].observations) {
      const auto it = point_of.find(o.landmark_id);
      if (it == point_of.end()) continue;
      problem.observations.push_back({pose, it->second, o.camera, o.ideal_px, double(o.weight)});
      used = true;
    }
    if (!used) continue;
    problem.poses.push_back(sets_[s].M);
    problem.fixed.push_back(in_window[s] ? 0 : 1);
    pose_set.push_back(static_cast<int>(s));
  }
  // Without a reference set and held landmarks (a loaded map with young_only off), the oldest
  // kept set holds the gauge.
  const auto any = [](const std::vector<std::uint8_t>& v) { return std::any_of(v.begin(), v.end(), [](std::uint8_t f) { return f != 0; }); };
  if (!any(problem.fixed) && !any(problem.fixed_points)) problem.fixed[0] = 1;

  estimation::BundleOptions bo;
  bo.max_iterations = options_.iterations;
  bo.sigma_px = options_.sigma_px;
  const estimation::BundleSummary summary = estimation::bundle_adjust(cameras, problem, bo);
  if (!summary.ok) return out;
  for (size_t j = 0; j < problem.points.size(); ++j)
    if (!problem.fixed_points[j]) db[size_t(point_landmark[j])].X_ref = problem.points[j];
  for (size_t p = 0; p < problem.poses.size(); ++p)
    if (!problem.fixed[p]) sets_[size_t(pose_set[p])].M = problem.poses[p];
  out.ran = true;
  out.sets = static_cast<int>(problem.poses.size());
  out.free_sets = static_cast<int>(std::count(problem.fixed.begin(), problem.fixed.end(), std::uint8_t{0}));
  out.landmarks = static_cast<int>(problem.points.size());
  out.observations = static_cast<int>(problem.observations.size());
  out.initial_rms_px = summary.initial_rms_px;
  out.final_rms_px = summary.final_rms_px;
  out.M_newest = sets_.back().M;
  return out;
}

}  // namespace headtrack
