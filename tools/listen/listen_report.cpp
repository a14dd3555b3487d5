#include "tools/listen/listen_report.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cinttypes>
#include <cstdio>

#include "pipeline/core/pose_flags.hpp"

namespace headtrack::listen {

namespace {
constexpr size_t kMaxLatencySamples = 8'000'000;
const char* frame_name(PoseFrame f) { return f == PoseFrame::scanner ? "scanner" : "tracker"; }
}  // namespace

int64_t latency_ns(const ReceivedPose& r) {
  return r.has_publish_time ? r.pose.latency_ns()
                            : r.t_received_realtime_ns - r.pose.t_mid_exposure_realtime_ns;
}

std::string format_text(const ReceivedPose& r) {
  const PublishedPose& p = r.pose;
  char buf[384];
  std::snprintf(buf, sizeof buf,
                "seq %" PRIu64 " frame %" PRId64 " %-7s t=(%9.4f %9.4f %9.4f) mm "
                "q=(%.6f %.6f %.6f %.6f) lat %.2f ms lm %d in %d rms %.2f px %s",
                p.sequence, p.frame_set, to_string(p.status), p.t_mm.x(), p.t_mm.y(), p.t_mm.z(),
                p.q.w(), p.q.x(), p.q.y(), p.q.z(), static_cast<double>(latency_ns(r)) * 1e-6,
                p.landmarks, p.inliers, static_cast<double>(p.rms_px), frame_name(p.frame));
  std::string s = buf;
  if (p.flags != 0) s += " [" + describe_flags(p.flags) + "]";
  return s;
}

std::string format_json(const ReceivedPose& r) {
  const PublishedPose& p = r.pose;
  nlohmann::json j;
  if (r.has_sequence) j["sequence"] = p.sequence;
  j["frame_set"] = p.frame_set;
  j["t_mid_exposure_realtime_ns"] = p.t_mid_exposure_realtime_ns;
  j["t_mid_exposure_monotonic_ns"] = p.t_mid_exposure_monotonic_ns;
  if (r.has_publish_time) {
    j["t_publish_realtime_ns"] = p.t_publish_realtime_ns;
    j["t_publish_monotonic_ns"] = p.t_publish_monotonic_ns;
  }
  j["latency_ns"] = latency_ns(r);
  j["t_received_realtime_ns"] = r.t_received_realtime_ns;
  j["status"] = to_string(p.status);
  j["flags"] = p.flags;
  j["flags_text"] = describe_flags(p.flags);
  j["reference_id"] = p.reference_id;
  j["frame"] = frame_name(p.frame);
  j["landmarks"] = p.landmarks;
  j["inliers"] = p.inliers;
  j["rms_px"] = p.rms_px;
  j["covariance_diag"] = p.covariance_diag;
  j["q"] = {p.q.w(), p.q.x(), p.q.y(), p.q.z()};
  j["t_mm"] = {p.t_mm.x(), p.t_mm.y(), p.t_mm.z()};
  return j.dump();
}

void ListenStats::add(const ReceivedPose& r) {
  if (poses_ == 0) first_rx_ns_ = r.t_received_monotonic_ns;
  last_rx_ns_ = r.t_received_monotonic_ns;
  ++poses_;
  if (r.pose.status == PoseStatus::lost) ++lost_;
  if (r.pose.status == PoseStatus::suspect) ++suspect_;
  if (r.has_sequence) {
    const uint64_t s = r.pose.sequence;
    if (last_sequence_ && s <= *last_sequence_) {
      ++out_of_order_;  // duplicate or reordered: not a gap, and not a new high-water mark
    } else {
      if (last_sequence_) gaps_ += s - *last_sequence_ - 1;
      last_sequence_ = s;
    }
  }
  // Lost heartbeats (frame_set -1) carry no exposure, so no latency.
  if (latencies_ns_.size() < kMaxLatencySamples && r.pose.frame_set >= 0)
    latencies_ns_.push_back(latency_ns(r));
}

double ListenStats::rate_hz() const {
  if (poses_ < 2 || last_rx_ns_ <= first_rx_ns_) return 0;
  return static_cast<double>(poses_ - 1) * 1e9 / static_cast<double>(last_rx_ns_ - first_rx_ns_);
}

std::optional<double> ListenStats::latency_percentile_ms(double p) const {
  if (latencies_ns_.empty()) return std::nullopt;
  std::vector<int64_t> v = latencies_ns_;
  // Nearest-rank percentile.
  const double rank = std::clamp(p, 0.0, 100.0) / 100.0 * static_cast<double>(v.size() - 1);
  const auto k = static_cast<size_t>(rank + 0.5);
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
  return static_cast<double>(v[k]) * 1e-6;
}

std::string ListenStats::summary(const SourceCounters& c) const {
  char buf[512];
  const auto p50 = latency_percentile_ms(50), p99 = latency_percentile_ms(99);
  std::snprintf(buf, sizeof buf,
                "poses %" PRIu64 "\nrate_hz %.2f\nlatency_p50_ms %s\nlatency_p99_ms %s\n"
                "sequence_gaps %" PRIu64 "\nout_of_order %" PRIu64 "\nlost %" PRIu64
                "\nsuspect %" PRIu64 "\nevents %" PRIu64 "\nbad_input %" PRIu64 "\noverruns %" PRIu64 "\n",
                poses_, rate_hz(), p50 ? std::to_string(*p50).c_str() : "n/a",
                p99 ? std::to_string(*p99).c_str() : "n/a", gaps_, out_of_order_, lost_, suspect_,
                c.events, c.bad_input, c.overruns);
  std::string s = buf;
  if (!c.last_problem.empty()) s += "last_problem " + c.last_problem + "\n";
  return s;
}

}  // namespace headtrack::listen
