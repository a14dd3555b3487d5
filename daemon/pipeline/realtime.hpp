// Thread placement for the pipeline's roles. Failures (no permission) are reported once by the
// caller as a warning; the daemon then runs at normal priority.
#pragma once

#include <string>
#include <vector>

#include "daemon/pipeline/pipeline_config.hpp"

namespace headtrack {

enum class ThreadRole { io, compute };

// Applies the configuration to the calling thread and names it (visible in top -H, gdb).
// Returns "" on success, else what failed ("SCHED_FIFO 50: Operation not permitted").
std::string place_current_thread(const RealtimeConfig& config, ThreadRole role, const char* name);
// mlockall when configured; "" on success or when not configured.
std::string lock_process_memory(const RealtimeConfig& config);

}  // namespace headtrack
