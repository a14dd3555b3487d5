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
  size_t available() const { return queue_.read_available(); }

  // Consumer side: waits up to `timeout` for an element. False on timeout or when closed and
  // empty.
  template <typename Rep, typename Period>
  bool pop_wait(T& out, std::chrono::duration<Rep, Period> timeout) {
    if (queue_.pop(out)) return true;
    std::unique_lock lock(mutex_);
    waiting_.store(true, std::memory_order_relaxed);
    std::atomic_thread_fence(std::memory_order_seq_cst);
    bool popped = false;
    cv_.wait_for(lock, timeout, [&] {
      popped = queue_.pop(out);
      return popped || closed_.load(std::memory_order_acquire);
    });
    waiting_.store(false, std::memory_order_relaxed);
    return popped;
  }

  // Wakes the consumer for good (its pop_wait returns false once the ring is empty).
  void close() {
    closed_.store(true, std::memory_order_release);
    std::lock_guard lock(mutex_);
    cv_.notify_all();
  }
  bool closed() const { return closed_.load(std::memory_order_acquire); }
  static constexpr size_t capacity() { return Capacity; }

 private:
  boost::lockfree::spsc_queue<T, boost::lockfree::capacity<Capacity>> queue_;
  std::atomic<bool> waiting_{false};
  std::atomic<bool> closed_{false};
  std::mutex mutex_;
  std::condition_variable cv_;
};

}  // namespace headtrack
