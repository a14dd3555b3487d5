// headtrack-listen's testable logic: per-pose lines (text, JSON) and the end-of-run summary.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "tools/listen/pose_source.hpp"

namespace headtrack::listen {

// One line per pose, no newline: "seq 12 frame 40 ok t=(..) mm q=(..) lat 3.2 ms ..."
std::string format_text(const ReceivedPose& r);
// One JSON object, no newline (keys in docs/protocol.md section 1 naming).
std::string format_json(const ReceivedPose& r);
// The pose's latency: its own field when the transport carries publish times, else receive
// realtime - mid-exposure realtime (includes clock offset between the hosts).
int64_t latency_ns(const ReceivedPose& r);

class ListenStats {
 public:
  void add(const ReceivedPose& r);
  uint64_t poses() const { return poses_; }
  uint64_t sequence_gaps() const { return gaps_; }  // poses missing between received sequences
  uint64_t out_of_order() const { return out_of_order_; }
  uint64_t lost() const { return lost_; }
  uint64_t suspect() const { return suspect_; }
  double rate_hz() const;  // from receive times of the first and last pose
  std::optional<double> latency_percentile_ms(double p) const;  // p in [0, 100]
  // Multi-line summary including the source's counters (bad input, events, overruns).
  std::string summary(const SourceCounters& source) const;

 private:
  uint64_t poses_ = 0, gaps_ = 0, out_of_order_ = 0, lost_ = 0, suspect_ = 0;
  std::optional<uint64_t> last_sequence_;
  int64_t first_rx_ns_ = 0, last_rx_ns_ = 0;
  std::vector<int64_t> latencies_ns_;  // capped: enough for percentiles over a day at 60 Hz
};

}  // namespace headtrack::listen
