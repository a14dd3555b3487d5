// Lock-free timing histogram: log-spaced buckets from 1 us to ~100 s, recorded from one thread,
// read from any (status, stats). Percentiles are accurate to one bucket (~4.6 %).
#pragma once

#include <array>
#include <atomic>
#include <cmath>
#include <cstdint>

namespace headtrack {

class TimingHistogram {
 public:
  static constexpr int kBuckets = 400;
  static constexpr double kMinNs = 1e3;            // 1 us
  static constexpr double kBucketsPerDecade = 50;  // 10^(1/50) = 4.7 % per bucket

  void record_ns(int64_t ns) {
    const int b = bucket_of(static_cast<double>(ns));
    buckets_[size_t(b)].fetch_add(1, std::memory_order_relaxed);
    count_.fetch_add(1, std::memory_order_relaxed);
    sum_ns_.fetch_add(static_cast<uint64_t>(ns > 0 ? ns : 0), std::memory_order_relaxed);
    int64_t m = max_ns_.load(std::memory_order_relaxed);
    while (ns > m && !max_ns_.compare_exchange_weak(m, ns, std::memory_order_relaxed)) {
    }
  }
  void record_ms(double ms) { record_ns(static_cast<int64_t>(ms * 1e6)); }

  uint64_t count() const { return count_.load(std::memory_order_relaxed); }
  double mean_ms() const {
    const uint64_t n = count();
    return n ? double(sum_ns_.load(std::memory_order_relaxed)) / double(n) * 1e-6 : 0.0;
  }
  double max_ms() const { return double(max_ns_.load(std::memory_order_relaxed)) * 1e-6; }
  // q in [0, 1]; the upper edge of the bucket holding the q-quantile, in ms. 0 when empty.
  double quantile_ms(double q) const {
    const uint64_t n = count();
    if (n == 0) return 0.0;
    const auto target = static_cast<uint64_t>(std::ceil(q * double(n)));
    uint64_t seen = 0;
    for (int b = 0; b < kBuckets; ++b) {
      seen += buckets_[size_t(b)].load(std::memory_order_relaxed);
      if (seen >= target && seen > 0) return upper_edge_ns(b) * 1e-6;
    }
    return max_ms();
  }

 private:
  static int bucket_of(double ns) {
    if (ns <= kMinNs) return 0;
    const int b = 1 + static_cast<int>(std::log10(ns / kMinNs) * kBucketsPerDecade);
    return b < kBuckets ? b : kBuckets - 1;
  }
  static double upper_edge_ns(int b) {
    return b == 0 ? kMinNs : kMinNs * std::pow(10.0, double(b) / kBucketsPerDecade);
  }

  std::array<std::atomic<uint64_t>, kBuckets> buckets_{};
  std::atomic<uint64_t> count_{0};
  std::atomic<uint64_t> sum_ns_{0};
  std::atomic<int64_t> max_ns_{0};
};

}  // namespace headtrack
