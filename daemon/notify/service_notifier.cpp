// sd_notify wrapper: keeps the unit's notify protocol in one place (REFERENCE §6).
#include "daemon/notify/service_notifier.hpp"

#include <systemd/sd-daemon.h>

#include <cstdint>
#include <cstdlib>
#include <cstring>

namespace headtrack::daemon {

ServiceNotifier::ServiceNotifier() {
  const char* socket = std::getenv("NOTIFY_SOCKET");
  enabled_ = socket != nullptr && socket[0] != '\0';
  std::uint64_t usec = 0;
  // unset_environment=0: keep WATCHDOG_USEC so a re-created notifier (reload) sees the same value.
  // sd_watchdog_enabled() also checks WATCHDOG_PID, so a forked child never pings for us.
  if (enabled_ && sd_watchdog_enabled(0, &usec) > 0) {
    watchdog_interval_ = std::chrono::microseconds(static_cast<std::int64_t>(usec));
  }
}

Result<void> ServiceNotifier::send(const std::string& message) {
  if (!enabled_) return {};
  const int rc = sd_notify(0, message.c_str());
  if (rc < 0) {
    return make_error("sd_notify(\"" + message + "\") to $NOTIFY_SOCKET failed: " +
                      std::strerror(-rc));
  }
  return {};
}

Result<void> ServiceNotifier::ready() {
  auto result = send("READY=1");
  if (result) ready_sent_.store(true, std::memory_order_release);
  return result;
}

Result<void> ServiceNotifier::status(std::string_view line) {
  // A newline would start a second assignment (e.g. "READY=1") inside the datagram: flatten it.
  std::string text(line);
  for (char& c : text) {
    if (static_cast<unsigned char>(c) < 0x20 || c == 0x7f) c = ' ';
  }
  return send("STATUS=" + text);
}

Result<void> ServiceNotifier::watchdog_ping() { return send("WATCHDOG=1"); }

Result<void> ServiceNotifier::watchdog_trigger() { return send("WATCHDOG=trigger"); }

Result<void> ServiceNotifier::reloading() { return send("RELOADING=1"); }

Result<void> ServiceNotifier::stopping() {
  stopping_sent_.store(true, std::memory_order_release);
  return send("STOPPING=1");
}

Result<void> ServiceNotifier::errno_(int error_number) {
  return send("ERRNO=" + std::to_string(error_number));
}

Result<void> ServiceNotifier::extend_timeout(std::chrono::microseconds extra) {
  return send("EXTEND_TIMEOUT_USEC=" + std::to_string(extra.count()));
}

}  // namespace headtrack::daemon
