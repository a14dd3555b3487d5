/* Example consumer of the headtrack shared-memory pose ring (docs/protocol.md section 3):
 * follows the ring and prints every pose. Plain C99, POSIX only.
 *   headtrack-shm-example [/headtrack [count]] */
#define _POSIX_C_SOURCE 200809L
#include <stdio.h>
#include <stdlib.h>

#include "io/shm/headtrack_shm.h"

static const char* status_name(uint8_t s) {
  return s == 0 ? "ok" : s == 1 ? "suspect" : "lost";
}

int main(int argc, char** argv) {
  const char* name = argc > 1 ? argv[1] : "/headtrack";
  long count = argc > 2 ? strtol(argv[2], NULL, 10) : -1;
  const int64_t stale_ns = 2000000000; /* writer considered dead after 2 s without heartbeat */
  const struct timespec poll_period = {0, 500000}; /* 0.5 ms: poses come at <= 100 Hz */
  ht_shm_reader reader;
  ht_shm_pose pose = {0};
  uint64_t missed_total = 0;
  int rc = ht_shm_open(&reader, name);
  if (rc != HT_SHM_OK) {
    fprintf(stderr, "%s: %s\n", name, ht_shm_strerror(rc));
    return 1;
  }
  printf("# %s: capacity %u, writer pid %d\n", name, (unsigned)reader.capacity, (int)reader.writer_pid);
  while (count != 0) {
    uint64_t missed = 0;
    rc = ht_shm_read_next(&reader, &pose, &missed);
    missed_total += missed;
    if (missed > 0) printf("# missed %llu poses (reader too slow)\n", (unsigned long long)missed);
    if (rc == HT_SHM_OK) {
      printf("%llu %lld %s q=[%.6f %.6f %.6f %.6f] t_mm=[%.3f %.3f %.3f] inliers=%d\n",
             (unsigned long long)pose.sequence, (long long)pose.t_mid_exposure_realtime_ns,
             status_name(pose.status), pose.q[0], pose.q[1], pose.q[2], pose.q[3], pose.t_mm[0],
             pose.t_mm[1], pose.t_mm[2], (int)pose.inliers);
      if (count > 0) --count;
      continue;
    }
    if (rc == HT_SHM_NO_DATA) {
      rc = ht_shm_get_status(&reader, stale_ns, 1, NULL);
      if (rc == HT_SHM_OK) {
        nanosleep(&poll_period, NULL);
        continue;
      }
    }
    if (rc == HT_SHM_E_RESTARTED) { /* a new writer: reopen and continue from its newest pose */
      ht_shm_close(&reader);
      rc = ht_shm_open(&reader, name);
      if (rc == HT_SHM_OK) continue;
    }
    fprintf(stderr, "%s: %s (missed %llu in total)\n", name, ht_shm_strerror(rc),
            (unsigned long long)missed_total);
    ht_shm_close(&reader);
    return 2;
  }
  ht_shm_close(&reader);
  return 0;
}
