// headtrack-eval's inputs: dataset, pose file, ground truth and brain cloud, resolved from the
// command line (docs/evaluation.md, "Inputs").
#pragma once

#include <Eigen/Core>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "pipeline/core/result.hpp"
#include "tools/eval/metrics.hpp"
#include "tools/eval/report.hpp"

namespace headtrack::eval {

enum class GroundTruthFormat { automatic, head, euroc_body, tum_body };

struct EvalCommand {
  std::filesystem::path dataset;      // optional when groundtruth is given
  std::filesystem::path poses;        // required
  std::filesystem::path groundtruth;  // optional: overrides the dataset's
  GroundTruthFormat groundtruth_format = GroundTruthFormat::automatic;
  std::filesystem::path brain_points;  // optional points CSV, in brain_points_frame
  CloudFrame brain_points_frame = CloudFrame::head;
  std::optional<Eigen::Vector3d> cloud_center_rig;  // forces the default cloud, centred here
  EvalOptions options;
};

struct PreparedEval {
  std::vector<PoseSample> groundtruth;
  std::vector<PoseRecord> poses;
  std::vector<Eigen::Vector3d> cloud;
  EvalOptions options;  // command options plus the dataset's frame sets and the cloud frame
  ReportInputs inputs;
};

// "x,y,z" -> vector; errors name the text.
Result<Eigen::Vector3d> parse_vector3(const std::string& text);

// The ground-truth layout from the file's header line (and folder name): "p_x [m]" -> head
// pose; "p_RS_R_x", OpenVINS "px" -> EuRoC body. Errors when it cannot tell.
Result<GroundTruthFormat> detect_groundtruth_format(const std::filesystem::path& file);

// Loads everything; every error names the offending file.
Result<PreparedEval> prepare_eval(const EvalCommand& command);

// The brain cloud for a dataset (docs/evaluation.md, "Brain cloud", sources 3-5): its head model,
// else the §2.4 ellipse from its face landmarks, else the default cloud 1 m in front of cam0
// (or at center_rig when given, which skips the head model).
struct CloudChoice {
  std::vector<Eigen::Vector3d> points;
  CloudFrame frame = CloudFrame::head;
  std::string source;
};
CloudChoice choose_cloud(const Dataset* dataset, const std::optional<Eigen::Vector3d>& center_rig);

// One call for integration tests: the dataset's ground truth, its cloud (choose_cloud) and its
// frame sets (to count missing frames). Errors when the dataset has no ground truth.
Result<EvalReport> evaluate_dataset(const Dataset& dataset, const std::vector<PoseRecord>& poses,
                                    EvalOptions options = {});

}  // namespace headtrack::eval
