// ServiceNotifier: the daemon's side of systemd's Type=notify protocol (sd_notify(3)).
#pragma once

#include <atomic>
#include <chrono>
#include <string>
#include <string_view>

#include "pipeline/core/result.hpp"

namespace headtrack::daemon {

// Every call is a no-op returning success when $NOTIFY_SOCKET is unset (run by hand, in tests).
// Thread-safe: sd_notify opens a fresh datagram socket per call and the flags are atomics.
class ServiceNotifier {
 public:
  // Reads $NOTIFY_SOCKET and $WATCHDOG_USEC/$WATCHDOG_PID once; the environment is left intact.
  ServiceNotifier();

  bool enabled() const { return enabled_; }
  // Watchdog period systemd expects pings within (WatchdogSec=); 0 when no watchdog is armed.
  std::chrono::microseconds watchdog_interval() const { return watchdog_interval_; }

  Result<void> ready();                       // READY=1 (also ends a reload)
  Result<void> status(std::string_view line);  // STATUS=<one line>, control bytes become spaces
  Result<void> watchdog_ping();               // WATCHDOG=1
  Result<void> watchdog_trigger();            // WATCHDOG=trigger: report a fault, systemd acts now
  Result<void> reloading();                   // RELOADING=1; call ready() when the reload is done
  Result<void> stopping();                    // STOPPING=1
  Result<void> errno_(int error_number);      // ERRNO=<n> before a failing exit
  Result<void> extend_timeout(std::chrono::microseconds extra);  // EXTEND_TIMEOUT_USEC=

  // True once READY=1 went out and until STOPPING=1: the window in which pings are meaningful.
  bool ready_sent() const { return ready_sent_.load(std::memory_order_acquire); }
  bool stopping_sent() const { return stopping_sent_.load(std::memory_order_acquire); }

 private:
  Result<void> send(const std::string& message);

  bool enabled_ = false;
  std::chrono::microseconds watchdog_interval_{0};
  std::atomic<bool> ready_sent_{false};
  std::atomic<bool> stopping_sent_{false};
};

}  // namespace headtrack::daemon
