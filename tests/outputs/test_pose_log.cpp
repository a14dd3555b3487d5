// Pose log: rows in the pose CSV format, rotation by size and by age, start-up rotation,
// flush on destruction, errors for unusable paths.
#include <gtest/gtest.h>

#include <chrono>
#include <fstream>
#include <thread>

#include "io/pose_log/pose_log_output.hpp"
#include "tests/common/test_data.hpp"
#include "tests/outputs/sample_pose.hpp"

namespace {
// A sample pose the log keeps: poses without a frame set (lost heartbeats, -1) are skipped.
headtrack::PublishedPose log_pose(uint64_t seq = 0) {
  auto p = headtrack::test::sample_pose(seq);
  p.frame_set = static_cast<int64_t>(seq);
  return p;
}
}  // namespace

namespace headtrack {
namespace {

namespace fs = std::filesystem;

PoseLogConfig config(const std::string& path, double max_size_mb = 64, double max_age_s = 3600,
                     int max_files = 3) {
  PoseLogConfig c;
  c.enabled = true;
  c.path = path;
  c.max_size_mb = max_size_mb;
  c.max_age_s = max_age_s;
  c.max_files = max_files;
  return c;
}

TEST(PoseLog, WritesEveryPoseAsPoseCsvAndFlushesOnDestruction) {
  const auto dir = test::temp_dir("pose-log-basic");
  {
    auto out = make_pose_log_output(config("sub/poses.csv"), dir);
    ASSERT_TRUE(out) << out.error().message;
    for (int i = 0; i < 100; ++i) {
      PublishedPose p = test::sample_pose(static_cast<uint64_t>(i));
      p.frame_set = 1000 + i;
      p.t_frame_set_ns = 5'000'000'000 + i;
      p.status = i % 10 == 0 ? PoseStatus::lost : PoseStatus::ok;
      p.flags = i % 10 == 0 ? uint32_t{kFlagJumpRejected} : 0u;
      (*out)->publish(p);
    }
  }  // destructor drains the queue
  auto rows = load_pose_csv(dir / "sub/poses.csv");
  ASSERT_TRUE(rows) << rows.error().message;
  ASSERT_EQ(rows->size(), 100u);
  EXPECT_EQ((*rows)[7].frame, 1007);
  EXPECT_EQ((*rows)[7].t_ns, 5'000'000'007);
  EXPECT_EQ((*rows)[10].status, PoseStatus::lost);
  EXPECT_EQ((*rows)[10].flags, uint32_t{kFlagJumpRejected});  // why it was lost
  EXPECT_EQ((*rows)[7].flags, 0u);
  EXPECT_EQ((*rows)[7].landmarks, 321);
  EXPECT_NEAR((*rows)[7].t_mm.y(), -2.5, 1e-9);
  EXPECT_NEAR((*rows)[7].q.angularDistance(test::sample_pose().q), 0, 1e-9);
  fs::remove_all(dir);
}

TEST(PoseLog, RotatesBySizeKeepingMaxFiles) {
  const auto dir = test::temp_dir("pose-log-size");
  const double max_mb = 4096.0 / (1024 * 1024);  // 4 KiB per file, ~30 rows
  {
    auto out = PoseLogOutput::create(config("poses.csv", max_mb, 3600, 3), dir);
    ASSERT_TRUE(out) << out.error().message;
    for (int i = 0; i < 400; ++i) {
      PublishedPose p = test::sample_pose(static_cast<uint64_t>(i));
      p.frame_set = i;
      p.t_frame_set_ns += i;  // pose CSV timestamps increase
      (*out)->publish(p);
    }
    // Keep under the queue capacity: nothing dropped.
    static_assert(PoseLogOutput::kQueueCapacity > 400);
  }
  EXPECT_TRUE(fs::exists(dir / "poses.csv"));
  EXPECT_TRUE(fs::exists(dir / "poses.csv.1"));
  EXPECT_TRUE(fs::exists(dir / "poses.csv.3"));
  EXPECT_FALSE(fs::exists(dir / "poses.csv.4"));  // oldest deleted
  int64_t previous_last = -1;
  for (const char* name : {"poses.csv.3", "poses.csv.2", "poses.csv.1", "poses.csv"}) {
    EXPECT_LE(fs::file_size(dir / name), 4096u) << name;
    auto rows = load_pose_csv(dir / name);  // every file has its header and complete rows
    ASSERT_TRUE(rows) << rows.error().message;
    ASSERT_FALSE(rows->empty());
    // Older files were deleted, so only the kept ones are contiguous.
    if (previous_last >= 0) {
      EXPECT_EQ(rows->front().frame, previous_last + 1) << name << ": rows continue across files";
    }
    previous_last = rows->back().frame;
  }
  EXPECT_EQ(previous_last, 399);
  fs::remove_all(dir);
}

TEST(PoseLog, RotatesByAge) {
  const auto dir = test::temp_dir("pose-log-age");
  {
    auto out = make_pose_log_output(config("poses.csv", 64, 0.2, 5), dir);
    ASSERT_TRUE(out) << out.error().message;
    (*out)->publish(log_pose(0));
    std::this_thread::sleep_for(std::chrono::milliseconds(350));
    PublishedPose later = log_pose(1);
    later.t_frame_set_ns += 350'000'000;
    (*out)->publish(later);  // file now older than 0.2 s: rotate first
  }
  auto old_rows = load_pose_csv(dir / "poses.csv.1");
  auto new_rows = load_pose_csv(dir / "poses.csv");
  ASSERT_TRUE(old_rows && new_rows);
  EXPECT_EQ(old_rows->size(), 1u);
  EXPECT_EQ(new_rows->size(), 1u);
  fs::remove_all(dir);
}

TEST(PoseLog, ExistingLogIsRotatedAtStart) {
  const auto dir = test::temp_dir("pose-log-restart");
  for (int run = 0; run < 2; ++run) {
    auto out = make_pose_log_output(config((dir / "poses.csv").string()), "/nonexistent");
    ASSERT_TRUE(out) << out.error().message;  // absolute path: state_dir not used
    (*out)->publish(log_pose());
  }
  EXPECT_TRUE(fs::exists(dir / "poses.csv.1"));
  EXPECT_EQ(load_pose_csv(dir / "poses.csv")->size(), 1u);
  fs::remove_all(dir);
}

TEST(PoseLog, UnusablePathsAndSettingsAreErrors) {
  auto r = make_pose_log_output(config("/proc/no-such-dir/poses.csv"), "/");
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("pose_log.path"), std::string::npos) << r.error().message;
  const auto dir = test::temp_dir("pose-log-bad");
  EXPECT_FALSE(make_pose_log_output(config("p.csv", 0), dir));
  EXPECT_FALSE(make_pose_log_output(config("p.csv", 1, -1), dir));
  EXPECT_FALSE(make_pose_log_output(config("p.csv", 1, 1, 0), dir));
  fs::remove_all(dir);
}

TEST(PoseLog, NonFinitePoseIsCountedNotWritten) {
  const auto dir = test::temp_dir("pose-log-nan");
  uint64_t errors = 0;
  {
    auto out = make_pose_log_output(config("poses.csv"), dir);
    ASSERT_TRUE(out);
    PublishedPose p = log_pose();
    p.t_mm.x() = std::numeric_limits<double>::quiet_NaN();
    (*out)->publish(p);
    (*out)->publish(log_pose());
    const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(2);
    while ((*out)->counters().sent + (*out)->counters().errors < 2 && std::chrono::steady_clock::now() < until)
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    errors = (*out)->counters().errors;
  }
  EXPECT_EQ(errors, 1u);
  EXPECT_EQ(load_pose_csv(dir / "poses.csv")->size(), 1u);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace headtrack
