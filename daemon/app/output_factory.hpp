// Builds the configured scanner outputs (docs/protocol.md) as one OutputSet.
#pragma once

#include <filesystem>
#include <memory>

#include "daemon/pipeline/tracking_pipeline.hpp"
#include "io/outputs/outputs_config.hpp"

namespace headtrack {

// Errors name the section and what failed (a port in use, a bad destination, a bad
// cross-calibration file). control receives RTMOCO "set initial position" requests.
Result<std::shared_ptr<OutputSet>> make_outputs(const OutputsConfig& config,
                                                const std::filesystem::path& state_dir,
                                                TrackerControl* control);

}  // namespace headtrack
