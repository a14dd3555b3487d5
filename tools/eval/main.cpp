// headtrack-eval: compares a pose CSV with ground truth (docs/evaluation.md).
#include <CLI/CLI.hpp>
#include <cstdio>
#include <fstream>
#include <iostream>

#include "tools/eval/inputs.hpp"
#include "tools/eval/metrics.hpp"
#include "tools/eval/plot.hpp"
#include "tools/eval/report.hpp"

namespace {

constexpr int kExitBadInput = 1;
constexpr int kExitUsage = 2;

int fail(const std::string& message) {
  std::cerr << "headtrack-eval: error: " << message << "\n";
  return kExitBadInput;
}

}  // namespace

int main(int argc, char** argv) {
  using namespace headtrack::eval;
  CLI::App app{
      "Compare estimated head motion (pose CSV) with ground truth: brain-cloud RMSE "
      "(Kyme et al. 2018, eq. 1), per-DoF errors, jitter, tracked fraction."};
  EvalCommand cmd;
  std::string gt_format = "auto", points_frame = "head", cloud_center, plot_path, frames_csv, title;
  bool json = false;
  double max_gap_ms = 100.0;
  app.add_option("--dataset", cmd.dataset,
                 "dataset folder (frame sets, rig, ground truth, head model)");
  app.add_option("--poses", cmd.poses, "pose CSV written by the tracker")->required();
  app.add_option(
      "--groundtruth", cmd.groundtruth,
      "ground-truth CSV (head_groundtruth or EuRoC body layout); overrides the dataset's");
  app.add_option("--groundtruth-format", gt_format, "auto, head, euroc-body or tum-body")
      ->check(CLI::IsMember({"auto", "head", "euroc-body", "tum-body"}));
  app.add_option("--brain-points", cmd.brain_points,
                 "brain point cloud CSV (#x [m],y [m],z [m]); overrides the dataset's");
  app.add_option("--points-frame", points_frame, "frame of --brain-points: head or rig")
      ->check(CLI::IsMember({"head", "rig"}));
  app.add_option("--cloud-center", cloud_center,
                 "x,y,z (m, rig frame at the reference): use the default cloud centred here");
  app.add_option("--jitter-window", cmd.options.jitter_window_s,
                 "moving-average window (s) removed before the jitter SD; 0 = plain SD")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--max-gt-gap-ms", max_gap_ms, "no GT interpolation across longer gaps (ms)")
      ->check(CLI::PositiveNumber);
  app.add_option("--plot", plot_path, "write the figure (PNG)");
  app.add_option("--plot-title", title, "first line of the figure's header");
  app.add_option("--frames-csv", frames_csv, "write per-frame errors (CSV)");
  app.add_flag("--json", json, "print one JSON object instead of the summary");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int rc = app.exit(e);
    return rc == 0 ? 0 : kExitUsage;
  }

  cmd.groundtruth_format = gt_format == "head"         ? GroundTruthFormat::head
                           : gt_format == "euroc-body" ? GroundTruthFormat::euroc_body
                           : gt_format == "tum-body"   ? GroundTruthFormat::tum_body
                                                       : GroundTruthFormat::automatic;
  cmd.brain_points_frame = points_frame == "rig" ? CloudFrame::rig_at_reference : CloudFrame::head;
  cmd.options.max_gt_gap_ns = static_cast<int64_t>(max_gap_ms * 1e6);
  if (!cloud_center.empty()) {
    auto c = parse_vector3(cloud_center);
    if (!c) return fail("--cloud-center " + c.error().message);
    cmd.cloud_center_rig = *c;
  }

  auto prepared = prepare_eval(cmd);
  if (!prepared) return fail(prepared.error().message);
  auto report =
      evaluate(prepared->groundtruth, prepared->poses, prepared->cloud, prepared->options);
  if (!report)
    return fail(prepared->inputs.poses + " vs " + prepared->inputs.groundtruth + ": " +
                report.error().message);

  if (!plot_path.empty()) {
    PlotOptions po;
    po.title = title.empty() ? "headtrack-eval: " + cmd.poses.filename().string() : title;
    if (auto ok = render_plot(*report, plot_path, po); !ok) return fail(ok.error().message);
  }
  if (!frames_csv.empty()) {
    std::ofstream out(frames_csv);
    out << format_frames_csv(*report);
    if (!out) return fail("frames CSV '" + frames_csv + "': write failed");
  }
  if (json)
    std::cout << report_to_json(*report, prepared->inputs).dump(2) << "\n";
  else
    std::cout << format_report(*report, prepared->inputs);
  return 0;
}
