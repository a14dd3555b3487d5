#include "daemon/pipeline/pipeline_config.hpp"

namespace headtrack {

void PipelineConfig::register_into(ConfigSchema& s) {
  s.add("pipeline.frame_sets_in_flight", &frame_sets_in_flight, 2, 64, "", "frame sets in the pipeline at once (preallocated)");
  s.add("pipeline.buffers_per_camera", &buffers_per_camera, 2, 256, "", "camera frame buffers per camera (preallocated)");
  s.add("pipeline.latest_frame_wins", &latest_frame_wins, "skip queued frame sets when detection falls behind (counted); off = process every frame set");
  s.add("pipeline.fault_stall_after_sets", &fault_stall_after_sets, 0, 1 << 30, "", "fault injection for tests: the pose stage stops advancing after this many frame sets (0 = off)");
  s.add("pipeline.lost_heartbeat_ms", &lost_heartbeat_ms, 10, 10000, "ms", "publish a lost pose when no frame set arrived for this long");
}

void RealtimeConfig::register_into(ConfigSchema& s) {
  s.add("realtime.enabled", &enabled, "real-time scheduling of the I/O threads (needs LimitRTPRIO or CAP_SYS_NICE)");
  s.add("realtime.io_priority", &io_priority, 1, 99, "", "SCHED_FIFO priority of the publish thread");
  s.add("realtime.io_cpus", &io_cpus, 0, 1023, 0, 1024, "", "CPUs of the I/O threads; empty = any");
  s.add("realtime.compute_cpus", &compute_cpus, 0, 1023, 0, 1024, "", "CPUs of the compute threads; empty = any");
  s.add("realtime.lock_memory", &lock_memory, "mlockall so page faults never stall a real-time thread");
}

}  // namespace headtrack
