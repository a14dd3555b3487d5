// headtrackd's composition root: builds the tracker, driver, outputs, pipeline, control server
// and systemd notifier from the configuration, runs the main loop (signals, status, watchdog,
// reload) and answers control commands.
#pragma once

#include <spdlog/spdlog.h>

#include <chrono>
#include <deque>
#include <filesystem>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "daemon/app/headtrack_config.hpp"
#include "daemon/control/control_handler.hpp"
#include "daemon/control/control_server.hpp"
#include "daemon/notify/service_notifier.hpp"
#include "daemon/notify/watchdog_keeper.hpp"
#include "daemon/pipeline/tracking_pipeline.hpp"
#include "io/recording/recorder.hpp"

namespace headtrack {

inline constexpr int kExitConfig = 78;       // EX_CONFIG: systemd does not restart (unit file)
inline constexpr int kExitUnavailable = 69;  // EX_UNAVAILABLE: a camera or an output failed

struct DaemonOptions {
  std::filesystem::path config_file;  // "" = defaults
  std::vector<std::string> overrides;  // --set section.key=value
};

class Daemon final : public daemon::ControlHandler, public TrackerControl {
 public:
  Daemon(DaemonOptions options, LoadedConfig config, std::shared_ptr<spdlog::logger> log);
  ~Daemon() override;

  // Runs until SIGTERM/SIGINT (exit 0), the end of a replay (exit 0 when configured), or a
  // fatal error (non-zero). Signals must be blocked in every thread before the call (main()
  // does it first thing, so every thread inherits the mask).
  int run();

  // ControlHandler (control thread).
  nlohmann::json status() override;
  nlohmann::json stats() override;
  Result<nlohmann::json> reset_reference() override;
  Result<nlohmann::json> db_save(const std::filesystem::path& file) override;
  Result<nlohmann::json> db_load(const std::filesystem::path& file) override;
  Result<nlohmann::json> record_start(const std::optional<std::filesystem::path>& dir) override;
  Result<nlohmann::json> record_stop() override;
  // TrackerControl (output I/O threads).
  void request_reference_reset(const std::string& reason) override;

 private:
  Result<void> start();
  void tick();    // main loop, every 100 ms: readiness, watchdog, status line
  void reload();  // SIGHUP
  void shutdown();
  std::string state_name() const;
  std::string status_line() const;
  // Over the last ~5 s: poses from frame sets per second, and the share that were tracked.
  struct Rates {
    double poses_per_s = 0, tracked_percent = 0;
  };
  Rates recent_rates() const;
  void note_error(const std::string& message);

  DaemonOptions options_;
  LoadedConfig loaded_;
  HeadtrackConfig& config_;
  std::shared_ptr<spdlog::logger> log_;

  std::unique_ptr<Tracker> tracker_;
  std::unique_ptr<CameraDriver> driver_;
  std::unique_ptr<TrackingPipeline> pipeline_;
  std::unique_ptr<daemon::ControlServer> control_;
  daemon::ServiceNotifier notifier_;
  std::unique_ptr<daemon::WatchdogKeeper> watchdog_;

  std::mutex recording_mutex_;
  std::shared_ptr<Recorder> recorder_;
  std::shared_ptr<RecordingSink> recording_sink_;

  std::chrono::steady_clock::time_point started_ = std::chrono::steady_clock::now();
  bool ready_ = false;
  std::atomic<bool> reloading_{false}, stopping_{false};
  // Rate windows (main thread writes, control thread reads under mutex).
  struct Sample {
    std::chrono::steady_clock::time_point t;
    uint64_t poses, tracked, real_poses;
  };
  mutable std::mutex window_mutex_;
  std::deque<Sample> window_;
  uint64_t last_watchdog_poses_ = 0, last_watchdog_frames_ = 0, last_watchdog_heartbeats_ = 0;
  std::chrono::steady_clock::time_point last_status_, last_log_status_;
  mutable std::mutex error_mutex_;
  std::string last_error_;
  std::vector<uint64_t> camera_errors_seen_;
};

}  // namespace headtrack
