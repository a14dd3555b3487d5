// The whole configuration of headtrackd (and headtrack-process, which reads the same file):
// every section's struct registered into one schema (STYLE habit 9). config/headtrackd.yaml and
// config/README.md are generated from it (headtrackd --print-config / --print-config-markdown).
#pragma once

#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "config/config_schema.hpp"
#include "daemon/pipeline/pipeline_config.hpp"
#include "drivers/registry.hpp"
#include "io/outputs/outputs_config.hpp"
#include "io/recording/recorder.hpp"
#include "pipeline/engine/config.hpp"

namespace headtrack {

struct DaemonConfig {
  std::string control_socket = "/run/headtrack/control.sock";
  std::string state_dir = "/var/lib/headtrack";  // databases, recordings, pose log
  std::string database;                          // landmark database to load at start ("" = none)
  bool exit_at_end_of_stream = true;             // replay without loop: exit 0 when it ends
  double status_interval_s = 1.0;                // sd_notify STATUS= refresh
  double log_status_every_s = 10;                // status line in the log (0 = never)
  std::string log_level = "info";
  std::string log_target = "auto";  // auto: journald when started by systemd, else stderr
  void register_into(ConfigSchema& schema);
};

struct HeadtrackConfig {
  EngineConfig engine;
  DriverConfig camera;
  PipelineConfig pipeline;
  RealtimeConfig realtime;
  OutputsConfig outputs;
  RecorderConfig recording;
  DaemonConfig daemon;

  void register_into(ConfigSchema& schema);
};

// A configuration and the schema bound to it (the schema holds pointers into the config, so
// the two live and move together).
struct LoadedConfig {
  std::unique_ptr<HeadtrackConfig> config = std::make_unique<HeadtrackConfig>();
  std::unique_ptr<ConfigSchema> schema = std::make_unique<ConfigSchema>();
};

// Defaults, then the file (if any), then each "section.key=value" override. Errors name the
// file, line and key.
Result<LoadedConfig> load_config(const std::filesystem::path& file,
                                 const std::vector<std::string>& overrides);

}  // namespace headtrack
