// WatchdogKeeper: pings systemd's watchdog only while the pipeline really publishes poses.
#pragma once

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <mutex>
#include <thread>

#include "daemon/notify/service_notifier.hpp"
#include "pipeline/core/result.hpp"

namespace headtrack::daemon {

// Usage: the pipeline's publish stage calls progress() after every published output (a
// tracked *or* a lost pose: the loop ran). start() launches a small timer thread that, every
// half watchdog interval, sends WATCHDOG=1 only if progress() was called since the previous
// ping, READY=1 has been sent and STOPPING=1 has not. A stalled pipeline therefore stops the
// pings and systemd restarts the daemon (REFERENCE §6). Without a watchdog (no $WATCHDOG_USEC)
// start() starts no thread. tick() is the same step for callers that prefer their own loop.
class WatchdogKeeper {
 public:
  // Borrows notifier for the keeper's whole life: the notifier must outlive it.
  explicit WatchdogKeeper(ServiceNotifier& notifier);
  ~WatchdogKeeper();  // stop()
  WatchdogKeeper(const WatchdogKeeper&) = delete;
  WatchdogKeeper& operator=(const WatchdogKeeper&) = delete;

  // Lock-free and allocation-free: safe to call from a real-time thread.
  void progress() { progress_.fetch_add(1, std::memory_order_relaxed); }

  Result<void> start();  // idempotent; returns the thread-creation error, if any
  void stop();           // wakes and joins the timer thread at once; idempotent

  // One keeper step (what the timer thread runs): pings if allowed and progress advanced.
  // Returns true when WATCHDOG=1 was sent.
  bool tick();

  // Half the watchdog interval (sd_watchdog_enabled(3)); 0 when no watchdog is armed.
  std::chrono::microseconds ping_period() const { return notifier_.watchdog_interval() / 2; }
  std::uint64_t pings_sent() const { return pings_.load(std::memory_order_relaxed); }
  // Ticks with READY sent but no progress: each is a skipped ping; a run of them ends in SIGABRT.
  std::uint64_t ticks_without_progress() const { return stalls_.load(std::memory_order_relaxed); }

 private:
  void run();

  ServiceNotifier& notifier_;
  std::atomic<std::uint64_t> progress_{0};
  std::uint64_t progress_at_last_ping_ = 0;  // guarded by tick_mutex_
  std::mutex tick_mutex_;
  std::atomic<std::uint64_t> pings_{0};
  std::atomic<std::uint64_t> stalls_{0};

  std::mutex stop_mutex_;
  std::condition_variable stop_cv_;
  bool stop_requested_ = false;  // guarded by stop_mutex_
  std::thread thread_;
};

}  // namespace headtrack::daemon
