// The counters every PoseOutput keeps: lock-free atomics for the publish path and the I/O
// threads, the last error text under a mutex taken only on the error path.
#pragma once

#include <atomic>
#include <cstdint>
#include <mutex>
#include <string>

#include "io/outputs/published_pose.hpp"

namespace headtrack {

class OutputStats {
 public:
  std::atomic<uint64_t> sent{0}, dropped{0}, errors{0}, bad_input{0};

  void note_error(std::string message) {
    std::lock_guard lock(mutex_);
    last_error_ = std::move(message);
  }
  // Counts a transport error and remembers its text.
  void record_error(std::string message) {
    errors.fetch_add(1, std::memory_order_relaxed);
    note_error(std::move(message));
  }
  OutputCounters snapshot(uint32_t clients) const {
    OutputCounters c;
    c.sent = sent.load(std::memory_order_relaxed);
    c.dropped = dropped.load(std::memory_order_relaxed);
    c.errors = errors.load(std::memory_order_relaxed);
    c.bad_input = bad_input.load(std::memory_order_relaxed);
    c.clients = clients;
    std::lock_guard lock(mutex_);
    c.last_error = last_error_;
    return c;
  }

 private:
  mutable std::mutex mutex_;
  std::string last_error_;
};

}  // namespace headtrack
