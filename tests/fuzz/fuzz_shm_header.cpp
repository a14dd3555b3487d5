// libFuzzer: the shared-memory reader's header validation and slot reads over arbitrary bytes
// (what a reader finds in a corrupt or foreign /dev/shm object).
#include <cstdint>
#include <cstring>
#include <vector>

#include "io/shm/headtrack_shm.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size < sizeof(ht_shm_header)) return 0;
  // 8-byte aligned copy, as mmap would give.
  std::vector<uint64_t> mem((size + 7) / 8, 0);
  std::memcpy(mem.data(), data, size);
  auto* h = reinterpret_cast<ht_shm_header*>(mem.data());
  if (ht_shm_validate_header(h, size) != HT_SHM_OK) return 0;
  ht_shm_reader r{};
  r.header = h;
  r.size = size;
  r.capacity = h->capacity;
  r.slots = reinterpret_cast<ht_shm_slot*>(reinterpret_cast<uint8_t*>(mem.data()) + sizeof(ht_shm_header));
  r.writer_pid = h->writer_pid;
  r.generation = h->generation;
  ht_shm_pose pose;
  uint64_t missed = 0;
  for (int i = 0; i < 4; ++i) (void)ht_shm_read_next(&r, &pose, &missed);
  (void)ht_shm_read_latest(&r, &pose);
  return 0;
}
