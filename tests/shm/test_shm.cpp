// Shared-memory pose ring: documented layout, seqlock, overrun, dead/restarted writer, names.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <thread>
#include <vector>

#include "doc_reader.hpp"
#include "io/shm/shm_output.hpp"

extern "C" int headtrack_shm_c_read_latest(const char* name, uint64_t* sequence, double* tx_mm);

namespace headtrack {
namespace {

std::string unique_name(const char* tag) {
  return "/headtrack-test-" + std::string(tag) + "-" + std::to_string(::getpid());
}

ShmOutputConfig config(const std::string& name, int capacity) {
  ShmOutputConfig c;
  c.name = name;
  c.capacity = capacity;
  return c;
}

// Every field is a function of k, so a record mixed from two poses is detectable.
PublishedPose pattern_pose(uint64_t k) {
  PublishedPose p;
  p.sequence = k;
  p.frame_set = static_cast<int64_t>(k) * 3;
  p.t_mid_exposure_realtime_ns = 1'700'000'000'000'000'000 + static_cast<int64_t>(k);
  p.t_mid_exposure_monotonic_ns = static_cast<int64_t>(k) * 7;
  p.t_publish_realtime_ns = p.t_mid_exposure_realtime_ns + 5;
  p.t_publish_monotonic_ns = p.t_mid_exposure_monotonic_ns + 5;
  p.status = static_cast<PoseStatus>(k % 3);
  p.flags = static_cast<uint32_t>(k ^ 0xa5a5);
  p.reference_id = static_cast<uint32_t>(k / 2);
  p.frame = k % 2 ? PoseFrame::scanner : PoseFrame::tracker;
  p.landmarks = static_cast<int32_t>(k % 1000);
  p.inliers = static_cast<int32_t>(k % 997);
  p.rms_px = static_cast<float>(k % 1024) * 0.25f;
  for (size_t i = 0; i < 6; ++i) p.covariance_diag[i] = static_cast<float>((k + i) % 4096);
  p.q = Eigen::Quaterniond(static_cast<double>(k), 1.0 + k, 2.0 + k, 3.0 + k);  // not normalised: a pattern
  p.t_mm = Eigen::Vector3d(0.5 * k, -0.25 * k, k + 0.125);
  return p;
}

bool matches_pattern(const ht_shm_pose& r) {
  const PublishedPose e = pattern_pose(r.sequence);
  const ht_shm_pose x = to_shm_pose(e);
  return std::memcmp(&x, &r, sizeof(r)) == 0;
}

TEST(Shm, DocumentedLayoutReaderAgreesWithWriter) {
  const std::string name = unique_name("doc");
  auto out = ShmPoseOutput::create(config(name, 16));
  ASSERT_TRUE(out.ok()) << out.error().message;
  for (uint64_t k = 0; k < 21; ++k) (*out)->publish(pattern_pose(k));
  DocPose d;
  ASSERT_EQ(doc_read_latest(name.c_str(), d), "");
  const PublishedPose e = pattern_pose(20);
  EXPECT_EQ(d.sequence, 20u);
  EXPECT_EQ(d.frame_set, e.frame_set);
  EXPECT_EQ(d.t_mid_exposure_realtime_ns, e.t_mid_exposure_realtime_ns);
  EXPECT_EQ(d.t_mid_exposure_monotonic_ns, e.t_mid_exposure_monotonic_ns);
  EXPECT_EQ(d.t_publish_realtime_ns, e.t_publish_realtime_ns);
  EXPECT_EQ(d.t_publish_monotonic_ns, e.t_publish_monotonic_ns);
  EXPECT_EQ(d.q_wxyz[0], e.q.w());
  EXPECT_EQ(d.q_wxyz[1], e.q.x());
  EXPECT_EQ(d.q_wxyz[2], e.q.y());
  EXPECT_EQ(d.q_wxyz[3], e.q.z());
  for (int i = 0; i < 3; ++i) EXPECT_EQ(d.t_mm[i], e.t_mm[i]);
  for (size_t i = 0; i < 6; ++i) EXPECT_EQ(d.covariance_diag[i], e.covariance_diag[i]);
  EXPECT_EQ(d.rms_px, e.rms_px);
  EXPECT_EQ(d.flags, e.flags);
  EXPECT_EQ(d.reference_id, e.reference_id);
  EXPECT_EQ(d.landmarks, e.landmarks);
  EXPECT_EQ(d.inliers, e.inliers);
  EXPECT_EQ(d.status, static_cast<uint8_t>(e.status));
  EXPECT_EQ(d.frame, static_cast<uint8_t>(e.frame));
  EXPECT_EQ(d.writer_pid, ::getpid());

  // The same through the C99 reader and through the C++ round trip.
  uint64_t seq = 0;
  double tx = 0;
  ASSERT_EQ(headtrack_shm_c_read_latest(name.c_str(), &seq, &tx), HT_SHM_OK);
  EXPECT_EQ(seq, 20u);
  EXPECT_EQ(tx, 10.0);
  const PublishedPose back = from_shm_pose(to_shm_pose(e));
  EXPECT_EQ(back.t_mm, e.t_mm);
  EXPECT_EQ(back.q.coeffs(), e.q.coeffs());
  EXPECT_EQ(back.status, e.status);
  EXPECT_EQ(back.frame, e.frame);
}

TEST(Shm, ObjectModeIs0640AndCleanShutdownUnlinks) {
  const std::string name = unique_name("mode");
  ht_shm_reader r;
  {
    auto out = ShmPoseOutput::create(config(name, 4));
    ASSERT_TRUE(out.ok()) << out.error().message;
    struct stat st {};
    ASSERT_EQ(::stat(("/dev/shm" + name).c_str(), &st), 0);
    EXPECT_EQ(st.st_mode & 0777, 0640u);
    ASSERT_EQ(ht_shm_open(&r, name.c_str()), HT_SHM_OK);
    EXPECT_EQ(ht_shm_get_status(&r, 2'000'000'000, 1, nullptr), HT_SHM_OK);
  }
  ht_shm_reader again;
  EXPECT_EQ(ht_shm_open(&again, name.c_str()), HT_SHM_E_OPEN);  // unlinked
  // A reader still mapping it sees the stopped writer at once (zeroed heartbeat).
  EXPECT_EQ(ht_shm_get_status(&r, 2'000'000'000, 0, nullptr), HT_SHM_E_DEAD);
  ht_shm_close(&r);
}

TEST(Shm, ReaderNeverReturnsATornRecordUnderAHammeringWriter) {
  const std::string name = unique_name("torn");
  auto out = ShmPoseOutput::create(config(name, 2));  // tiny ring: the writer laps constantly
  ASSERT_TRUE(out.ok()) << out.error().message;
  ShmPoseOutput* w = out->get();
  std::atomic<bool> stop{false};
  std::thread writer([&] {
    for (uint64_t k = 0; !stop.load(std::memory_order_relaxed); ++k) w->publish(pattern_pose(k));
  });
  ht_shm_reader r;
  ASSERT_EQ(ht_shm_open(&r, name.c_str()), HT_SHM_OK);
  uint64_t good = 0, missed_total = 0, last_seq = 0;
  bool ordered = true, intact = true;
  const auto until = std::chrono::steady_clock::now() + std::chrono::milliseconds(700);
  while (std::chrono::steady_clock::now() < until) {
    ht_shm_pose p;
    uint64_t missed = 0;
    const int rc = (good % 2) ? ht_shm_read_latest(&r, &p) : ht_shm_read_next(&r, &p, &missed);
    missed_total += missed;
    if (rc != HT_SHM_OK) continue;
    intact = intact && matches_pattern(p);
    // read_next moves strictly forward; read_latest may return the pose read_next just gave.
    ordered = ordered && (good == 0 || p.sequence >= last_seq);
    last_seq = p.sequence;
    ++good;
  }
  stop = true;
  writer.join();
  ht_shm_close(&r);
  EXPECT_TRUE(intact) << "a mixed record was returned";
  EXPECT_TRUE(ordered);
  EXPECT_GT(good, 20u);  // few succeed: a two-slot ring lapped nonstop is the worst case
  EXPECT_GT(missed_total, 0u);  // a two-slot ring cannot be followed: overruns must be reported
}

TEST(Shm, OverrunReportsHowManyPosesWereMissed) {
  const std::string name = unique_name("overrun");
  auto out = ShmPoseOutput::create(config(name, 8));
  ASSERT_TRUE(out.ok()) << out.error().message;
  ht_shm_reader r;
  ASSERT_EQ(ht_shm_open(&r, name.c_str()), HT_SHM_OK);
  ht_shm_pose p;
  EXPECT_EQ(ht_shm_read_next(&r, &p, nullptr), HT_SHM_NO_DATA);
  for (uint64_t k = 0; k < 20; ++k) (*out)->publish(pattern_pose(k));
  uint64_t missed = 0;
  ASSERT_EQ(ht_shm_read_next(&r, &p, &missed), HT_SHM_OK);
  EXPECT_EQ(missed, 13u);  // 20 written, 8 slots, the one the writer fills next is skipped too
  EXPECT_EQ(p.sequence, 13u);
  uint64_t delivered = 1;
  while (ht_shm_read_next(&r, &p, &missed) == HT_SHM_OK) {
    EXPECT_EQ(missed, 0u);
    EXPECT_TRUE(matches_pattern(p));
    ++delivered;
  }
  EXPECT_EQ(delivered + 13, 20u);
  EXPECT_EQ(p.sequence, 19u);
  ht_shm_close(&r);
}

// A writer in a child process that we kill: pid gone, heartbeat stops, the ring stays behind.
TEST(Shm, DeadWriterIsDetectedAndItsStaleObjectIsTakenOver) {
  const std::string name = unique_name("dead");
  int ready[2];
  ASSERT_EQ(::pipe(ready), 0);
  const pid_t child = ::fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    ShmPoseOutput::Options o;
    o.heartbeat_period_ns = 20'000'000;
    auto out = ShmPoseOutput::create(config(name, 8), o);
    if (!out.ok()) _exit(3);
    for (uint64_t k = 0; k < 5; ++k) (*out)->publish(pattern_pose(k));
    const char c = 'r';
    if (::write(ready[1], &c, 1) != 1) _exit(4);
    for (;;) ::pause();
  }
  char c = 0;
  ASSERT_EQ(::read(ready[0], &c, 1), 1);
  ::close(ready[0]);
  ::close(ready[1]);

  ht_shm_reader r;
  ASSERT_EQ(ht_shm_open(&r, name.c_str()), HT_SHM_OK);
  ht_shm_pose p;
  ASSERT_EQ(ht_shm_read_latest(&r, &p), HT_SHM_OK);
  EXPECT_EQ(p.sequence, 4u);
  ht_shm_status st;
  EXPECT_EQ(ht_shm_get_status(&r, 1'000'000'000, 1, &st), HT_SHM_OK);
  EXPECT_EQ(st.writer_pid, child);

  // While the child lives, a second writer must not steal its ring.
  auto thief = ShmPoseOutput::create(config(name, 8));
  ASSERT_FALSE(thief.ok());
  EXPECT_NE(thief.error().message.find("live writer"), std::string::npos) << thief.error().message;

  ::kill(child, SIGKILL);
  ::waitpid(child, nullptr, 0);
  EXPECT_EQ(ht_shm_get_status(&r, 10'000'000'000, 1, &st), HT_SHM_E_DEAD);  // pid gone
  EXPECT_FALSE(st.writer_alive);
  std::this_thread::sleep_for(std::chrono::milliseconds(150));
  EXPECT_EQ(ht_shm_get_status(&r, 100'000'000, 0, &st), HT_SHM_E_DEAD);  // heartbeat stale
  EXPECT_GE(st.heartbeat_age_ns, 100'000'000);

  // Restart: the stale object is replaced; the old mapping stays valid (no SIGBUS) and dead.
  auto restarted = ShmPoseOutput::create(config(name, 32));
  ASSERT_TRUE(restarted.ok()) << restarted.error().message;
  EXPECT_TRUE((*restarted)->took_over_stale_object());
  EXPECT_EQ(ht_shm_read_latest(&r, &p), HT_SHM_OK);
  EXPECT_EQ(p.sequence, 4u);
  ht_shm_close(&r);
  ASSERT_EQ(ht_shm_open(&r, name.c_str()), HT_SHM_OK);
  EXPECT_EQ(r.capacity, 32u);
  EXPECT_EQ(r.writer_pid, ::getpid());
  EXPECT_EQ(ht_shm_read_latest(&r, &p), HT_SHM_NO_DATA);
  (*restarted)->publish(pattern_pose(0));
  EXPECT_EQ(ht_shm_read_next(&r, &p, nullptr), HT_SHM_OK);
  ht_shm_close(&r);
}

TEST(Shm, ReaderSeesRestartWhenGenerationChanges) {
  const std::string name = unique_name("gen");
  auto out = ShmPoseOutput::create(config(name, 4));
  ASSERT_TRUE(out.ok()) << out.error().message;
  ht_shm_reader r;
  ASSERT_EQ(ht_shm_open(&r, name.c_str()), HT_SHM_OK);
  r.generation ^= 1;  // as if the object had been re-initialised under us
  ht_shm_pose p;
  EXPECT_EQ(ht_shm_read_next(&r, &p, nullptr), HT_SHM_E_RESTARTED);
  EXPECT_EQ(ht_shm_get_status(&r, 2'000'000'000, 1, nullptr), HT_SHM_E_RESTARTED);
  ht_shm_close(&r);
}

TEST(Shm, BadNamesAndCapacitiesAreRejectedWithTheInput) {
  for (const char* bad : {"", "headtrack", "/", "/a/b"}) {
    auto out = ShmPoseOutput::create(config(bad, 4));
    ASSERT_FALSE(out.ok()) << bad;
    EXPECT_NE(out.error().message.find("shm.name '" + std::string(bad) + "'"), std::string::npos) << out.error().message;
    ht_shm_reader r;
    EXPECT_EQ(ht_shm_open(&r, bad), HT_SHM_E_NAME);
  }
  auto longname = ShmPoseOutput::create(config("/" + std::string(300, 'x'), 4));
  EXPECT_FALSE(longname.ok());
  auto cap = ShmPoseOutput::create(config(unique_name("cap"), 0));
  ASSERT_FALSE(cap.ok());
  EXPECT_NE(cap.error().message.find("shm.capacity 0"), std::string::npos);
  ht_shm_reader r;
  EXPECT_EQ(ht_shm_open(&r, "/headtrack-test-does-not-exist"), HT_SHM_E_OPEN);
}

TEST(Shm, HeaderValidationRejectsInconsistentBytes) {
  ht_shm_header h{};
  EXPECT_EQ(ht_shm_validate_header(&h, sizeof(h)), HT_SHM_E_NOT_READY);
  h.magic = HT_SHM_MAGIC;
  h.version = HT_SHM_VERSION;
  h.header_size = sizeof(ht_shm_header);
  h.slot_size = sizeof(ht_shm_slot);
  h.capacity = 4;
  h.total_size = sizeof(ht_shm_header) + 4 * sizeof(ht_shm_slot);
  h.generation = 1;
  EXPECT_EQ(ht_shm_validate_header(&h, h.total_size), HT_SHM_OK);
  EXPECT_EQ(ht_shm_validate_header(&h, h.total_size - 1), HT_SHM_E_FORMAT);  // mapping too short
  h.capacity = 5;
  EXPECT_EQ(ht_shm_validate_header(&h, 1 << 20), HT_SHM_E_FORMAT);  // sizes disagree
  h.capacity = 4;
  h.version = 2;
  EXPECT_EQ(ht_shm_validate_header(&h, h.total_size), HT_SHM_E_FORMAT);
  h.version = HT_SHM_VERSION;
  h.magic ^= 1;
  EXPECT_EQ(ht_shm_validate_header(&h, h.total_size), HT_SHM_E_FORMAT);
}

int64_t now_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

// Measures publish() cost and writer->reader latency (printed for the record; loose bounds).
TEST(Shm, PublishCostAndReaderLatency) {
  const std::string name = unique_name("perf");
  auto out = ShmPoseOutput::create(config(name, 1024));
  ASSERT_TRUE(out.ok()) << out.error().message;
  std::vector<int64_t> cost;
  PublishedPose p = pattern_pose(1);
  for (int i = 0; i < 20000; ++i) {
    const int64_t t0 = now_ns();
    (*out)->publish(p);
    cost.push_back(now_ns() - t0);
  }
  std::sort(cost.begin(), cost.end());
  std::printf("shm publish(): median %lld ns, p99 %lld ns\n", static_cast<long long>(cost[cost.size() / 2]),
              static_cast<long long>(cost[cost.size() * 99 / 100]));
  EXPECT_LT(cost[cost.size() / 2], 5000);

  // Latency: the writer stamps CLOCK_MONOTONIC (steady_clock) just before publish; a spinning
  // reader measures when it sees the pose.
  std::atomic<bool> done{false};
  std::thread writer([&] {
    for (uint64_t k = 0; k < 2000; ++k) {
      PublishedPose q = pattern_pose(k);
      q.t_publish_monotonic_ns = now_ns();
      (*out)->publish(q);
      std::this_thread::sleep_for(std::chrono::microseconds(500));
    }
    done = true;
  });
  ht_shm_reader r;
  ASSERT_EQ(ht_shm_open(&r, name.c_str()), HT_SHM_OK);
  std::vector<int64_t> lat;
  while (!done.load()) {
    ht_shm_pose s;
    if (ht_shm_read_next(&r, &s, nullptr) == HT_SHM_OK) lat.push_back(now_ns() - s.t_publish_monotonic_ns);
  }
  writer.join();
  ht_shm_close(&r);
  ASSERT_GT(lat.size(), 1000u);
  std::sort(lat.begin(), lat.end());
  std::printf("shm writer->reader latency (spinning reader): median %lld ns, p99 %lld ns, n=%zu\n",
              static_cast<long long>(lat[lat.size() / 2]), static_cast<long long>(lat[lat.size() * 99 / 100]),
              lat.size());
  EXPECT_LT(lat[lat.size() / 2], 1'000'000);
}

}  // namespace
}  // namespace headtrack
