// A reader written from docs/protocol.md section 3 alone: raw offsets, no io/shm headers, so a
// layout change that the document does not follow fails this test.
#include "doc_reader.hpp"

#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cstring>

namespace {
template <typename T>
T at(const unsigned char* base, size_t off) {
  T v;
  std::memcpy(&v, base + off, sizeof(T));
  return v;
}
uint64_t load_u64(const unsigned char* base, size_t off) {
  return __atomic_load_n(reinterpret_cast<const uint64_t*>(static_cast<const void*>(base + off)), __ATOMIC_ACQUIRE);
}
}  // namespace

std::string doc_read_latest(const char* name, DocPose& out) {
  const int fd = shm_open(name, O_RDONLY, 0);
  if (fd < 0) return "shm_open failed";
  struct stat st {};
  fstat(fd, &st);
  const size_t size = static_cast<size_t>(st.st_size);
  void* m = mmap(nullptr, size, PROT_READ, MAP_SHARED, fd, 0);
  close(fd);
  if (m == MAP_FAILED) return "mmap failed";
  const auto* b = static_cast<const unsigned char*>(m);
  std::string err;
  // Header: magic "HTRKSHM1" at 0, version u32 at 8, header size u32 at 12, slot size u32 at 16,
  // capacity u32 at 20, total size u64 at 24, pid i32 at 32, generation u64 at 40,
  // heartbeat i64 at 48, write index u64 at 64.
  if (std::memcmp(b, "HTRKSHM1", 8) != 0) err = "bad magic";
  else if (at<uint32_t>(b, 8) != 1) err = "bad version";
  else if (at<uint32_t>(b, 12) != 128 || at<uint32_t>(b, 16) != 192) err = "bad sizes";
  else if (at<uint64_t>(b, 24) != 128 + uint64_t{at<uint32_t>(b, 20)} * 192 || at<uint64_t>(b, 24) > size) err = "bad total";
  if (err.empty()) {
    const uint32_t capacity = at<uint32_t>(b, 20);
    out.writer_pid = at<int32_t>(b, 32);
    out.heartbeat_ns = at<int64_t>(b, 48);
    const uint64_t w = load_u64(b, 64);
    if (w == 0) {
      err = "empty";
    } else {
      const uint64_t n = w - 1;
      const size_t slot = 128 + static_cast<size_t>(n % capacity) * 192;
      for (int tries = 0; tries < 100; ++tries) {
        const uint64_t s1 = load_u64(b, slot);
        unsigned char copy[152];
        std::memcpy(copy, b + slot + 16, sizeof(copy));  // the test's writer is idle here
        const uint64_t s2 = load_u64(b, slot);
        if (s1 != 2 * n + 2 || s1 != s2) continue;
        out.sequence = at<uint64_t>(copy, 0);
        out.frame_set = at<int64_t>(copy, 8);
        out.t_mid_exposure_realtime_ns = at<int64_t>(copy, 16);
        out.t_mid_exposure_monotonic_ns = at<int64_t>(copy, 24);
        out.t_publish_realtime_ns = at<int64_t>(copy, 32);
        out.t_publish_monotonic_ns = at<int64_t>(copy, 40);
        for (int i = 0; i < 4; ++i) out.q_wxyz[i] = at<double>(copy, 48 + 8 * static_cast<size_t>(i));
        for (int i = 0; i < 3; ++i) out.t_mm[i] = at<double>(copy, 80 + 8 * static_cast<size_t>(i));
        for (int i = 0; i < 6; ++i) out.covariance_diag[i] = at<float>(copy, 104 + 4 * static_cast<size_t>(i));
        out.rms_px = at<float>(copy, 128);
        out.flags = at<uint32_t>(copy, 132);
        out.reference_id = at<uint32_t>(copy, 136);
        out.landmarks = at<int32_t>(copy, 140);
        out.inliers = at<int32_t>(copy, 144);
        out.status = copy[148];
        out.frame = copy[149];
        munmap(m, size);
        return {};
      }
      err = "slot never consistent";
    }
  }
  munmap(m, size);
  return err;
}
