// PNG plot of an evaluation: 6 DoF estimate vs ground truth over time, and per-frame RMSE.
#pragma once

#include <filesystem>
#include <string>

#include "pipeline/core/result.hpp"
#include "tools/eval/metrics.hpp"

namespace headtrack::eval {

struct PlotOptions {
  int width = 1600;
  int height = 1400;
  std::string title;  // first line of the header; a summary line is always added
};

// Writes the figure as PNG. Errors name the file (unwritable folder, size below 400x400).
Result<void> render_plot(const EvalReport& report, const std::filesystem::path& path,
                         const PlotOptions& options = {});

}  // namespace headtrack::eval
