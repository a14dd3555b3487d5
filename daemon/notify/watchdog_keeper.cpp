// Watchdog keeper: progress-gated WATCHDOG=1 at half the period (REFERENCE §6).
#include "daemon/notify/watchdog_keeper.hpp"

#include <system_error>

namespace headtrack::daemon {

WatchdogKeeper::WatchdogKeeper(ServiceNotifier& notifier) : notifier_(notifier) {}

WatchdogKeeper::~WatchdogKeeper() { stop(); }

bool WatchdogKeeper::tick() {
  std::lock_guard lock(tick_mutex_);
  // Before READY systemd's watchdog is not armed yet; after STOPPING it no longer is.
  if (!notifier_.ready_sent() || notifier_.stopping_sent()) return false;
  const std::uint64_t now = progress_.load(std::memory_order_relaxed);
  if (now == progress_at_last_ping_) {
    stalls_.fetch_add(1, std::memory_order_relaxed);
    return false;
  }
  // A failed send is not retried here: the next tick tries again within half a period.
  if (!notifier_.watchdog_ping()) return false;
  progress_at_last_ping_ = now;
  pings_.fetch_add(1, std::memory_order_relaxed);
  return true;
}

Result<void> WatchdogKeeper::start() {
  if (thread_.joinable() || ping_period().count() <= 0) return {};
  {
    std::lock_guard lock(stop_mutex_);
    stop_requested_ = false;
  }
  try {
    thread_ = std::thread([this] { run(); });
  } catch (const std::system_error& e) {
    return make_error(std::string("watchdog keeper: cannot start timer thread: ") + e.what());
  }
  return {};
}

void WatchdogKeeper::stop() {
  {
    std::lock_guard lock(stop_mutex_);
    stop_requested_ = true;
  }
  stop_cv_.notify_all();
  if (thread_.joinable()) thread_.join();
}

void WatchdogKeeper::run() {
  const auto period = ping_period();
  auto next = std::chrono::steady_clock::now() + period;
  std::unique_lock lock(stop_mutex_);
  while (!stop_cv_.wait_until(lock, next, [this] { return stop_requested_; })) {
    lock.unlock();
    tick();
    lock.lock();
    // Fixed cadence from the previous deadline, so a slow sd_notify does not stretch the period.
    next += period;
    const auto now = std::chrono::steady_clock::now();
    if (next < now) next = now + period;
  }
}

}  // namespace headtrack::daemon
