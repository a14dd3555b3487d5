// Resolution of headtrack-eval's inputs: which ground truth, which cloud, which frames.
#include "tools/eval/inputs.hpp"

#include <cmath>
#include <cstdlib>
#include <fstream>

#include "io/dataset.hpp"
#include "io/pose_csv.hpp"
#include "tools/eval/brain_cloud.hpp"

namespace headtrack::eval {
namespace {

std::string in_quotes(const std::filesystem::path& p) {
  // Built by appends: GCC 12 -O3 reports a false -Wrestrict on "'" + std::string.
  std::string s = "'";
  s += p.string();
  s += "'";
  return s;
}

}  // namespace

Result<Eigen::Vector3d> parse_vector3(const std::string& text) {
  const Error bad = make_error("'" + text + "': expected three finite numbers x,y,z");
  Eigen::Vector3d v;
  const char* p = text.c_str();
  for (int i = 0; i < 3; ++i) {
    char* end = nullptr;
    v[i] = std::strtod(p, &end);
    if (end == p || !std::isfinite(v[i])) return bad;
    p = end;
    while (*p == ' ' || *p == '\t') ++p;
    if (i < 2 && *p++ != ',') return bad;
  }
  if (*p != '\0') return bad;
  return v;
}

Result<GroundTruthFormat> detect_groundtruth_format(const std::filesystem::path& file) {
  std::ifstream in(file);
  if (!in) return make_error("ground truth " + in_quotes(file) + ": cannot open");
  std::string header;
  std::getline(in, header);
  // Column names decide; the folder name is the fallback for header-less files.
  if (header.find("p_RS_R") != std::string::npos || header.find(",px") != std::string::npos)
    return GroundTruthFormat::euroc_body;
  if (header.find("p_x") != std::string::npos) return GroundTruthFormat::head;
  // TUM layout: "# timestamp(s) tx ty tz qx qy qz qw", or a header-less row of 8 numbers.
  if (header.rfind('#', 0) == 0 && header.find("tx") != std::string::npos &&
      header.find("qw") != std::string::npos && header.find(',') == std::string::npos)
    return GroundTruthFormat::tum_body;
  const std::string folder = file.parent_path().filename().string();
  if (folder == "state_groundtruth_estimate0") return GroundTruthFormat::euroc_body;
  if (folder == "head_groundtruth") return GroundTruthFormat::head;
  return make_error("ground truth " + in_quotes(file) +
                    ": cannot tell its layout from the header line '" + header +
                    "'; pass --groundtruth-format head, euroc-body or tum-body");
}

Result<PreparedEval> prepare_eval(const EvalCommand& cmd) {
  PreparedEval out;
  out.options = cmd.options;
  if (cmd.poses.empty()) return make_error("no pose file given (--poses)");
  if (cmd.dataset.empty() && cmd.groundtruth.empty())
    return make_error("no ground truth: pass --dataset DIR or --groundtruth FILE");

  std::optional<Dataset> dataset;
  if (!cmd.dataset.empty()) {
    auto ds = load_dataset(cmd.dataset);
    if (!ds) return make_error("dataset " + in_quotes(cmd.dataset) + ": " + ds.error().message);
    dataset = std::move(ds.value());
    for (const FrameSet& fs : dataset->frame_sets) out.options.expected_t_ns.push_back(fs.t_ns);
  }

  // Ground truth: an explicit file wins over the dataset's.
  if (!cmd.groundtruth.empty()) {
    if (!std::filesystem::exists(cmd.groundtruth))
      return make_error("ground truth " + in_quotes(cmd.groundtruth) + ": no such file");
    GroundTruthFormat format = cmd.groundtruth_format;
    if (format == GroundTruthFormat::automatic) {
      auto f = detect_groundtruth_format(cmd.groundtruth);
      if (!f) return f.error();
      format = *f;
    }
    auto gt = format == GroundTruthFormat::euroc_body ? load_euroc_body_groundtruth_csv(cmd.groundtruth)
              : format == GroundTruthFormat::tum_body ? load_tum_body_groundtruth_txt(cmd.groundtruth)
                                                      : load_pose_groundtruth_csv(cmd.groundtruth);
    if (!gt) return gt.error();
    out.groundtruth = std::move(gt.value());
    out.inputs.groundtruth = cmd.groundtruth.string();
    out.inputs.groundtruth_format = format == GroundTruthFormat::euroc_body ? "euroc-body, T_rig_head = T_W_B^-1"
                                    : format == GroundTruthFormat::tum_body ? "tum-body, T_rig_head = T_W_B^-1"
                                                                            : "head";
  } else {
    if (dataset->groundtruth.empty())
      return make_error("dataset " + in_quotes(cmd.dataset) +
                        ": no ground truth (neither head_groundtruth/data.csv nor "
                        "state_groundtruth_estimate0/data.csv); pass --groundtruth FILE");
    out.groundtruth = dataset->groundtruth;
    out.inputs.groundtruth = dataset->groundtruth_source;
    out.inputs.groundtruth_format = "dataset";
  }
  if (out.groundtruth.empty())
    return make_error("ground truth " + in_quotes(out.inputs.groundtruth) + ": no samples");

  auto poses = load_pose_csv(cmd.poses);
  if (!poses) return poses.error();
  out.poses = std::move(poses.value());
  out.inputs.poses = cmd.poses.string();

  // Cloud, most explicit first: --brain-points, then choose_cloud (--cloud-center, the dataset's
  // head model, its face landmarks, the default in front of cam0).
  if (!cmd.brain_points.empty()) {
    auto pts = load_points_csv(cmd.brain_points);
    if (!pts) return pts.error();
    if (pts->empty())
      return make_error("brain points " + in_quotes(cmd.brain_points) + ": no points");
    out.cloud = std::move(pts.value());
    out.options.cloud_frame = cmd.brain_points_frame;
    out.inputs.cloud_source =
        "file " + cmd.brain_points.string() +
        (cmd.brain_points_frame == CloudFrame::head ? " (head frame)" : " (rig frame)");
  } else {
    CloudChoice c = choose_cloud(dataset ? &*dataset : nullptr, cmd.cloud_center_rig);
    if (c.points.empty()) return make_error("could not build a brain cloud (degenerate landmarks)");
    out.cloud = std::move(c.points);
    out.options.cloud_frame = c.frame;
    out.inputs.cloud_source = c.source;
  }
  return out;
}

CloudChoice choose_cloud(const Dataset* dataset, const std::optional<Eigen::Vector3d>& center_rig) {
  CloudChoice c;
  if (!center_rig && dataset && !dataset->brain_points_head.empty()) {
    c.points = dataset->brain_points_head;
    c.frame = CloudFrame::head;
    c.source = "dataset head_model/brain_points.csv";
    return c;
  }
  if (!center_rig && dataset) {
    std::vector<NamedLandmark> named;
    for (const auto& p : dataset->face_landmarks_head) named.push_back({p.name, p.p_head});
    if (const auto landmarks = landmarks_from_named(named)) {
      c.points = make_brain_cloud(*landmarks);
      c.frame = CloudFrame::head;
      c.source = "seed 000 §2.4 ellipse from dataset head_model/face_landmarks.csv";
      return c;
    }
  }
  // The default: a head facing cam0, 1 m along its optical axis (docs/evaluation.md).
  Eigen::Isometry3d T_rig_cam0 = Eigen::Isometry3d::Identity();
  const bool have_cam = dataset && !dataset->cams.empty();
  if (have_cam) T_rig_cam0 = dataset->cams.front().model.T_rig_cam;
  const Eigen::Vector3d center = center_rig ? *center_rig : T_rig_cam0 * Eigen::Vector3d(0, 0, 1.0);
  c.points = default_cloud_in_rig(T_rig_cam0, center);
  c.frame = CloudFrame::rig_at_reference;
  c.source = center_rig ? "default ellipse at --cloud-center"
             : have_cam ? "default ellipse 1 m in front of cam0"
                        : "default ellipse at (0, 0, 1) m (no dataset cameras)";
  return c;
}

Result<EvalReport> evaluate_dataset(const Dataset& dataset, const std::vector<PoseRecord>& poses,
                                    EvalOptions options) {
  if (dataset.groundtruth.empty())
    return make_error("dataset " + in_quotes(dataset.root) + ": no ground truth");
  CloudChoice c = choose_cloud(&dataset, std::nullopt);
  if (c.points.empty()) return make_error("could not build a brain cloud (degenerate landmarks)");
  options.cloud_frame = c.frame;
  options.expected_t_ns.clear();
  for (const FrameSet& fs : dataset.frame_sets) options.expected_t_ns.push_back(fs.t_ns);
  return evaluate(dataset.groundtruth, poses, c.points, options);
}

}  // namespace headtrack::eval
