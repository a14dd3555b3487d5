// Text and JSON renderings of an EvalReport (keys documented in docs/evaluation.md).
#pragma once

#include <nlohmann/json.hpp>
#include <string>

#include "tools/eval/metrics.hpp"

namespace headtrack::eval {

// Where the numbers came from; empty fields are left out of both renderings.
struct ReportInputs {
  std::string poses;               // pose CSV path
  std::string groundtruth;         // GT file path
  std::string groundtruth_format;  // "head", "euroc-body", "dataset"
  std::string cloud_source;        // e.g. "dataset head_model/brain_points.csv"
};

// One JSON object; undefined statistics (no evaluated frame) are null.
nlohmann::json report_to_json(const EvalReport& report, const ReportInputs& inputs = {});

// Human-readable summary, several lines, ending in a newline.
std::string format_report(const EvalReport& report, const ReportInputs& inputs = {});

// Per-frame table (one CSV row per frame, header first) for spreadsheets and custom plots.
std::string format_frames_csv(const EvalReport& report);

}  // namespace headtrack::eval
