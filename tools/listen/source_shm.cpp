// headtrack-listen source "shm": follows the shared-memory pose ring (docs/protocol.md section 3).
#include <chrono>
#include <ctime>
#include <thread>

#include "io/shm/headtrack_shm.h"
#include "io/shm/shm_output.hpp"  // from_shm_pose
#include "tools/listen/pose_source.hpp"

namespace headtrack {
namespace {

constexpr int64_t kDeadAfterNs = 2'000'000'000;  // writer silent this long: the source has failed
// Readers cannot block on the ring (the writer never signals); poses come at <= 100 Hz, so a
// 0.2 ms poll adds at most 0.2 ms of latency at negligible CPU.
constexpr auto kPollPeriod = std::chrono::microseconds(200);

int64_t clock_ns(clockid_t id) {
  timespec ts{};
  clock_gettime(id, &ts);
  return int64_t{ts.tv_sec} * 1'000'000'000 + ts.tv_nsec;
}

class ShmSource final : public PoseSource {
 public:
  ShmSource(std::string name, ht_shm_reader reader) : name_(std::move(name)), reader_(reader) {}
  ~ShmSource() override { ht_shm_close(&reader_); }
  ShmSource(const ShmSource&) = delete;
  ShmSource& operator=(const ShmSource&) = delete;

  std::string describe() const override { return "shm " + name_; }
  SourceCounters counters() const override { return counters_; }

  Result<std::optional<ReceivedPose>> next(std::chrono::milliseconds timeout) override {
    const auto until = std::chrono::steady_clock::now() + timeout;
    for (;;) {
      ht_shm_pose record;
      uint64_t missed = 0;
      int rc = ht_shm_read_next(&reader_, &record, &missed);
      if (missed > 0) {
        counters_.overruns += missed;
        counters_.last_problem = "reader too slow: " + std::to_string(missed) + " poses overwritten";
      }
      if (rc == HT_SHM_OK) {
        dead_since_ns_ = 0;
        ReceivedPose r;
        r.pose = from_shm_pose(record);
        r.t_received_realtime_ns = clock_ns(CLOCK_REALTIME);
        r.t_received_monotonic_ns = clock_ns(CLOCK_MONOTONIC);
        ++counters_.received;
        return std::optional<ReceivedPose>(r);
      }
      if (rc == HT_SHM_NO_DATA) rc = ht_shm_get_status(&reader_, kDeadAfterNs / 4, 1, nullptr);
      if (rc == HT_SHM_E_RESTARTED || rc == HT_SHM_E_DEAD) {
        // A restarted writer replaces the object under the same name: reopen and resync.
        ht_shm_reader fresh;
        if (ht_shm_open(&fresh, name_.c_str()) == HT_SHM_OK &&
            (fresh.generation != reader_.generation || fresh.writer_pid != reader_.writer_pid) &&
            ht_shm_get_status(&fresh, kDeadAfterNs / 4, 1, nullptr) == HT_SHM_OK) {
          ht_shm_close(&reader_);
          reader_ = fresh;
          counters_.last_problem = "writer restarted (pid " + std::to_string(reader_.writer_pid) + "): resynchronised";
          dead_since_ns_ = 0;
          continue;
        }
        if (fresh.fd >= 0) ht_shm_close(&fresh);
        const int64_t now = clock_ns(CLOCK_MONOTONIC);
        if (dead_since_ns_ == 0) dead_since_ns_ = now;
        counters_.last_problem = ht_shm_strerror(rc);
        if (now - dead_since_ns_ > kDeadAfterNs) {
          return make_error("shm " + name_ + ": " + ht_shm_strerror(HT_SHM_E_DEAD) + " for more than 2 s");
        }
      } else if (rc < 0) {
        ++counters_.bad_input;
        return make_error("shm " + name_ + ": " + ht_shm_strerror(rc));
      } else {
        dead_since_ns_ = 0;
      }
      if (std::chrono::steady_clock::now() >= until) return std::optional<ReceivedPose>();
      std::this_thread::sleep_for(kPollPeriod);
    }
  }

 private:
  std::string name_;
  ht_shm_reader reader_;
  SourceCounters counters_;
  int64_t dead_since_ns_ = 0;
};

}  // namespace

Result<std::unique_ptr<PoseSource>> open_shm_source(const std::string& name) {
  ht_shm_reader reader;
  const int rc = ht_shm_open(&reader, name.c_str());
  if (rc != HT_SHM_OK) return make_error("shm '" + name + "': " + ht_shm_strerror(rc));
  return std::unique_ptr<PoseSource>(new ShmSource(name, reader));
}

}  // namespace headtrack
