// Accuracy metrics of estimated head motion against ground truth (docs/evaluation.md): seed 000
// eq. 1 brain-cloud RMSE, per-DoF errors, jitter (table 4) and tracking counts.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "io/dataset.hpp"
#include "io/pose_csv.hpp"
#include "pipeline/core/result.hpp"

namespace headtrack::eval {

// Frame of the points handed to evaluate().
enum class CloudFrame {
  head,  // head frame (head_model/brain_points.csv): placed by the GT T_rig_head at the reference
  rig_at_reference,  // already in the rig frame at the reference frame (default cloud, EuRoC)
};

struct EvalOptions {
  CloudFrame cloud_frame = CloudFrame::head;
  // A GT sample this close to a pose's timestamp is used as is; otherwise GT is interpolated
  // (slerp + linear) between the samples around it (EuRoC stamps differ by 256 ns).
  int64_t exact_match_ns = 1000;
  // No interpolation across GT gaps longer than this: such frames count as "without GT".
  int64_t max_gt_gap_ns = 100'000'000;
  // Jitter: residuals minus their centred moving average over this window; 0 = plain SD.
  double jitter_window_s = 0.5;
  // Timestamps of every frame set of the sequence (Dataset::frame_sets), to count frames absent
  // from the pose file. Empty: gaps in the pose file's frame numbers are counted instead.
  std::vector<int64_t> expected_t_ns;
  // A pose row matches an expected frame set when their timestamps differ by at most this.
  int64_t frame_match_ns = 1'000'000;
};

// Degrees of freedom in report order: rotation about rig x, y, z (deg), translation x, y, z (mm).
inline constexpr int kDofs = 6;
inline constexpr const char* kDofNames[kDofs] = {"rx_deg", "ry_deg", "rz_deg",
                                                 "tx_mm",  "ty_mm",  "tz_mm"};
using Dof6 = Eigen::Matrix<double, 6, 1>;

// Motion -> (euler_xyz_deg(R), t in mm).
Dof6 motion_to_dof(const Eigen::Isometry3d& M);

enum class FrameKind { ok, suspect, lost, missing };
const char* to_string(FrameKind k);

struct FrameEval {
  int64_t frame = -1;  // pose-file frame number; for a missing frame, its frame-set index
  int64_t t_ns = 0;
  FrameKind kind = FrameKind::missing;
  bool has_gt = false;
  bool reference = false;   // the first tracked frame with GT; both sequences are relative to it
  bool evaluated = false;   // tracked, has GT, not the reference: counted in the error statistics
  Dof6 gt = Dof6::Zero();   // re-referenced GT motion (valid if has_gt and a reference exists)
  Dof6 est = Dof6::Zero();  // re-referenced estimate (valid if evaluated or reference)
  double rmse_mm = 0;       // eq. 1 (valid if evaluated)
  double rotation_error_deg = 0;  // angle of E = M_est * M_gt^-1 (valid if evaluated)
  double centroid_error_mm = 0;   // |M_est c - M_gt c| for the cloud centroid c
};

struct Stats {  // of one per-frame quantity over the evaluated frames
  std::optional<double> mean, sd, rms, p95, max;
};

struct DofStats {
  std::optional<double> mean_abs, rms, max_abs;
  std::optional<double> jitter;
  std::optional<double> mean;  // signed mean (bias)
};

struct EvalReport {
  // Counts. frames = rows + missing; tracked = ok + suspect.
  int frames = 0, rows = 0, missing = 0, ok = 0, suspect = 0, lost = 0, tracked = 0;
  int tracked_without_gt = 0;  // tracked rows outside the GT (excluded from the errors)
  int evaluated = 0;
  double tracked_fraction = 0, suspect_fraction = 0, lost_fraction = 0, missing_fraction = 0;

  std::optional<int64_t> reference_frame, reference_t_ns;
  int cloud_points = 0;
  Eigen::Vector3d cloud_centroid_rig = Eigen::Vector3d::Zero();  // at the reference

  // Eq. 1: global = sqrt(mean RMSE_i^2); mean/sd/p95/max over per-frame RMSE_i (mm).
  std::optional<double> rmse_global_mm;
  Stats rmse_mm;
  std::optional<int64_t> rmse_max_frame;
  std::array<DofStats, kDofs> per_dof;
  Stats rotation_error_deg;  // geodesic angle of the error motion
  Stats centroid_error_mm;   // error of the cloud centroid's displacement
  double jitter_window_s = 0;

  std::vector<FrameEval> frames_eval;  // every frame (pose rows and missing ones), by time
  std::vector<std::string> warnings;
};

// GT pose at t_ns (exact within options.exact_match_ns, else interpolated); nullopt outside the
// GT or across a gap. gt must be sorted by time.
std::optional<Eigen::Isometry3d> groundtruth_at(const std::vector<PoseSample>& gt, int64_t t_ns,
                                                const EvalOptions& options = {});

// Jitter of a residual series sampled at t_ns (seconds window, see EvalOptions). nullopt with
// fewer than two samples.
std::optional<double> jitter_sd(const std::vector<int64_t>& t_ns, const std::vector<double>& r,
                                double window_s);

// Compares est (the pose CSV rows) with gt (T_rig_head samples). `cloud` is in the frame given by
// options.cloud_frame. Errors: empty or unsorted GT, unsorted or duplicate pose timestamps, an
// empty cloud, no pose timestamp within the GT's time span.
Result<EvalReport> evaluate(const std::vector<PoseSample>& gt, const std::vector<PoseRecord>& est,
                            const std::vector<Eigen::Vector3d>& cloud,
                            const EvalOptions& options = {});

}  // namespace headtrack::eval
