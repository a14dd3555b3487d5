/* Compiles io/shm/headtrack_shm.h as C99 and gives the C++ test a C reader to call. */
#define _POSIX_C_SOURCE 200809L
#include "io/shm/headtrack_shm.h"

int headtrack_shm_c_read_latest(const char* name, uint64_t* sequence, double* tx_mm) {
  ht_shm_reader r;
  ht_shm_pose pose;
  int rc = ht_shm_open(&r, name);
  if (rc != HT_SHM_OK) return rc;
  rc = ht_shm_read_latest(&r, &pose);
  if (rc == HT_SHM_OK) {
    *sequence = pose.sequence;
    *tx_mm = pose.t_mm[0];
  }
  ht_shm_close(&r);
  return rc;
}
