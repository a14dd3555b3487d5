// run_offline: image loading on a prefetch thread, detection in parallel per camera, tracking.
#include "tools/process/offline_runner.hpp"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <future>
#include <opencv2/core.hpp>
#include <sstream>

namespace headtrack {
namespace {

using Clock = std::chrono::steady_clock;

StageSummary summarise(std::vector<double> v) {
  StageSummary s;
  if (v.empty()) return s;
  double sum = 0;
  for (double x : v) sum += x;
  s.mean_ms = sum / double(v.size());
  std::sort(v.begin(), v.end());
  s.median_ms = v[v.size() / 2];
  s.p95_ms = v[std::min(v.size() - 1, static_cast<size_t>(0.95 * double(v.size())))];
  return s;
}

struct LoadedSet {
  std::vector<cv::Mat> images;
  std::string error;
  double load_ms = 0;
};

LoadedSet load_set(const Dataset& d, const FrameSet& fs) {
  LoadedSet out;
  const auto t0 = Clock::now();
  out.images.resize(d.cams.size());
  for (size_t c = 0; c < d.cams.size(); ++c) {
    const int idx = fs.image[c];
    if (idx < 0) continue;  // dropped frame: no image from this camera
    const auto& cam = d.cams[c];
    auto img = load_image(cam.images[size_t(idx)].path, cam.model.width, cam.model.height);
    if (!img) {
      // A corrupt image is reported and that camera's view is treated as dropped; the frame set
      // is still processed with the other views.
      out.error += (out.error.empty() ? "" : "; ") + img.error().message;
      continue;
    }
    out.images[c] = std::move(*img);
  }
  out.load_ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
  return out;
}

}  // namespace

Result<std::vector<FaceLandmark>> face_landmarks_for(const Dataset& dataset,
                                                    const EngineConfig& config) {
  std::vector<FaceLandmark> out;
  if (!config.masks.face_landmarks.empty()) {
    auto pts = load_named_points_csv(config.masks.face_landmarks);
    if (!pts) return pts.error();
    for (const auto& p : *pts) out.push_back({p.name, p.p_head});
    return out;
  }
  if (dataset.face_landmarks_head.empty() || dataset.groundtruth.empty()) return out;
  const Eigen::Isometry3d T_rig_head = dataset.groundtruth.front().T_rig_head;
  for (const auto& p : dataset.face_landmarks_head) out.push_back({p.name, T_rig_head * p.p_head});
  return out;
}

Result<OfflineSummary> run_offline(const Dataset& dataset, const EngineConfig& config,
                                   const OfflineOptions& options) {
  Tracker tracker(dataset.rig(), config);
  if (config.masks.facial) {
    auto face = face_landmarks_for(dataset, config);
    if (!face) return face.error();
    tracker.set_face_landmarks(std::move(*face));
  }
  if (!options.db_in.empty()) {
    if (auto r = tracker.load_database(options.db_in); !r) return r.error();
  }
  std::optional<PoseCsvWriter> writer;
  if (!options.poses_out.empty()) {
    auto w = PoseCsvWriter::open(options.poses_out);
    if (!w) return w.error();
    writer.emplace(std::move(*w));
  }

  OfflineSummary s;
  const size_t first = static_cast<size_t>(std::max<int64_t>(0, options.start_frame));
  size_t last = dataset.frame_sets.size();
  if (options.max_frames >= 0) last = std::min(last, first + static_cast<size_t>(options.max_frames));
  if (first >= last) return make_error("no frame sets to process (dataset has " +
                                       std::to_string(dataset.frame_sets.size()) + ")");
  const size_t total = last - first;
  std::vector<double> t_load, t_detect, t_cross, t_db, t_pose, t_map, t_total;
  double sum_lm = 0, sum_in = 0, sum_rms = 0, sum_feat = 0;

  const auto wall0 = Clock::now();
  // Prefetch the next frame set's images while this one is tracked.
  std::future<LoadedSet> next =
      std::async(std::launch::async, load_set, std::cref(dataset), std::cref(dataset.frame_sets[first]));
  for (size_t i = first; i < last; ++i) {
    LoadedSet cur = next.get();
    if (i + 1 < last)
      next = std::async(std::launch::async, load_set, std::cref(dataset),
                        std::cref(dataset.frame_sets[i + 1]));
    if (!cur.error.empty()) s.warnings.push_back(cur.error);
    const auto t0 = Clock::now();
    FrameResult r = tracker.process(static_cast<int64_t>(i), dataset.frame_sets[i].t_ns, cur.images);
    const double frame_ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
    if (writer) {
      if (auto w = writer->write(r.record); !w) return w.error();
    }
    ++s.frames;
    switch (r.record.status) {
      case PoseStatus::ok: ++s.ok; break;
      case PoseStatus::suspect: ++s.suspect; break;
      case PoseStatus::lost: ++s.lost; break;
    }
    if (r.record.status != PoseStatus::lost) {
      sum_lm += r.record.landmarks;
      sum_in += r.record.inliers;
      sum_rms += r.record.rms_px;
    }
    sum_feat += r.features;
    if (r.template_only) ++s.template_only;
    t_load.push_back(cur.load_ms);
    t_detect.push_back(r.times.detect_ms);
    t_cross.push_back(r.times.cross_view_ms);
    t_db.push_back(r.times.db_match_ms);
    t_pose.push_back(r.times.pose_ms);
    t_map.push_back(r.times.map_ms);
    t_total.push_back(frame_ms);
    if (options.on_frame) options.on_frame(i - first, total, r);
    s.results.push_back(std::move(r));
  }
  s.wall_s = std::chrono::duration<double>(Clock::now() - wall0).count();
  if (writer) writer->flush();
  const double tracked = double(s.ok + s.suspect);
  if (tracked > 0) {
    s.mean_landmarks = sum_lm / tracked;
    s.mean_inliers = sum_in / tracked;
    s.mean_rms_px = sum_rms / tracked;
  }
  s.mean_features = sum_feat / double(s.frames);
  s.frames_per_s = double(s.frames) / std::max(1e-9, s.wall_s);
  s.final_database_size = tracker.database().alive_count();
  s.load = summarise(t_load);
  s.detect = summarise(t_detect);
  s.cross_view = summarise(t_cross);
  s.db_match = summarise(t_db);
  s.pose = summarise(t_pose);
  s.map = summarise(t_map);
  s.total = summarise(t_total);
  if (!options.db_out.empty()) {
    if (auto r = tracker.save_database(options.db_out); !r) return r.error();
  }
  return s;
}

std::string format_summary(const OfflineSummary& s) {
  std::ostringstream o;
  char buf[256];
  std::snprintf(buf, sizeof buf,
                "frames %zu: tracked %.1f %% (ok %zu, suspect %zu, lost %zu)\n", s.frames,
                100.0 * s.tracked_fraction(), s.ok, s.suspect, s.lost);
  o << buf;
  std::snprintf(buf, sizeof buf,
                "per tracked frame: %.1f landmarks matched, %.1f inliers, %.3f px RMS; %.0f features"
                " per frame set; database %zu landmarks\n",
                s.mean_landmarks, s.mean_inliers, s.mean_rms_px, s.mean_features,
                s.final_database_size);
  o << buf;
  std::snprintf(buf, sizeof buf, "speed: %.2f frame sets/s (%.1f s wall)\n", s.frames_per_s, s.wall_s);
  o << buf;
  if (s.template_only > 0) {
    std::snprintf(buf, sizeof buf, "template-only frame sets (no detection, detector.interval): %zu (%.1f %%)\n",
                  s.template_only, 100.0 * double(s.template_only) / double(std::max<size_t>(1, s.frames)));
    o << buf;
  }
  o << "stage times [ms] median / mean / p95:\n";
  const std::pair<const char*, const StageSummary*> rows[] = {
      {"load (prefetched)", &s.load}, {"detect", &s.detect}, {"cross-view", &s.cross_view},
      {"db match", &s.db_match}, {"pose", &s.pose}, {"map update", &s.map},
      {"frame total", &s.total}};
  for (const auto& [name, st] : rows) {
    std::snprintf(buf, sizeof buf, "  %-18s %8.2f %8.2f %8.2f\n", name, st->median_ms, st->mean_ms,
                  st->p95_ms);
    o << buf;
  }
  return o.str();
}

}  // namespace headtrack
