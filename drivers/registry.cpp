// Driver registry: one entry per back end. Hardware back ends are listed so that a config naming
// them fails with a message saying what is missing, rather than "unknown driver".
#include "drivers/registry.hpp"

namespace headtrack {

void DriverConfig::register_into(ConfigSchema& s) {
  s.add("camera.driver", &type, {"replay", "aravis", "v4l2"},
        "camera back end: replay (a recorded dataset, replay.*), aravis (GigE/USB3 Vision), v4l2");
  replay.register_into(s);
}

Result<std::unique_ptr<CameraDriver>> make_driver(const std::string& type,
                                                  const DriverConfig& config) {
  if (type == "replay") {
    auto d = ReplayDriver::open(config.replay);
    if (!d) return d.error();
    return std::unique_ptr<CameraDriver>(std::move(d.value()));
  }
  if (type == "aravis" || type == "v4l2") {
    return make_error("camera driver '" + type + "' is not built yet (replay only)");
  }
  return make_error("unknown camera driver '" + type + "' (camera.driver: replay, aravis, v4l2)");
}

}  // namespace headtrack
