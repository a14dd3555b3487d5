// headtrack-listen's seam: where received poses come from (UDP datagrams, the shared-memory
// ring, an OpenIGTLink server). Each source decodes its transport into PublishedPose.
#pragma once

#include <chrono>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>

#include "io/outputs/published_pose.hpp"
#include "pipeline/core/result.hpp"

namespace headtrack {

struct SourceCounters {
  uint64_t received = 0;   // poses decoded
  uint64_t bad_input = 0;  // garbage, truncated, oversized or CRC-failing messages ignored
  uint64_t overruns = 0;   // shm: poses the reader was too slow to see
  uint64_t events = 0;     // event messages seen (not poses)
  std::string last_problem;
};

struct ReceivedPose {
  PublishedPose pose;
  int64_t t_received_realtime_ns = 0;
  int64_t t_received_monotonic_ns = 0;
  // Which fields the transport carries: OpenIGTLink has no sequence, status detail or latency.
  bool has_sequence = true;
  bool has_publish_time = true;
};

class PoseSource {
 public:
  virtual ~PoseSource() = default;
  virtual std::string describe() const = 0;  // "udp 0.0.0.0:27500", "shm /headtrack", ...
  // Waits up to `timeout` for the next pose: a pose, nullopt on timeout, or an error when the
  // source is gone for good (writer died, server closed the connection).
  virtual Result<std::optional<ReceivedPose>> next(std::chrono::milliseconds timeout) = 0;
  virtual SourceCounters counters() const = 0;
};

// "PORT" or "ADDRESS:PORT" (a multicast group address joins the group).
Result<std::unique_ptr<PoseSource>> open_udp_source(const std::string& spec);
// POSIX shared-memory object name ("/headtrack").
Result<std::unique_ptr<PoseSource>> open_shm_source(const std::string& name);
// "HOST:PORT" of an OpenIGTLink server.
Result<std::unique_ptr<PoseSource>> open_igtl_source(const std::string& host_port);

}  // namespace headtrack
