// Maps the configured camera driver name (camera.driver) to a back end (STYLE habit 2).
#pragma once

#include <memory>
#include <string>

#include "config/config_schema.hpp"
#include "drivers/camera_driver.hpp"
#include "drivers/replay/replay_driver.hpp"

namespace headtrack {

// The camera.* and replay.* configuration sections.
struct DriverConfig {
  std::string type = "replay";  // camera.driver: replay, aravis, v4l2
  ReplayConfig replay;          // replay.*: used when type is "replay"

  void register_into(ConfigSchema& schema);  // registers camera.driver and replay.*
};

// Creates the driver named by type ("replay"; "aravis" and "v4l2" are not built yet and return
// an error saying so). Errors name the driver and its input (e.g. the dataset folder).
Result<std::unique_ptr<CameraDriver>> make_driver(const std::string& type,
                                                  const DriverConfig& config);
inline Result<std::unique_ptr<CameraDriver>> make_driver(const DriverConfig& config) {
  return make_driver(config.type, config);
}

}  // namespace headtrack
