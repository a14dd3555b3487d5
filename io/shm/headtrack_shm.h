/* headtrack shared-memory pose ring (docs/protocol.md section 3): layout and a dependency-free
 * reader. C99 and C++ compatible; include it as is. The headtrack writer (io/shm/shm_output.cpp)
 * uses these same structs, so the layout cannot drift between writer and readers.
 *
 * C users: compile with _POSIX_C_SOURCE >= 200809L (or _GNU_SOURCE) defined before any include,
 * since the reader needs shm_open, clock_gettime, kill and nanosleep. Atomics are GCC/Clang
 * __atomic builtins, which work on plain integers from both C and C++.
 *
 * Memory orders (one writer, any number of readers, the writer never waits for readers):
 *   writer, pose n into slot n % capacity:
 *     slot.seq = 2n+1 (relaxed); release fence; payload words (relaxed stores);
 *     slot.seq = 2n+2 (release); header.write_index = n+1 (release); heartbeat (relaxed).
 *   reader: s1 = slot.seq (acquire); payload words (relaxed loads); acquire fence;
 *     s2 = slot.seq (relaxed); the copy is whole iff s1 == s2 == 2n+2.
 *   The payload is copied as 64-bit relaxed atomics, so there is no formal data race either. */
#ifndef HEADTRACK_SHM_H
#define HEADTRACK_SHM_H

#include <errno.h>
#include <fcntl.h>
#include <signal.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <sys/types.h>
#include <time.h>
#include <unistd.h>

#ifdef __cplusplus
/* The functions below are C; C++ builds with -Wold-style-cast must not reject them. */
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wold-style-cast"
extern "C" {
#endif

#if defined(__cplusplus)
#define HT_SHM_STATIC_ASSERT(cond, tag) static_assert(cond, #tag)
#elif defined(__STDC_VERSION__) && __STDC_VERSION__ >= 201112L
#define HT_SHM_STATIC_ASSERT(cond, tag) _Static_assert(cond, #tag)
#else /* C99: a negative array size fails the build */
#define HT_SHM_STATIC_ASSERT(cond, tag) typedef char ht_shm_assert_##tag[(cond) ? 1 : -1]
#endif

#define HT_SHM_MAGIC 0x314D48534B525448ull /* "HTRKSHM1" as little-endian bytes */
#define HT_SHM_VERSION 1u
#define HT_SHM_MAX_CAPACITY (1u << 20)
#define HT_SHM_NAME_MAX 255 /* NAME_MAX for a /dev/shm entry, without the leading '/' */
#define HT_SHM_MODE 0640    /* owner writes, group reads: give readers the daemon's group */

/* PublishedPose, fixed width, host byte order. Offsets in bytes. */
typedef struct ht_shm_pose {
  uint64_t sequence;                    /*   0 +1 per published pose from daemon start */
  int64_t frame_set;                    /*   8 synchronised frame set (trigger count) */
  int64_t t_mid_exposure_realtime_ns;   /*  16 CLOCK_REALTIME, mid-exposure */
  int64_t t_mid_exposure_monotonic_ns;  /*  24 CLOCK_MONOTONIC, mid-exposure */
  int64_t t_publish_realtime_ns;        /*  32 */
  int64_t t_publish_monotonic_ns;       /*  40 */
  double q[4];                          /*  48 rotation quaternion w, x, y, z */
  double t_mm[3];                       /*  80 translation x, y, z [mm] */
  float covariance_diag[6];             /* 104 rx ry rz [rad^2], tx ty tz [mm^2] */
  float rms_px;                         /* 128 */
  uint32_t flags;                       /* 132 PoseFlag bits (docs/protocol.md section 8) */
  uint32_t reference_id;                /* 136 */
  int32_t landmarks;                    /* 140 */
  int32_t inliers;                      /* 144 */
  uint8_t status;                       /* 148 0 ok, 1 suspect, 2 lost */
  uint8_t frame;                        /* 149 0 tracker, 1 scanner */
  uint8_t reserved[2];                  /* 150 zero */
} ht_shm_pose;                          /* 152 */

typedef struct ht_shm_slot {
  uint64_t seq;         /*   0 seqlock: 2n+1 while pose n is written, 2n+2 once complete */
  uint64_t reserved0;   /*   8 zero */
  ht_shm_pose pose;     /*  16 */
  uint8_t reserved1[24];/* 168 zero; pads the slot to three 64-byte cache lines */
} ht_shm_slot;          /* 192 */

typedef struct ht_shm_header {
  uint64_t magic;                  /*   0 HT_SHM_MAGIC, stored last (release) at init */
  uint32_t version;                /*   8 HT_SHM_VERSION */
  uint32_t header_size;            /*  12 sizeof(ht_shm_header) = 128 */
  uint32_t slot_size;              /*  16 sizeof(ht_shm_slot) = 192 */
  uint32_t capacity;               /*  20 slots */
  uint64_t total_size;             /*  24 header_size + capacity * slot_size */
  int32_t writer_pid;              /*  32 */
  uint32_t reserved0;              /*  36 */
  uint64_t generation;             /*  40 nonzero, new for every writer start */
  int64_t heartbeat_monotonic_ns;  /*  48 CLOCK_MONOTONIC, every publish and every ~100 ms */
  int64_t reserved1;               /*  56 */
  uint64_t write_index;            /*  64 poses completely written since the writer started */
  uint8_t reserved2[56];           /*  72 */
} ht_shm_header;                   /* 128; slot i starts at 128 + i * 192 */

HT_SHM_STATIC_ASSERT(sizeof(ht_shm_pose) == 152 && sizeof(ht_shm_pose) % 8 == 0, pose_size);
HT_SHM_STATIC_ASSERT(offsetof(ht_shm_pose, q) == 48, pose_q);
HT_SHM_STATIC_ASSERT(offsetof(ht_shm_pose, covariance_diag) == 104, pose_cov);
HT_SHM_STATIC_ASSERT(offsetof(ht_shm_pose, status) == 148, pose_status);
HT_SHM_STATIC_ASSERT(sizeof(ht_shm_slot) == 192, slot_size);
HT_SHM_STATIC_ASSERT(offsetof(ht_shm_slot, pose) == 16, slot_pose);
HT_SHM_STATIC_ASSERT(sizeof(ht_shm_header) == 128, header_size);
HT_SHM_STATIC_ASSERT(offsetof(ht_shm_header, write_index) == 64, header_write_index);

/* Result codes. Negative = error, ht_shm_strerror() describes them. */
enum {
  HT_SHM_OK = 0,
  HT_SHM_NO_DATA = 1,           /* nothing new yet */
  HT_SHM_E_NAME = -1,           /* name is not "/" + 1..255 characters without another '/' */
  HT_SHM_E_OPEN = -2,           /* shm_open/fstat/mmap failed: see errno */
  HT_SHM_E_FORMAT = -3,         /* not a headtrack ring, other version, or inconsistent sizes */
  HT_SHM_E_NOT_READY = -4,      /* object exists but the writer has not initialised it yet */
  HT_SHM_E_BUSY = -5,           /* torn reads on every retry (should not happen) */
  HT_SHM_E_RESTARTED = -6,      /* a new writer took over: reopen by name */
  HT_SHM_E_DEAD = -7            /* heartbeat too old or writer process gone */
};

static inline const char* ht_shm_strerror(int code) {
  switch (code) {
    case HT_SHM_OK: return "ok";
    case HT_SHM_NO_DATA: return "no new pose";
    case HT_SHM_E_NAME: return "invalid shared-memory name (must be '/' followed by 1-255 characters, no further '/')";
    case HT_SHM_E_OPEN: return "cannot open or map the shared-memory object";
    case HT_SHM_E_FORMAT: return "not a headtrack pose ring of this version (bad magic, version or sizes)";
    case HT_SHM_E_NOT_READY: return "shared-memory object not initialised by its writer yet";
    case HT_SHM_E_BUSY: return "pose slot kept changing while read";
    case HT_SHM_E_RESTARTED: return "writer restarted: reopen the ring";
    case HT_SHM_E_DEAD: return "writer is dead (heartbeat stale or process gone)";
    default: return "unknown headtrack shm error";
  }
}

static inline int ht_shm_valid_name(const char* name) {
  size_t n;
  if (name == NULL || name[0] != '/') return 0;
  n = strlen(name);
  if (n < 2 || n > HT_SHM_NAME_MAX + 1) return 0;
  return strchr(name + 1, '/') == NULL;
}

static inline int64_t ht_shm_monotonic_ns(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (int64_t)ts.tv_sec * 1000000000 + ts.tv_nsec;
}

/* Checks a header copy against the mapped size: everything a reader relies on before it
 * touches a slot. Pure function of the bytes, so it is also the fuzz target for the reader. */
static inline int ht_shm_validate_header(const ht_shm_header* h, uint64_t mapped_size) {
  if (mapped_size < sizeof(ht_shm_header)) return HT_SHM_E_FORMAT;
  if (h->magic == 0) return HT_SHM_E_NOT_READY;
  if (h->magic != HT_SHM_MAGIC || h->version != HT_SHM_VERSION) return HT_SHM_E_FORMAT;
  if (h->header_size != sizeof(ht_shm_header) || h->slot_size != sizeof(ht_shm_slot)) return HT_SHM_E_FORMAT;
  if (h->capacity < 1 || h->capacity > HT_SHM_MAX_CAPACITY) return HT_SHM_E_FORMAT;
  if (h->total_size != (uint64_t)h->header_size + (uint64_t)h->capacity * h->slot_size) return HT_SHM_E_FORMAT;
  if (h->total_size > mapped_size) return HT_SHM_E_FORMAT;
  if (h->generation == 0) return HT_SHM_E_FORMAT;
  return HT_SHM_OK;
}

/* Word-wise relaxed atomic copies of a pose (152 bytes = 19 words): see the memory orders above.
 * The words go through a local array and memcpy so no double/float is accessed as uint64_t
 * (strict aliasing); the mapped slot itself is only ever accessed as 64-bit words. */
#define HT_SHM_POSE_WORDS (sizeof(ht_shm_pose) / 8)
static inline void ht_shm__load_pose(const ht_shm_pose* src, ht_shm_pose* dst) {
  const uint64_t* s = (const uint64_t*)(const void*)src;
  uint64_t w[HT_SHM_POSE_WORDS];
  size_t i;
  for (i = 0; i < HT_SHM_POSE_WORDS; ++i) w[i] = __atomic_load_n(&s[i], __ATOMIC_RELAXED);
  memcpy(dst, w, sizeof(w));
}
static inline void ht_shm__store_pose(ht_shm_pose* dst, const ht_shm_pose* src) {
  uint64_t* d = (uint64_t*)(void*)dst;
  uint64_t w[HT_SHM_POSE_WORDS];
  size_t i;
  memcpy(w, src, sizeof(w));
  for (i = 0; i < HT_SHM_POSE_WORDS; ++i) __atomic_store_n(&d[i], w[i], __ATOMIC_RELAXED);
}

typedef struct ht_shm_reader {
  int fd;
  void* base;
  size_t size;
  const ht_shm_header* header;
  const ht_shm_slot* slots;
  uint32_t capacity;
  int32_t writer_pid;       /* as seen at open; a change means a new writer */
  uint64_t generation;
  uint64_t next_index;      /* write index of the next pose read_next returns */
} ht_shm_reader;

typedef struct ht_shm_status {
  int32_t writer_pid;
  int writer_alive;           /* kill(pid, 0) succeeded or was refused with EPERM */
  int64_t heartbeat_age_ns;   /* now - heartbeat, CLOCK_MONOTONIC */
  uint64_t write_index;
  uint64_t next_index;
  uint32_t capacity;
  int restarted;              /* generation or pid differs from the one opened */
} ht_shm_status;

static inline void ht_shm_close(ht_shm_reader* r) {
  if (r->base != NULL && r->base != MAP_FAILED) munmap(r->base, r->size);
  if (r->fd >= 0) close(r->fd);
  memset(r, 0, sizeof(*r));
  r->fd = -1;
}

/* Opens and maps the ring read-only; positions the reader after the newest pose. */
static inline int ht_shm_open(ht_shm_reader* r, const char* name) {
  struct stat st;
  ht_shm_header h;
  int rc;
  memset(r, 0, sizeof(*r));
  r->fd = -1;
  if (!ht_shm_valid_name(name)) return HT_SHM_E_NAME;
  r->fd = shm_open(name, O_RDONLY, 0);
  if (r->fd < 0) return HT_SHM_E_OPEN;
  if (fstat(r->fd, &st) != 0) { rc = HT_SHM_E_OPEN; goto fail; }
  if ((uint64_t)st.st_size < sizeof(ht_shm_header)) { rc = HT_SHM_E_NOT_READY; goto fail; }
  r->size = (size_t)st.st_size;
  r->base = mmap(NULL, r->size, PROT_READ, MAP_SHARED, r->fd, 0);
  if (r->base == MAP_FAILED) { r->base = NULL; rc = HT_SHM_E_OPEN; goto fail; }
  r->header = (const ht_shm_header*)r->base;
  /* magic is stored last with release: once seen, the rest of the header is initialised. */
  h.magic = __atomic_load_n(&r->header->magic, __ATOMIC_ACQUIRE);
  h.version = r->header->version;
  h.header_size = r->header->header_size;
  h.slot_size = r->header->slot_size;
  h.capacity = r->header->capacity;
  h.total_size = r->header->total_size;
  h.generation = __atomic_load_n(&r->header->generation, __ATOMIC_RELAXED);
  rc = ht_shm_validate_header(&h, (uint64_t)r->size);
  if (rc != HT_SHM_OK) goto fail;
  r->slots = (const ht_shm_slot*)(const void*)((const char*)r->base + h.header_size);
  r->capacity = h.capacity;
  r->generation = h.generation;
  r->writer_pid = __atomic_load_n(&r->header->writer_pid, __ATOMIC_RELAXED);
  r->next_index = __atomic_load_n(&r->header->write_index, __ATOMIC_ACQUIRE);
  return HT_SHM_OK;
fail:
  {
    int saved = errno;
    ht_shm_close(r);
    errno = saved;
  }
  return rc;
}

static inline int ht_shm__restarted(const ht_shm_reader* r) {
  return __atomic_load_n(&r->header->generation, __ATOMIC_RELAXED) != r->generation ||
         __atomic_load_n(&r->header->writer_pid, __ATOMIC_RELAXED) != r->writer_pid;
}

/* Seqlock read of pose `index`. 0 = copied, 1 = overwritten by a newer pose, -1 = not written,
 * 2 = the writer held the slot during every try. */
static inline int ht_shm__read_index(const ht_shm_reader* r, uint64_t index, ht_shm_pose* out) {
  const ht_shm_slot* slot = &r->slots[index % r->capacity];
  const uint64_t expected = 2 * index + 2;
  int tries;
  for (tries = 0; tries < 64; ++tries) {
    uint64_t s1 = __atomic_load_n(&slot->seq, __ATOMIC_ACQUIRE);
    uint64_t s2;
    if (s1 > expected) return 1;
    if (s1 < expected - 1) return -1;
    if (s1 == expected - 1) continue; /* the writer is filling this very pose: retry */
    ht_shm__load_pose(&slot->pose, out);
    __atomic_thread_fence(__ATOMIC_ACQUIRE);
    s2 = __atomic_load_n(&slot->seq, __ATOMIC_RELAXED);
    if (s2 == s1) return 0;
    /* torn: the writer lapped the ring while we copied; the next pass reports the overrun */
  }
  return 2;
}

/* Copies the newest pose and positions the reader after it. */
static inline int ht_shm_read_latest(ht_shm_reader* r, ht_shm_pose* out) {
  int pass;
  if (ht_shm__restarted(r)) return HT_SHM_E_RESTARTED;
  for (pass = 0; pass < 16; ++pass) {
    uint64_t w = __atomic_load_n(&r->header->write_index, __ATOMIC_ACQUIRE);
    int rc;
    if (w == 0) return HT_SHM_NO_DATA;
    rc = ht_shm__read_index(r, w - 1, out);
    if (rc == 0) { r->next_index = w; return HT_SHM_OK; }
    if (rc < 0) return HT_SHM_E_FORMAT; /* write_index ahead of its slot: not our writer */
    /* 1: lapped while copying, 2: slot stayed busy: look at the new newest pose */
  }
  return HT_SHM_E_BUSY;
}

/* Copies the next pose in order. *missed (may be NULL) receives how many poses were overwritten
 * before this reader got to them (0 normally); the reader then continues with the oldest pose
 * still in the ring. */
static inline int ht_shm_read_next(ht_shm_reader* r, ht_shm_pose* out, uint64_t* missed) {
  uint64_t lost = 0;
  int pass;
  if (missed != NULL) *missed = 0;
  if (ht_shm__restarted(r)) return HT_SHM_E_RESTARTED;
  for (pass = 0; pass < 16; ++pass) {
    uint64_t w = __atomic_load_n(&r->header->write_index, __ATOMIC_ACQUIRE);
    int rc;
    if (r->next_index > w) return HT_SHM_E_RESTARTED; /* index went backwards */
    if (r->next_index == w) { if (missed != NULL) *missed = lost; return HT_SHM_NO_DATA; }
    if (w - r->next_index >= r->capacity) {
      /* The slot the writer fills next is (w % capacity): skip it as well, it is the oldest. */
      uint64_t oldest = w - r->capacity + 1;
      lost += oldest - r->next_index;
      r->next_index = oldest;
    }
    rc = ht_shm__read_index(r, r->next_index, out);
    if (rc == 0) {
      r->next_index += 1;
      if (missed != NULL) *missed = lost;
      return HT_SHM_OK;
    }
    if (rc < 0) return HT_SHM_E_FORMAT;
    if (rc == 2) continue; /* still being written (writer preempted mid-copy): try again */
    /* overwritten between our index check and the copy: count it and look again */
    lost += 1;
    r->next_index += 1;
  }
  if (missed != NULL) *missed = lost;
  return HT_SHM_E_BUSY;
}

/* Writer liveness. Returns HT_SHM_OK, HT_SHM_E_RESTARTED, or HT_SHM_E_DEAD when the heartbeat is
 * older than stale_ns or the writer pid is gone (the pid test assumes reader and writer share a
 * pid namespace; pass check_pid = 0 otherwise). */
static inline int ht_shm_get_status(const ht_shm_reader* r, int64_t stale_ns, int check_pid,
                                    ht_shm_status* st) {
  ht_shm_status s;
  memset(&s, 0, sizeof(s));
  s.writer_pid = __atomic_load_n(&r->header->writer_pid, __ATOMIC_RELAXED);
  s.heartbeat_age_ns =
      ht_shm_monotonic_ns() - __atomic_load_n(&r->header->heartbeat_monotonic_ns, __ATOMIC_RELAXED);
  s.write_index = __atomic_load_n(&r->header->write_index, __ATOMIC_ACQUIRE);
  s.next_index = r->next_index;
  s.capacity = r->capacity;
  s.restarted = ht_shm__restarted(r);
  s.writer_alive = s.writer_pid > 0 && (kill(s.writer_pid, 0) == 0 || errno == EPERM);
  if (st != NULL) *st = s;
  if (s.restarted) return HT_SHM_E_RESTARTED;
  if (s.heartbeat_age_ns > stale_ns || (check_pid && !s.writer_alive)) return HT_SHM_E_DEAD;
  return HT_SHM_OK;
}

#ifdef __cplusplus
}
#pragma GCC diagnostic pop
#endif

#endif /* HEADTRACK_SHM_H */
