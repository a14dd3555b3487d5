// Configuration of the staged pipeline and of real-time scheduling (sections "pipeline" and
// "realtime"), registered into the shared schema.
#pragma once

#include <vector>

#include "config/config_schema.hpp"

namespace headtrack {

struct PipelineConfig {
  int frame_sets_in_flight = 12;  // frame sets between acquisition and the end of the map update
  int buffers_per_camera = 8;    // camera frame buffers in the pool (>= frame_sets_in_flight)
  // Real-time policy: when detection falls behind, queued frame sets are skipped so the newest is
  // processed next (counted). Off: every frame set is processed and the driver is slowed down
  // (replay at maximum pace) or drops when the pool is exhausted (cameras).
  bool latest_frame_wins = true;
  double lost_heartbeat_ms = 250;  // no frame set for this long: publish a lost pose anyway
  int fault_stall_after_sets = 0;  // fault injection (tests): the pose stage stalls after N sets
  void register_into(ConfigSchema& schema);
};

// Kyme-style real-time placement (REFERENCE.md §6): SCHED_FIFO only for the I/O roles (acquire,
// publish), computation at SCHED_OTHER; optional CPU sets; mlockall before threads start.
struct RealtimeConfig {
  bool enabled = false;
  int io_priority = 50;                // SCHED_FIFO priority of the publish thread
  std::vector<double> io_cpus;         // CPU set of the I/O threads; empty = any
  std::vector<double> compute_cpus;    // CPU set of detect/match/pose/map threads; empty = any
  bool lock_memory = true;             // mlockall(MCL_CURRENT | MCL_FUTURE)
  void register_into(ConfigSchema& schema);
};

}  // namespace headtrack
