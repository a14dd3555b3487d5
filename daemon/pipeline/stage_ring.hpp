// The one hand-off type between pipeline stages (STYLE habit 5): a bounded single-producer /
// single-consumer lock-free ring (boost::lockfree::spsc_queue) with an explicit capacity, plus a
// blocking wait for the consumer that sleeps on a condition variable instead of polling.
#pragma once

#include <atomic>
#include <boost/lockfree/spsc_queue.hpp>
#include <chrono>
#include <condition_variable>
#include <cstddef>
#include <mutex>

namespace headtrack {

template <typename T, size_t Capacity>
class StageRing {
 public:
  // Producer side. False when the ring is full (the caller decides: drop and count, or retry).
  // Lock-free unless the consumer is asleep, when it takes the wake mutex to notify.
  bool push(const T& value) {
    if (!queue_.push(value)) return false;
    // Pairs with the fence in pop_wait(): either the consumer sees the element on its re-check,
    // or we see it waiting and wake it (no lost wake-up).
    std::atomic_thread_fence(std::memory_order_seq_cst);
    if (waiting_.load(std::memory_order_relaxed)) {
      std::lock_guard lock(mutex_);
      cv_.notify_one();
    }
    return true;
  }

  // Consumer side, non-blocking.
  bool try_pop(T& out) { return queue_.pop(out); }

  // Consumer side: waits up to `timeout` for an element; false on timeout. Shutdown travels as
  // an end-of-stream element (STYLE habit 6), so the ring itself has no closed state.
  template <typename Rep, typename Period>
  bool pop_wait(T& out, std::chrono::duration<Rep, Period> timeout) {
    if (queue_.pop(out)) return true;
    std::unique_lock lock(mutex_);
    waiting_.store(true, std::memory_order_relaxed);
    std::atomic_thread_fence(std::memory_order_seq_cst);
    bool popped = false;
    cv_.wait_for(lock, timeout, [&] { return popped = queue_.pop(out); });
    waiting_.store(false, std::memory_order_relaxed);
    return popped;
  }


 private:
  boost::lockfree::spsc_queue<T, boost::lockfree::capacity<Capacity>> queue_;
  std::atomic<bool> waiting_{false};
  std::mutex mutex_;
  std::condition_variable cv_;
};

}  // namespace headtrack
