#include "daemon/pipeline/realtime.hpp"

#include <pthread.h>
#include <sched.h>
#include <sys/mman.h>

#include <cerrno>
#include <cstring>

namespace headtrack {

std::string place_current_thread(const RealtimeConfig& config, ThreadRole role, const char* name) {
  pthread_setname_np(pthread_self(), name);  // at most 15 characters, truncated otherwise
  if (!config.enabled) return {};
  std::string problems;
  const auto& cpus = role == ThreadRole::io ? config.io_cpus : config.compute_cpus;
  if (!cpus.empty()) {
    cpu_set_t set;
    CPU_ZERO(&set);
    for (double c : cpus) CPU_SET(static_cast<int>(c), &set);
    if (const int e = pthread_setaffinity_np(pthread_self(), sizeof set, &set); e != 0)
      problems += std::string("CPU affinity: ") + std::strerror(e);
  }
  if (role == ThreadRole::io) {
    sched_param p{};
    p.sched_priority = config.io_priority;
    // SCHED_RESET_ON_FORK: children of a real-time thread start at normal priority.
    if (const int e = pthread_setschedparam(pthread_self(), SCHED_FIFO | SCHED_RESET_ON_FORK, &p);
        e != 0)
      problems += (problems.empty() ? "" : "; ") + std::string("SCHED_FIFO ") +
                  std::to_string(config.io_priority) + ": " + std::strerror(e);
  }
  return problems;
}

std::string lock_process_memory(const RealtimeConfig& config) {
  if (!config.enabled || !config.lock_memory) return {};
  if (mlockall(MCL_CURRENT | MCL_FUTURE) != 0)
    return std::string("mlockall: ") + std::strerror(errno);
  return {};
}

}  // namespace headtrack
