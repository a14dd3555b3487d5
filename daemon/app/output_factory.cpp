#include "daemon/app/output_factory.hpp"

#include "io/igtl/igtl_output.hpp"
#include "io/outputs/scanner_frame.hpp"
#include "io/pose_log/pose_log_output.hpp"
#include "io/rtmoco/rtmoco_output.hpp"
#include "io/shm/shm_output.hpp"
#include "io/udp/udp_output.hpp"

namespace headtrack {

Result<std::shared_ptr<OutputSet>> make_outputs(const OutputsConfig& config,
                                                const std::filesystem::path& state_dir,
                                                TrackerControl* control) {
  auto set = std::make_shared<OutputSet>();
  auto add = [&](const char* section, Result<std::unique_ptr<PoseOutput>> r) -> Result<void> {
    if (!r) return make_error(std::string(section) + ": " + r.error().message);
    set->outputs.push_back(std::move(*r));
    return {};
  };
  if (config.udp.enabled)
    if (auto r = add("udp", make_udp_output(config.udp)); !r) return r.error();
  if (config.shm.enabled)
    if (auto r = add("shm", make_shm_output(config.shm)); !r) return r.error();
  if (config.igtl.enabled)
    if (auto r = add("igtl", make_igtl_output(config.igtl)); !r) return r.error();
  if (config.rtmoco.enabled)
    if (auto r = add("rtmoco", make_rtmoco_output(config.rtmoco, control)); !r) return r.error();
  if (config.pose_log.enabled)
    if (auto r = add("pose_log", make_pose_log_output(config.pose_log, state_dir)); !r)
      return r.error();
  if (!config.scanner_calibration.empty()) {
    auto T = load_scanner_calibration(config.scanner_calibration);
    if (!T) return make_error("outputs.scanner_calibration: " + T.error().message);
    set->scanner = *T;
  }
  return set;
}

}  // namespace headtrack
