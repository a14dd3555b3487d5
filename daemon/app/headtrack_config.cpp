#include "daemon/app/headtrack_config.hpp"

namespace headtrack {

void DaemonConfig::register_into(ConfigSchema& s) {
  s.add("daemon.control_socket", &control_socket, {}, "control socket path (headtrackctl)");
  s.add("daemon.state_dir", &state_dir, {}, "state directory: databases, recordings, pose log");
  s.add("daemon.database", &database, {}, "landmark database loaded at start; empty = build a new map");
  s.add("daemon.exit_at_end_of_stream", &exit_at_end_of_stream, "exit when a replay without loop ends");
  s.add("daemon.status_interval_s", &status_interval_s, 0.1, 60, "s", "refresh of the systemd status line");
  s.add("daemon.log_status_every_s", &log_status_every_s, 0, 86400, "s", "status line in the log every so often (0 = never)");
  s.add("logging.level", &log_level, {"trace", "debug", "info", "warn", "error", "critical", "off"}, "log level");
  s.add("logging.target", &log_target, {"auto", "stderr", "journal"}, "auto = journald under systemd, else stderr");
}

void HeadtrackConfig::register_into(ConfigSchema& s) {
  engine.register_into(s);
  camera.register_into(s);
  pipeline.register_into(s);
  realtime.register_into(s);
  outputs.register_into(s);
  recording.register_into(s);
  daemon.register_into(s);
}

Result<LoadedConfig> load_config(const std::filesystem::path& file,
                                 const std::vector<std::string>& overrides) {
  LoadedConfig c;
  c.config->register_into(*c.schema);
  if (!file.empty())
    if (auto r = c.schema->load_file(file); !r) return r.error();
  for (const auto& o : overrides)
    if (auto r = c.schema->apply_override(o); !r) return r.error();
  return c;
}

}  // namespace headtrack
