// Formatting of evaluation reports as text, JSON and per-frame CSV.
#include "tools/eval/report.hpp"

#include <cstdio>
#include <sstream>

namespace headtrack::eval {
namespace {

nlohmann::json opt(const std::optional<double>& v) {
  return v ? nlohmann::json(*v) : nlohmann::json(nullptr);
}

nlohmann::json stats_json(const Stats& s) {
  return {{"mean", opt(s.mean)},
          {"sd", opt(s.sd)},
          {"rms", opt(s.rms)},
          {"p95", opt(s.p95)},
          {"max", opt(s.max)}};
}

std::string num(const std::optional<double>& v, const char* fmt = "%.3f") {
  if (!v) return "n/a";
  char buf[64];
  std::snprintf(buf, sizeof buf, fmt, *v);
  std::string s = buf;
  // "-0.000" for a value that rounds to zero reads like a sign error.
  if (s[0] == '-' && s.find_first_not_of("-0.") == std::string::npos) s.erase(0, 1);
  return s;
}

std::string pct(double fraction) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.1f %%", 100.0 * fraction);
  return buf;
}

std::string pad(std::string s, size_t width) {
  if (s.size() < width) s.insert(0, width - s.size(), ' ');
  return s;
}

}  // namespace

nlohmann::json report_to_json(const EvalReport& r, const ReportInputs& in) {
  nlohmann::json j;
  nlohmann::json inputs = nlohmann::json::object();
  if (!in.poses.empty()) inputs["poses"] = in.poses;
  if (!in.groundtruth.empty()) inputs["groundtruth"] = in.groundtruth;
  if (!in.groundtruth_format.empty()) inputs["groundtruth_format"] = in.groundtruth_format;
  if (!in.cloud_source.empty()) inputs["cloud_source"] = in.cloud_source;
  j["inputs"] = inputs;
  j["frames"] = {{"total", r.frames},
                 {"rows", r.rows},
                 {"missing", r.missing},
                 {"ok", r.ok},
                 {"suspect", r.suspect},
                 {"lost", r.lost},
                 {"tracked", r.tracked},
                 {"tracked_without_gt", r.tracked_without_gt},
                 {"evaluated", r.evaluated},
                 {"tracked_fraction", r.tracked_fraction},
                 {"suspect_fraction", r.suspect_fraction},
                 {"lost_fraction", r.lost_fraction},
                 {"missing_fraction", r.missing_fraction}};
  j["reference"] = {
      {"frame", r.reference_frame ? nlohmann::json(*r.reference_frame) : nlohmann::json(nullptr)},
      {"t_ns", r.reference_t_ns ? nlohmann::json(*r.reference_t_ns) : nlohmann::json(nullptr)}};
  j["cloud"] = {{"points", r.cloud_points},
                {"centroid_rig_m",
                 {r.cloud_centroid_rig.x(), r.cloud_centroid_rig.y(), r.cloud_centroid_rig.z()}}};
  nlohmann::json rmse = stats_json(r.rmse_mm);
  rmse["global"] = opt(r.rmse_global_mm);
  rmse["max_frame"] =
      r.rmse_max_frame ? nlohmann::json(*r.rmse_max_frame) : nlohmann::json(nullptr);
  j["rmse_mm"] = rmse;
  nlohmann::json dofs = nlohmann::json::object();
  for (int i = 0; i < kDofs; ++i) {
    const DofStats& s = r.per_dof[static_cast<size_t>(i)];
    dofs[kDofNames[i]] = {{"mean", opt(s.mean)},
                          {"mean_abs", opt(s.mean_abs)},
                          {"rms", opt(s.rms)},
                          {"max_abs", opt(s.max_abs)},
                          {"jitter", opt(s.jitter)}};
  }
  j["per_dof"] = dofs;
  j["jitter_window_s"] = r.jitter_window_s;
  j["error_motion"] = {{"rotation_deg", stats_json(r.rotation_error_deg)},
                       {"centroid_mm", stats_json(r.centroid_error_mm)}};
  j["warnings"] = r.warnings;
  return j;
}

std::string format_report(const EvalReport& r, const ReportInputs& in) {
  std::ostringstream o;
  if (!in.poses.empty()) o << "poses         " << in.poses << "\n";
  if (!in.groundtruth.empty()) {
    o << "ground truth  " << in.groundtruth;
    if (!in.groundtruth_format.empty()) o << " (" << in.groundtruth_format << ")";
    o << "\n";
  }
  o << "cloud         " << r.cloud_points << " points, centroid (" << num(r.cloud_centroid_rig.x())
    << ", " << num(r.cloud_centroid_rig.y()) << ", " << num(r.cloud_centroid_rig.z())
    << ") m in the rig frame at the reference";
  if (!in.cloud_source.empty()) o << "; " << in.cloud_source;
  o << "\n";
  o << "frames        " << r.frames << " (" << r.rows << " rows, " << r.missing
    << " missing from the pose file)\n";
  o << "tracked       " << r.tracked << " (" << pct(r.tracked_fraction) << "): ok " << r.ok
    << ", suspect " << r.suspect << " (" << pct(r.suspect_fraction) << "), lost " << r.lost << " ("
    << pct(r.lost_fraction) << ")\n";
  o << "reference     ";
  if (r.reference_frame)
    o << "frame " << *r.reference_frame << " (t " << *r.reference_t_ns
      << " ns), the first tracked frame with ground truth\n";
  else
    o << "none (no tracked frame with ground truth)\n";
  o << "evaluated     " << r.evaluated << " frames";
  if (r.tracked_without_gt > 0) o << " (" << r.tracked_without_gt << " tracked without GT)";
  o << "\n";
  o << "RMSE (eq. 1)  global " << num(r.rmse_global_mm) << " mm, mean ± SD " << num(r.rmse_mm.mean)
    << " ± " << num(r.rmse_mm.sd) << " mm, p95 " << num(r.rmse_mm.p95) << " mm, max "
    << num(r.rmse_mm.max) << " mm";
  if (r.rmse_max_frame) o << " (frame " << *r.rmse_max_frame << ")";
  o << "\n";
  o << "error motion  rotation mean " << num(r.rotation_error_deg.mean) << " / max "
    << num(r.rotation_error_deg.max) << " deg; brain centroid mean "
    << num(r.centroid_error_mm.mean) << " / max " << num(r.centroid_error_mm.max) << " mm\n";
  o << "per DoF (estimate - truth; jitter window " << num(r.jitter_window_s, "%.2f") << " s)\n";
  o << "  DoF     " << pad("mean", 10) << pad("mean|e|", 10) << pad("RMS", 10) << pad("max|e|", 10)
    << pad("jitter", 10) << "\n";
  for (int i = 0; i < kDofs; ++i) {
    const DofStats& s = r.per_dof[static_cast<size_t>(i)];
    std::string name = kDofNames[i];
    name.resize(8, ' ');
    o << "  " << name << pad(num(s.mean, "%.4f"), 10) << pad(num(s.mean_abs, "%.4f"), 10)
      << pad(num(s.rms, "%.4f"), 10) << pad(num(s.max_abs, "%.4f"), 10)
      << pad(num(s.jitter, "%.4f"), 10) << "\n";
  }
  for (const auto& w : r.warnings) o << "warning: " << w << "\n";
  return o.str();
}

std::string format_frames_csv(const EvalReport& r) {
  std::ostringstream o;
  o << "frame,timestamp_ns,status,has_gt,reference,evaluated,rmse_mm,rotation_error_deg,"
       "centroid_error_mm";
  for (const char* n : kDofNames) o << ",gt_" << n;
  for (const char* n : kDofNames) o << ",est_" << n;
  o << "\n";
  char buf[64];
  auto put = [&](double v) {
    std::snprintf(buf, sizeof buf, ",%.6g", v);
    o << buf;
  };
  for (const FrameEval& f : r.frames_eval) {
    o << f.frame << "," << f.t_ns << "," << to_string(f.kind) << "," << int{f.has_gt} << ","
      << int{f.reference} << "," << int{f.evaluated};
    if (f.evaluated) {
      put(f.rmse_mm);
      put(f.rotation_error_deg);
      put(f.centroid_error_mm);
    } else {
      o << ",,,";
    }
    for (int i = 0; i < kDofs; ++i) {
      if (f.has_gt)
        put(f.gt[i]);
      else
        o << ",";
    }
    const bool has_est = f.evaluated || f.reference;
    for (int i = 0; i < kDofs; ++i) {
      if (has_est)
        put(f.est[i]);
      else
        o << ",";
    }
    o << "\n";
  }
  return o.str();
}

}  // namespace headtrack::eval
