// Matching of poses to ground truth, re-referencing and the accuracy statistics of metrics.hpp.
#include "tools/eval/metrics.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <numeric>

#include "pipeline/core/rigid.hpp"

namespace headtrack::eval {
namespace {

double wrap_deg(double x) { return x - 360.0 * std::round(x / 360.0); }

Stats make_stats(std::vector<double> v) {
  Stats s;
  if (v.empty()) return s;
  const double n = static_cast<double>(v.size());
  const double mean = std::accumulate(v.begin(), v.end(), 0.0) / n;
  double ss = 0, sq = 0;
  for (double x : v) {
    ss += (x - mean) * (x - mean);
    sq += x * x;
  }
  s.mean = mean;
  // Sample SD (n - 1), as for the paper's "mean ± SD"; a single frame has no spread.
  s.sd = v.size() > 1 ? std::sqrt(ss / (n - 1)) : 0.0;
  s.rms = std::sqrt(sq / n);
  std::sort(v.begin(), v.end());
  // Linear interpolation between order statistics (the common "type 7" percentile).
  const double pos = 0.95 * (n - 1);
  const auto lo = static_cast<size_t>(std::floor(pos));
  const size_t hi = std::min(lo + 1, v.size() - 1);
  s.p95 = v[lo] + (pos - static_cast<double>(lo)) * (v[hi] - v[lo]);
  s.max = v.back();
  return s;
}

Eigen::Isometry3d record_motion(const PoseRecord& r) {
  // Computed here rather than with PoseRecord::motion_m() so the metrics need only io's types.
  return make_isometry(r.q, r.t_mm / 1000.0);
}

FrameKind kind_of(PoseStatus s) {
  switch (s) {
    case PoseStatus::ok:
      return FrameKind::ok;
    case PoseStatus::suspect:
      return FrameKind::suspect;
    case PoseStatus::lost:
      return FrameKind::lost;
  }
  return FrameKind::lost;
}

// Geodesic angle via the quaternion: acos((tr R - 1) / 2) loses ~1e-6 deg near zero error.
double error_angle_deg(const Eigen::Matrix3d& R) {
  const Eigen::Quaterniond q(R);
  return 2.0 * std::atan2(q.vec().norm(), std::abs(q.w())) * 180.0 / std::numbers::pi;
}

bool tracked(FrameKind k) { return k == FrameKind::ok || k == FrameKind::suspect; }

std::string row_name(size_t index, const PoseRecord& r) {
  return "pose row " + std::to_string(index + 1) + " (frame " + std::to_string(r.frame) + ", t " +
         std::to_string(r.t_ns) + " ns)";
}

}  // namespace

const char* to_string(FrameKind k) {
  switch (k) {
    case FrameKind::ok:
      return "ok";
    case FrameKind::suspect:
      return "suspect";
    case FrameKind::lost:
      return "lost";
    case FrameKind::missing:
      return "missing";
  }
  return "?";
}

Dof6 motion_to_dof(const Eigen::Isometry3d& M) {
  Dof6 d;
  d.head<3>() = euler_xyz_deg(M.linear());
  d.tail<3>() = M.translation() * 1000.0;
  return d;
}

std::optional<Eigen::Isometry3d> groundtruth_at(const std::vector<PoseSample>& gt, int64_t t_ns,
                                                const EvalOptions& options) {
  if (gt.empty()) return std::nullopt;
  const auto it = std::lower_bound(gt.begin(), gt.end(), t_ns,
                                   [](const PoseSample& s, int64_t t) { return s.t_ns < t; });
  // Nearest sample within the exact-match tolerance wins (no interpolation noise at all).
  const PoseSample* nearest = nullptr;
  int64_t best = options.exact_match_ns;
  if (it != gt.end() && it->t_ns - t_ns <= best) {
    nearest = &*it;
    best = it->t_ns - t_ns;
  }
  if (it != gt.begin() && t_ns - std::prev(it)->t_ns <= best) nearest = &*std::prev(it);
  if (nearest) return nearest->T_rig_head;

  if (it == gt.begin() || it == gt.end()) return std::nullopt;  // no extrapolation
  const PoseSample& a = *std::prev(it);
  const PoseSample& b = *it;
  const int64_t gap = b.t_ns - a.t_ns;
  if (gap > options.max_gt_gap_ns) return std::nullopt;
  const double s = static_cast<double>(t_ns - a.t_ns) / static_cast<double>(gap);
  return interpolate(a.T_rig_head, b.T_rig_head, s);
}

// Residual r about its trend: d_i = r_i - m_i, m_i the mean of the n_i samples within +-w/2 of
// t_i. For white noise E[d_i^2] = sigma^2 (1 - 1/n_i), so dividing by sum(1 - 1/n_i) instead of
// the sample count makes the estimate unbiased (a 0.5 s window at 30 Hz would otherwise read
// ~3 % low).
std::optional<double> jitter_sd(const std::vector<int64_t>& t_ns, const std::vector<double>& r,
                                double window_s) {
  const size_t n = r.size();
  if (n < 2 || t_ns.size() != n) return std::nullopt;
  if (!(window_s > 0)) {
    const double mean = std::accumulate(r.begin(), r.end(), 0.0) / static_cast<double>(n);
    double ss = 0;
    for (double x : r) ss += (x - mean) * (x - mean);
    return std::sqrt(ss / static_cast<double>(n - 1));
  }
  const auto half_ns = static_cast<int64_t>(std::llround(window_s * 0.5e9));
  std::vector<double> prefix(n + 1, 0.0);
  for (size_t i = 0; i < n; ++i) prefix[i + 1] = prefix[i] + r[i];
  double ss = 0, dof = 0;
  size_t lo = 0, hi = 0;  // window [lo, hi): both only move forward as t_i increases
  for (size_t i = 0; i < n; ++i) {
    while (t_ns[i] - t_ns[lo] > half_ns) ++lo;
    while (hi < n && t_ns[hi] - t_ns[i] <= half_ns) ++hi;
    const double count = static_cast<double>(hi - lo);
    const double m = (prefix[hi] - prefix[lo]) / count;
    ss += (r[i] - m) * (r[i] - m);
    dof += 1.0 - 1.0 / count;
  }
  if (dof <= 0) return std::nullopt;  // every window holds one sample: no trend to remove
  return std::sqrt(ss / dof);
}

Result<EvalReport> evaluate(const std::vector<PoseSample>& gt, const std::vector<PoseRecord>& est,
                            const std::vector<Eigen::Vector3d>& cloud, const EvalOptions& options) {
  if (gt.empty()) return make_error("ground truth is empty");
  for (size_t i = 1; i < gt.size(); ++i)
    if (gt[i].t_ns <= gt[i - 1].t_ns)
      return make_error("ground truth sample " + std::to_string(i + 1) + " (t " +
                        std::to_string(gt[i].t_ns) + " ns) is not after the previous one");
  if (cloud.empty()) return make_error("brain point cloud is empty");
  for (const auto& p : cloud)
    if (!p.allFinite()) return make_error("brain point cloud has a non-finite point");
  for (size_t i = 0; i < est.size(); ++i) {
    if (i > 0 && est[i].t_ns <= est[i - 1].t_ns)
      return make_error(row_name(i, est[i]) + ": timestamp not after the previous row's");
    const PoseRecord& r = est[i];
    if (r.status != PoseStatus::lost &&
        (!r.q.coeffs().allFinite() || r.q.norm() < 1e-6 || !r.t_mm.allFinite()))
      return make_error(row_name(i, r) +
                        ": tracked pose has a non-finite or zero quaternion "
                        "or translation");
  }

  EvalReport rep;
  rep.jitter_window_s = options.jitter_window_s;
  rep.rows = static_cast<int>(est.size());

  // Overlap: at least one pose row within the GT's time span, else the files do not belong
  // together (wrong sequence, seconds vs nanoseconds, ...).
  if (!est.empty()) {
    const int64_t g0 = gt.front().t_ns - options.exact_match_ns;
    const int64_t g1 = gt.back().t_ns + options.exact_match_ns;
    const bool overlap = std::any_of(
        est.begin(), est.end(), [&](const PoseRecord& r) { return r.t_ns >= g0 && r.t_ns <= g1; });
    if (!overlap)
      return make_error("no overlap in time: poses span " + std::to_string(est.front().t_ns) +
                        ".." + std::to_string(est.back().t_ns) + " ns, ground truth spans " +
                        std::to_string(gt.front().t_ns) + ".." + std::to_string(gt.back().t_ns) +
                        " ns");
  }

  // One entry per pose row, plus one per frame absent from the file.
  std::vector<FrameEval>& frames = rep.frames_eval;
  std::vector<int> est_index;  // frames[k] -> index in est, -1 for missing frames
  for (size_t i = 0; i < est.size(); ++i) {
    FrameEval f;
    f.frame = est[i].frame;
    f.t_ns = est[i].t_ns;
    f.kind = kind_of(est[i].status);
    frames.push_back(f);
    est_index.push_back(static_cast<int>(i));
  }
  if (!options.expected_t_ns.empty()) {
    std::vector<int64_t> expected = options.expected_t_ns;
    std::sort(expected.begin(), expected.end());
    std::vector<bool> row_matched(est.size(), false);
    size_t j = 0;
    for (size_t k = 0; k < expected.size(); ++k) {
      const int64_t t = expected[k];
      while (j < est.size() && est[j].t_ns < t - options.frame_match_ns) ++j;
      if (j < est.size() && std::llabs(est[j].t_ns - t) <= options.frame_match_ns) {
        row_matched[j] = true;
        continue;
      }
      FrameEval f;
      f.frame = static_cast<int64_t>(k);  // the pose CSV's frame number is the frame-set index
      f.t_ns = t;
      frames.push_back(f);
      est_index.push_back(-1);
    }
    const auto unmatched = std::count(row_matched.begin(), row_matched.end(), false);
    if (unmatched > 0)
      rep.warnings.push_back(std::to_string(unmatched) +
                             " pose rows match no frame set of the dataset");
  } else {
    for (size_t i = 1; i < est.size(); ++i) {
      const int64_t gap = est[i].frame - est[i - 1].frame;
      // A gap far beyond the file's length is a numbering problem, not dropped frames.
      if (gap < 1 || gap > 1'000'000) {
        rep.warnings.push_back("frame numbers jump or do not increase (" + row_name(i, est[i]) +
                               "): missing frames not counted from them");
        break;
      }
      for (int64_t k = 1; k < gap; ++k) {
        FrameEval f;
        f.frame = est[i - 1].frame + k;
        // Time of a missing frame: interpolated between its neighbours, for plots only.
        const double s = static_cast<double>(k) / static_cast<double>(gap);
        f.t_ns = est[i - 1].t_ns +
                 static_cast<int64_t>(s * static_cast<double>(est[i].t_ns - est[i - 1].t_ns));
        frames.push_back(f);
        est_index.push_back(-1);
      }
    }
  }
  {
    std::vector<size_t> order(frames.size());
    std::iota(order.begin(), order.end(), 0);
    std::stable_sort(order.begin(), order.end(),
                     [&](size_t a, size_t b) { return frames[a].t_ns < frames[b].t_ns; });
    std::vector<FrameEval> f2;
    std::vector<int> e2;
    for (size_t k : order) {
      f2.push_back(frames[k]);
      e2.push_back(est_index[k]);
    }
    frames = std::move(f2);
    est_index = std::move(e2);
  }

  // Ground truth at every frame, and the reference: the first tracked frame with GT.
  std::vector<Eigen::Isometry3d> T_gt(frames.size(), Eigen::Isometry3d::Identity());
  std::optional<size_t> ref;
  std::optional<size_t> first_gt;
  for (size_t k = 0; k < frames.size(); ++k) {
    FrameEval& f = frames[k];
    switch (f.kind) {
      case FrameKind::ok:
        ++rep.ok;
        break;
      case FrameKind::suspect:
        ++rep.suspect;
        break;
      case FrameKind::lost:
        ++rep.lost;
        break;
      case FrameKind::missing:
        ++rep.missing;
        break;
    }
    if (const auto T = groundtruth_at(gt, f.t_ns, options)) {
      f.has_gt = true;
      T_gt[k] = *T;
      if (!first_gt) first_gt = k;
      if (!ref && tracked(f.kind)) ref = k;
    } else if (tracked(f.kind)) {
      ++rep.tracked_without_gt;
    }
  }
  rep.tracked = rep.ok + rep.suspect;
  rep.frames = static_cast<int>(frames.size());
  if (rep.frames > 0) {
    const double n = rep.frames;
    rep.tracked_fraction = rep.tracked / n;
    rep.suspect_fraction = rep.suspect / n;
    rep.lost_fraction = rep.lost / n;
    rep.missing_fraction = rep.missing / n;
  }
  if (rep.tracked_without_gt > 0)
    rep.warnings.push_back(std::to_string(rep.tracked_without_gt) +
                           " tracked frames have no ground truth (outside it or in a gap "
                           "> max_gt_gap): not evaluated");

  // Without a tracked reference, GT is still referenced (to its first frame with GT) for the
  // plot; with no frame at all, the first GT sample places the cloud.
  const std::optional<size_t> gt_ref = ref ? ref : first_gt;
  const Eigen::Isometry3d T_rig_head_ref = gt_ref ? T_gt[*gt_ref] : gt.front().T_rig_head;
  const Eigen::Isometry3d T_ref_inv = T_rig_head_ref.inverse();
  std::vector<Eigen::Vector3d> cloud_rig = cloud;
  if (options.cloud_frame == CloudFrame::head)
    for (auto& p : cloud_rig) p = T_rig_head_ref * p;
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  for (const auto& p : cloud_rig) centroid += p;
  centroid /= static_cast<double>(cloud_rig.size());
  rep.cloud_points = static_cast<int>(cloud_rig.size());
  rep.cloud_centroid_rig = centroid;

  Eigen::Isometry3d M_est_ref_inv = Eigen::Isometry3d::Identity();
  if (ref) {
    rep.reference_frame = frames[*ref].frame;
    rep.reference_t_ns = frames[*ref].t_ns;
    frames[*ref].reference = true;
    M_est_ref_inv = record_motion(est[static_cast<size_t>(est_index[*ref])]).inverse();
  }

  std::vector<double> rmse, rot_err, cen_err;
  std::vector<int64_t> t_eval;
  std::array<std::vector<double>, kDofs> residual;
  double worst_mm = 0;
  for (size_t k = 0; k < frames.size(); ++k) {
    FrameEval& f = frames[k];
    if (!f.has_gt) continue;
    const Eigen::Isometry3d M_gt = T_gt[k] * T_ref_inv;
    f.gt = motion_to_dof(M_gt);
    if (!ref || !tracked(f.kind)) continue;
    const Eigen::Isometry3d M_est =
        record_motion(est[static_cast<size_t>(est_index[k])]) * M_est_ref_inv;
    f.est = motion_to_dof(M_est);
    if (f.reference) continue;  // zero error by construction: it defines the reference

    // Eq. 1: RMS over the cloud of |P_j - P'_j|. The difference of the two motions applied to
    // each point is D p + d with D = R_est - R_gt, d = t_est - t_gt.
    const Eigen::Matrix3d D = M_est.linear() - M_gt.linear();
    const Eigen::Vector3d d = M_est.translation() - M_gt.translation();
    double ss = 0;
    for (const auto& p : cloud_rig) ss += (D * p + d).squaredNorm();
    f.rmse_mm = 1000.0 * std::sqrt(ss / static_cast<double>(cloud_rig.size()));
    f.rotation_error_deg = error_angle_deg(M_est.linear() * M_gt.linear().transpose());
    f.centroid_error_mm = 1000.0 * (D * centroid + d).norm();
    f.evaluated = true;

    rmse.push_back(f.rmse_mm);
    rot_err.push_back(f.rotation_error_deg);
    cen_err.push_back(f.centroid_error_mm);
    t_eval.push_back(f.t_ns);
    for (int i = 0; i < kDofs; ++i) {
      const double r = f.est[i] - f.gt[i];
      residual[static_cast<size_t>(i)].push_back(i < 3 ? wrap_deg(r) : r);
    }
    if (!rep.rmse_max_frame || f.rmse_mm > worst_mm) {
      rep.rmse_max_frame = f.frame;
      worst_mm = f.rmse_mm;
    }
  }
  rep.evaluated = static_cast<int>(rmse.size());

  if (!rmse.empty()) {
    double sq = 0;
    for (double x : rmse) sq += x * x;
    rep.rmse_global_mm = std::sqrt(sq / static_cast<double>(rmse.size()));
  }
  rep.rmse_mm = make_stats(rmse);
  rep.rotation_error_deg = make_stats(rot_err);
  rep.centroid_error_mm = make_stats(cen_err);
  for (size_t i = 0; i < kDofs; ++i) {
    const auto& r = residual[i];
    if (r.empty()) continue;
    DofStats& s = rep.per_dof[i];
    double sa = 0, sq = 0, mx = 0, sm = 0;
    for (double x : r) {
      sa += std::abs(x);
      sq += x * x;
      sm += x;
      mx = std::max(mx, std::abs(x));
    }
    const double n = static_cast<double>(r.size());
    s.mean_abs = sa / n;
    s.rms = std::sqrt(sq / n);
    s.max_abs = mx;
    s.mean = sm / n;
    s.jitter = jitter_sd(t_eval, r, options.jitter_window_s);
  }
  return rep;
}

}  // namespace headtrack::eval
