// Shared-memory pose ring writer: creation, stale-object takeover, seqlock publish, heartbeat.
#include "io/shm/shm_output.hpp"

#include <fcntl.h>
#include <signal.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstring>

namespace headtrack {

ht_shm_pose to_shm_pose(const PublishedPose& p) {
  ht_shm_pose r{};
  r.sequence = p.sequence;
  r.frame_set = p.frame_set;
  r.t_mid_exposure_realtime_ns = p.t_mid_exposure_realtime_ns;
  r.t_mid_exposure_monotonic_ns = p.t_mid_exposure_monotonic_ns;
  r.t_publish_realtime_ns = p.t_publish_realtime_ns;
  r.t_publish_monotonic_ns = p.t_publish_monotonic_ns;
  r.q[0] = p.q.w();
  r.q[1] = p.q.x();
  r.q[2] = p.q.y();
  r.q[3] = p.q.z();
  for (int i = 0; i < 3; ++i) r.t_mm[i] = p.t_mm[i];
  for (size_t i = 0; i < 6; ++i) r.covariance_diag[i] = p.covariance_diag[i];
  r.rms_px = p.rms_px;
  r.flags = p.flags;
  r.reference_id = p.reference_id;
  r.landmarks = p.landmarks;
  r.inliers = p.inliers;
  r.status = static_cast<uint8_t>(p.status);
  r.frame = static_cast<uint8_t>(p.frame);
  return r;
}

PublishedPose from_shm_pose(const ht_shm_pose& r) {
  PublishedPose p;
  p.sequence = r.sequence;
  p.frame_set = r.frame_set;
  p.t_mid_exposure_realtime_ns = r.t_mid_exposure_realtime_ns;
  p.t_mid_exposure_monotonic_ns = r.t_mid_exposure_monotonic_ns;
  p.t_publish_realtime_ns = r.t_publish_realtime_ns;
  p.t_publish_monotonic_ns = r.t_publish_monotonic_ns;
  p.q = Eigen::Quaterniond(r.q[0], r.q[1], r.q[2], r.q[3]);
  p.t_mm = Eigen::Vector3d(r.t_mm[0], r.t_mm[1], r.t_mm[2]);
  for (size_t i = 0; i < 6; ++i) p.covariance_diag[i] = r.covariance_diag[i];
  p.rms_px = r.rms_px;
  p.flags = r.flags;
  p.reference_id = r.reference_id;
  p.landmarks = r.landmarks;
  p.inliers = r.inliers;
  // Unknown codes from a newer writer read as lost: never present an unvalidated pose as ok.
  p.status = r.status <= static_cast<uint8_t>(PoseStatus::lost) ? static_cast<PoseStatus>(r.status)
                                                                 : PoseStatus::lost;
  p.frame = r.frame == 1 ? PoseFrame::scanner : PoseFrame::tracker;
  return p;
}

namespace {

std::string errno_text() { return std::strerror(errno); }

bool pid_alive(int32_t pid) { return pid > 0 && (::kill(pid, 0) == 0 || errno == EPERM); }

enum class Existing { absent, stale, live, foreign };

// Looks at an object that already has our name. Only a headtrack ring whose writer is gone (or
// never finished initialising it) may be taken over; anything else is left untouched.
Existing inspect_existing(const std::string& name, int64_t stale_after_ns, std::string& why) {
  int fd = ::shm_open(name.c_str(), O_RDONLY, 0);
  if (fd < 0) return errno == ENOENT ? Existing::absent : Existing::foreign;
  struct stat st {};
  Existing verdict = Existing::stale;
  if (::fstat(fd, &st) == 0 && static_cast<uint64_t>(st.st_size) >= sizeof(ht_shm_header)) {
    void* m = ::mmap(nullptr, sizeof(ht_shm_header), PROT_READ, MAP_SHARED, fd, 0);
    if (m != MAP_FAILED) {
      const auto* h = static_cast<const ht_shm_header*>(m);
      const uint64_t magic = __atomic_load_n(&h->magic, __ATOMIC_ACQUIRE);
      const int32_t pid = __atomic_load_n(&h->writer_pid, __ATOMIC_RELAXED);
      const int64_t age = ht_shm_monotonic_ns() - __atomic_load_n(&h->heartbeat_monotonic_ns, __ATOMIC_RELAXED);
      if (magic != 0 && magic != HT_SHM_MAGIC) {
        verdict = Existing::foreign;
        why = "exists and is not a headtrack pose ring";
      } else if (magic == HT_SHM_MAGIC && pid_alive(pid) && age <= stale_after_ns) {
        verdict = Existing::live;
        why = "is in use by a live writer (pid " + std::to_string(pid) + ")";
      }
      ::munmap(m, sizeof(ht_shm_header));
    }
  }
  ::close(fd);
  return verdict;
}

}  // namespace

Result<std::unique_ptr<ShmPoseOutput>> ShmPoseOutput::create(const ShmOutputConfig& config) {
  return create(config, Options{});
}

Result<std::unique_ptr<ShmPoseOutput>> ShmPoseOutput::create(const ShmOutputConfig& config, Options options) {
  const std::string& name = config.name;
  if (!ht_shm_valid_name(name.c_str())) {
    return make_error("shm.name '" + name + "': " + ht_shm_strerror(HT_SHM_E_NAME));
  }
  if (config.capacity < 1 || static_cast<uint64_t>(config.capacity) > HT_SHM_MAX_CAPACITY) {
    return make_error("shm.capacity " + std::to_string(config.capacity) + " for '" + name +
                      "': must be 1.." + std::to_string(HT_SHM_MAX_CAPACITY));
  }
  std::unique_ptr<ShmPoseOutput> out(new ShmPoseOutput());
  out->name_ = name;
  out->options_ = options;
  out->capacity_ = static_cast<uint32_t>(config.capacity);

  // 0640: the daemon's group may read poses, nobody but the daemon writes (umask is bypassed
  // by the fchmod below so the mode does not depend on the service's UMask=).
  for (int attempt = 0; attempt < 2 && out->fd_ < 0; ++attempt) {
    out->fd_ = ::shm_open(name.c_str(), O_RDWR | O_CREAT | O_EXCL, HT_SHM_MODE);
    if (out->fd_ >= 0) break;
    if (errno != EEXIST) return make_error("shm '" + name + "': shm_open: " + errno_text());
    std::string why;
    switch (inspect_existing(name, options.stale_after_ns, why)) {
      case Existing::live:
      case Existing::foreign:
        return make_error("shm '" + name + "' " + why);
      case Existing::stale:
        // A crashed writer's ring. Unlinking (rather than shrinking the old object in place)
        // keeps readers that still map it from faulting: they see the dead pid and reopen.
        if (::shm_unlink(name.c_str()) != 0 && errno != ENOENT) {
          return make_error("shm '" + name + "': cannot remove stale object: " + errno_text());
        }
        out->took_over_ = true;
        break;
      case Existing::absent:
        break;
    }
  }
  if (out->fd_ < 0) return make_error("shm '" + name + "': another writer created it concurrently");

  const uint64_t total = sizeof(ht_shm_header) + uint64_t{out->capacity_} * sizeof(ht_shm_slot);
  if (::fchmod(out->fd_, HT_SHM_MODE) != 0 || ::ftruncate(out->fd_, static_cast<off_t>(total)) != 0) {
    const std::string err = errno_text();
    ::shm_unlink(name.c_str());
    return make_error("shm '" + name + "': cannot size to " + std::to_string(total) + " bytes: " + err);
  }
  out->size_ = total;
  out->base_ = ::mmap(nullptr, total, PROT_READ | PROT_WRITE, MAP_SHARED, out->fd_, 0);
  if (out->base_ == MAP_FAILED) {
    out->base_ = nullptr;
    const std::string err = errno_text();
    ::shm_unlink(name.c_str());
    return make_error("shm '" + name + "': mmap: " + err);
  }
  // Touch every page now so publish() never takes a page fault on the real-time thread.
  std::memset(out->base_, 0, total);
  out->header_ = static_cast<ht_shm_header*>(out->base_);
  out->slots_ = reinterpret_cast<ht_shm_slot*>(static_cast<char*>(out->base_) + sizeof(ht_shm_header));

  ht_shm_header* h = out->header_;
  h->version = HT_SHM_VERSION;
  h->header_size = sizeof(ht_shm_header);
  h->slot_size = sizeof(ht_shm_slot);
  h->capacity = out->capacity_;
  h->total_size = total;
  h->writer_pid = static_cast<int32_t>(::getpid());
  const auto now_rt = std::chrono::system_clock::now().time_since_epoch().count();
  h->generation = (static_cast<uint64_t>(now_rt) ^ (static_cast<uint64_t>(h->writer_pid) << 40)) | 1u;
  h->heartbeat_monotonic_ns = ht_shm_monotonic_ns();
  h->write_index = 0;
  // Magic last: a reader that sees it sees the whole header (acquire in ht_shm_open).
  __atomic_store_n(&h->magic, HT_SHM_MAGIC, __ATOMIC_RELEASE);

  out->heartbeat_ = std::thread([p = out.get()] { p->heartbeat_loop(); });
  return out;
}

ShmPoseOutput::~ShmPoseOutput() {
  {
    std::lock_guard lock(stop_mutex_);
    stop_ = true;
  }
  stop_cv_.notify_all();
  if (heartbeat_.joinable()) heartbeat_.join();
  if (header_ != nullptr) {
    // A zero heartbeat tells readers at once that this writer has stopped (clean shutdown).
    __atomic_store_n(&header_->heartbeat_monotonic_ns, int64_t{0}, __ATOMIC_RELEASE);
  }
  if (base_ != nullptr) ::munmap(base_, size_);
  if (fd_ >= 0) {
    // Unlink only if the name still refers to our object (a successor may have taken it over).
    struct stat mine {};
    struct stat now {};
    int cur = ::shm_open(name_.c_str(), O_RDONLY, 0);
    if (cur >= 0) {
      if (::fstat(fd_, &mine) == 0 && ::fstat(cur, &now) == 0 && mine.st_ino == now.st_ino &&
          mine.st_dev == now.st_dev) {
        ::shm_unlink(name_.c_str());
      }
      ::close(cur);
    }
    ::close(fd_);
  }
}

void ShmPoseOutput::publish(const PublishedPose& pose) {
  const ht_shm_pose record = to_shm_pose(pose);
  const uint64_t n = next_index_;
  ht_shm_slot* slot = &slots_[n % capacity_];
  __atomic_store_n(&slot->seq, 2 * n + 1, __ATOMIC_RELAXED);
  // Orders the odd sequence before the payload stores (Boehm, HPL-2012-68, writer side).
  __atomic_thread_fence(__ATOMIC_RELEASE);
  ht_shm__store_pose(&slot->pose, &record);
  __atomic_store_n(&slot->seq, 2 * n + 2, __ATOMIC_RELEASE);
  __atomic_store_n(&header_->write_index, n + 1, __ATOMIC_RELEASE);
  next_index_ = n + 1;
  touch();
  sent_.fetch_add(1, std::memory_order_relaxed);
}

void ShmPoseOutput::touch() {
  __atomic_store_n(&header_->heartbeat_monotonic_ns, ht_shm_monotonic_ns(), __ATOMIC_RELAXED);
}

void ShmPoseOutput::heartbeat_loop() {
  std::unique_lock lock(stop_mutex_);
  while (!stop_) {
    touch();
    stop_cv_.wait_for(lock, std::chrono::nanoseconds(options_.heartbeat_period_ns), [this] { return stop_; });
  }
}

OutputCounters ShmPoseOutput::counters() const {
  OutputCounters c;
  c.sent = sent_.load(std::memory_order_relaxed);
  return c;
}

Result<std::unique_ptr<PoseOutput>> make_shm_output(const ShmOutputConfig& config) {
  auto out = ShmPoseOutput::create(config);
  if (!out) return out.error();
  return std::unique_ptr<PoseOutput>(std::move(out.value()));
}

}  // namespace headtrack
