// Recorder: round trip through load_dataset, never blocking when the writer is behind, disk
// limits, bad input; prints the writer's throughput at the rig sizes.
#include <gtest/gtest.h>

#include <chrono>
#include <cstdio>
#include <fstream>
#include <opencv2/imgproc.hpp>
#include <random>
#include <sstream>

#include "io/dataset.hpp"
#include "io/pose_csv.hpp"
#include "io/recording/recorder.hpp"
#include "tests/common/test_data.hpp"
#include "tests/common/test_rig.hpp"

namespace headtrack {
namespace {

namespace fs = std::filesystem;
using clk = std::chrono::steady_clock;

Rig make_rig(int cameras, int width, int height) {
  return test::make_rig(cameras, width, height, 30, 500, 0.05);
}

// Camera-like content: smoothed noise (compresses like a real image, unlike pure noise).
cv::Mat camera_image(int seed, int width, int height) {
  cv::Mat m(height, width, CV_8UC1);
  cv::RNG rng(static_cast<uint64_t>(seed) * 7919u + 1u);
  rng.fill(m, cv::RNG::UNIFORM, 0, 256);
  cv::GaussianBlur(m, m, cv::Size(5, 5), 1.5);
  return m;
}

std::string read_text(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  std::ostringstream os;
  os << in.rdbuf();
  return os.str();
}

TEST(Recorder, RoundTripsFramesPosesAndEvents) {
  const auto dir = test::temp_dir("rec-roundtrip") / "rec";
  const Rig rig = make_rig(2, 64, 48);
  Recorder rec;
  ASSERT_TRUE(rec.start(dir, rig).ok());
  std::vector<std::vector<cv::Mat>> images;
  const int64_t t0 = 5'000'000'000, period = 33'333'333;
  for (int i = 0; i < 10; ++i) {
    images.push_back({camera_image(2 * i, 64, 48), camera_image(2 * i + 1, 64, 48)});
    const int64_t t = t0 + i * period;
    const RecorderImage set[] = {{0, t, images.back()[0]}, {1, t, images.back()[1]}};
    ASSERT_TRUE(rec.add_frame_set(set));
    PoseRecord p;
    p.frame = i;
    p.t_ns = t;
    p.status = PoseStatus::ok;
    p.q = Eigen::Quaterniond(Eigen::AngleAxisd(0.01 * i, Eigen::Vector3d::UnitY()));
    p.t_mm = Eigen::Vector3d(0.1 * i, -0.2, 0.3);
    p.landmarks = 100 + i;
    p.inliers = 90;
    p.rms_px = 0.25;
    ASSERT_TRUE(rec.add_pose(p));
  }
  ASSERT_TRUE(rec.add_event(t0, "sync", 1, "scanner TR pulse"));
  ASSERT_TRUE(rec.add_event(t0 + 1, "camera_error", 0, "cam1: link down, retrying\nagain"));
  EXPECT_TRUE(rec.status().active);
  ASSERT_TRUE(rec.stop("operator").ok());
  const RecordingStatus st = rec.status();
  EXPECT_FALSE(st.active);
  EXPECT_EQ(st.stop_reason, "stopped: operator");
  EXPECT_EQ(st.dir, dir);
  EXPECT_EQ(st.frame_sets_written, 10u);
  EXPECT_EQ(st.images_written, 20u);
  EXPECT_EQ(st.frame_sets_dropped, 0u);
  EXPECT_EQ(st.poses_written, 10u);
  EXPECT_EQ(st.events_written, 2u);
  EXPECT_GT(st.bytes_written, 0u);
  EXPECT_FALSE(rec.add_frame_set({}));  // stopped: nothing accepted

  auto ds = load_dataset(dir);
  ASSERT_TRUE(ds.ok()) << ds.error().message;
  ASSERT_EQ(ds->cams.size(), 2u);
  ASSERT_EQ(ds->frame_sets.size(), 10u);
  for (int i = 0; i < 10; ++i) {
    const FrameSet& fs_ = ds->frame_sets[static_cast<size_t>(i)];
    EXPECT_EQ(fs_.t_ns, t0 + i * period);
    for (int c = 0; c < 2; ++c) {
      ASSERT_GE(fs_.image[static_cast<size_t>(c)], 0);
      const auto& recd = ds->cams[static_cast<size_t>(c)].images[static_cast<size_t>(fs_.image[static_cast<size_t>(c)])];
      auto img = load_image(recd.path, 64, 48);
      ASSERT_TRUE(img.ok()) << img.error().message;
      EXPECT_EQ(cv::countNonZero(*img != images[static_cast<size_t>(i)][static_cast<size_t>(c)]), 0)
          << "set " << i << " cam" << c;  // PNG is lossless: bit-exact
    }
  }
  EXPECT_DOUBLE_EQ(ds->cams[1].model.T_rig_cam.translation().x(), 0.05);
  auto poses = load_pose_csv(dir / "poses.csv");
  ASSERT_TRUE(poses.ok()) << poses.error().message;
  ASSERT_EQ(poses->size(), 10u);
  EXPECT_EQ((*poses)[3].t_ns, t0 + 3 * period);
  EXPECT_EQ((*poses)[3].landmarks, 103);
  EXPECT_NEAR((*poses)[3].t_mm.x(), 0.3, 1e-9);
  EXPECT_EQ(read_text(dir / "events.csv"),
            "#timestamp [ns],type,value,text\n"
            "5000000000,sync,1,scanner TR pulse\n"
            "5000000001,camera_error,0,cam1: link down; retrying again\n");
}

TEST(Recorder, NeverBlocksWhenTheWriterIsBehind) {
  const auto dir = test::temp_dir("rec-slow") / "rec";
  const Rig rig = make_rig(2, 1280, 1024);
  RecorderConfig cfg;
  cfg.queue_frame_sets = 1;
  cfg.png_compression = 9;  // a deliberately slow writer
  Recorder rec(cfg);
  ASSERT_TRUE(rec.start(dir, rig).ok());
  const cv::Mat a = camera_image(1, 1280, 1024), b = camera_image(2, 1280, 1024);
  double worst_ms = 0;
  std::vector<double> call_ms;
  int accepted = 0;
  const int n = 60;
  for (int i = 0; i < n; ++i) {
    const int64_t t = 1'000'000'000 + i * 16'666'667;
    const RecorderImage set[] = {{0, t, a}, {1, t, b}};
    const auto s = clk::now();
    accepted += rec.add_frame_set(set) ? 1 : 0;
    call_ms.push_back(std::chrono::duration<double, std::milli>(clk::now() - s).count());
    worst_ms = std::max(worst_ms, call_ms.back());
  }
  const RecordingStatus mid = rec.status();
  EXPECT_GT(mid.frame_sets_dropped, 0u);
  // A call costs two 1.3 MB copies at most, never a wait for the writer (a level-9 encode of one
  // such image takes > 100 ms). The bound on the worst call leaves room for preemption.
  std::nth_element(call_ms.begin(), call_ms.begin() + n / 2, call_ms.end());
  EXPECT_LT(call_ms[n / 2], 2.0);
  EXPECT_LT(worst_ms, 50.0);
  ASSERT_TRUE(rec.stop("done").ok());
  const RecordingStatus st = rec.status();
  EXPECT_EQ(st.frame_sets_written + st.frame_sets_dropped, static_cast<uint64_t>(n));
  EXPECT_EQ(st.frame_sets_written, static_cast<uint64_t>(accepted));
  std::printf("slow writer: %d of %d sets accepted, worst add_frame_set %.3f ms\n", accepted, n, worst_ms);
  auto ds = load_dataset(dir);
  ASSERT_TRUE(ds.ok()) << ds.error().message;
  EXPECT_EQ(ds->frame_sets.size(), st.frame_sets_written);
}

TEST(Recorder, MaxBytesStopsTheRecordingWithTheDocumentedStatus) {
  const auto dir = test::temp_dir("rec-limit") / "rec";
  const Rig rig = make_rig(1, 160, 120);
  RecorderConfig cfg;
  cfg.max_mb = 0.1;  // ~100 KiB: a few frames of 160x120 noise
  cfg.min_free_mb = 0;
  Recorder rec(cfg);
  ASSERT_TRUE(rec.start(dir, rig).ok());
  bool refused = false;
  for (int i = 0; i < 200 && !refused; ++i) {
    cv::Mat noise(120, 160, CV_8UC1);
    cv::randu(noise, 0, 256);  // incompressible: ~19 KB per PNG
    const RecorderImage set[] = {{0, 1'000'000'000 + i * 1'000'000LL, noise}};
    refused = !rec.add_frame_set(set) && !rec.status().active;
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  EXPECT_TRUE(refused) << "the recording never stopped";
  const RecordingStatus st = rec.status();
  EXPECT_FALSE(st.active);
  EXPECT_EQ(st.stop_reason.rfind("stopped: disk limit reached (", 0), 0u) << st.stop_reason;
  EXPECT_NE(st.stop_reason.find("bytes free)"), std::string::npos) << st.stop_reason;
  EXPECT_GT(st.frame_sets_written, 0u);
  EXPECT_LE(st.bytes_written, static_cast<uint64_t>(0.1 * 1024 * 1024) + 2000);  // + data.csv
  ASSERT_TRUE(rec.stop("operator").ok());  // after a self-stop: joins, keeps the reason
  EXPECT_EQ(rec.status().stop_reason, st.stop_reason);
  auto ds = load_dataset(dir);
  ASSERT_TRUE(ds.ok()) << ds.error().message;
  EXPECT_EQ(ds->frame_sets.size(), rec.status().frame_sets_written);
}

TEST(Recorder, MinFreeSpaceStopsBeforeTheFirstFrame) {
  const auto dir = test::temp_dir("rec-free") / "rec";
  const Rig rig = make_rig(1, 32, 24);
  RecorderConfig cfg;
  cfg.min_free_mb = 1e9;  // more than any test machine has
  Recorder rec(cfg);
  ASSERT_TRUE(rec.start(dir, rig).ok());
  const cv::Mat img = camera_image(0, 32, 24);
  const RecorderImage set[] = {{0, 1000, img}};
  EXPECT_TRUE(rec.add_frame_set(set));  // queued; the writer refuses it
  auto r = rec.stop("operator");
  const RecordingStatus st = rec.status();
  EXPECT_EQ(st.stop_reason.rfind("stopped: disk limit reached (recording.min_free_mb = 1e+09 MiB; ", 0), 0u)
      << st.stop_reason;
  EXPECT_EQ(st.frame_sets_written, 0u);
  EXPECT_EQ(st.frame_sets_dropped, 1u);
  // No image at all: the dataset cannot be finished, and stop() says which file.
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().message.find((dir / "cam0" / "data.csv").string()), std::string::npos)
      << r.error().message;
}

TEST(Recorder, RejectsBadInputWithoutStopping) {
  const auto root = test::temp_dir("rec-bad");
  const Rig rig = make_rig(2, 32, 24);
  {
    std::ofstream(root / "stale.txt") << "x";
    Recorder rec;
    auto r = rec.start(root, rig);  // not empty
    ASSERT_FALSE(r.ok());
    EXPECT_NE(r.error().message.find(root.string()), std::string::npos) << r.error().message;
  }
  Recorder rec;
  const auto dir = root / "rec";
  ASSERT_TRUE(rec.start(dir, rig).ok());
  EXPECT_FALSE(rec.start(root / "other", rig).ok());  // one recording at a time
  const cv::Mat good = camera_image(0, 32, 24), small = camera_image(0, 16, 12);
  cv::Mat color(24, 32, CV_8UC3, cv::Scalar(1, 2, 3));
  const RecorderImage bad[] = {{0, 10, small}, {5, 10, good}, {1, 10, color}};
  EXPECT_FALSE(rec.add_frame_set(bad));
  const RecorderImage ok1[] = {{0, 10, good}, {1, 10, good}};
  EXPECT_TRUE(rec.add_frame_set(ok1));
  const RecorderImage repeat[] = {{0, 10, good}, {1, 20, good}};  // cam0 repeats its stamp
  EXPECT_TRUE(rec.add_frame_set(repeat));
  PoseRecord nan_pose;
  nan_pose.t_mm.x() = std::nan("");
  EXPECT_TRUE(rec.add_pose(nan_pose));  // accepted into the queue, refused by the writer
  ASSERT_TRUE(rec.stop("operator").ok());
  const RecordingStatus st = rec.status();
  EXPECT_EQ(st.images_rejected, 4u);
  EXPECT_EQ(st.images_written, 3u);
  EXPECT_EQ(st.poses_written, 0u);
  EXPECT_EQ(st.poses_dropped, 1u);
  auto ds = load_dataset(dir);
  ASSERT_TRUE(ds.ok()) << ds.error().message;
  EXPECT_EQ(ds->cams[0].images.size(), 1u);
  EXPECT_EQ(ds->cams[1].images.size(), 2u);
}

// Writer throughput at the rig sizes: sets/s that the writer sustains (queue large enough that
// nothing is dropped), on this machine's disk and one core.
void measure(const char* label, int cameras, int width, int height, int sets) {
  const auto dir = test::temp_dir(std::string("rec-tp-") + label) / "rec";
  const Rig rig = make_rig(cameras, width, height);
  RecorderConfig cfg;
  cfg.queue_frame_sets = sets;
  cfg.min_free_mb = 0;
  Recorder rec(cfg);
  ASSERT_TRUE(rec.start(dir, rig).ok());
  std::vector<cv::Mat> imgs;
  for (int c = 0; c < cameras; ++c) imgs.push_back(camera_image(c, width, height));
  std::vector<RecorderImage> set(static_cast<size_t>(cameras));
  const auto s = clk::now();
  for (int i = 0; i < sets; ++i) {
    for (int c = 0; c < cameras; ++c) set[static_cast<size_t>(c)] = {c, 1'000'000'000LL + i * 1'000'000LL, imgs[static_cast<size_t>(c)]};
    ASSERT_TRUE(rec.add_frame_set(set));
  }
  ASSERT_TRUE(rec.stop("done").ok());
  const double secs = std::chrono::duration<double>(clk::now() - s).count();
  const RecordingStatus st = rec.status();
  EXPECT_EQ(st.frame_sets_written, static_cast<uint64_t>(sets));
  std::printf("recorder throughput %s: %d sets of %dx%dx%d in %.2f s = %.1f sets/s, %.1f MB/s written\n",
              label, sets, cameras, width, height, secs, sets / secs,
              static_cast<double>(st.bytes_written) / secs / 1e6);
  fs::remove_all(dir.parent_path());
}

TEST(RecorderThroughput, RigSizes) {
  measure("euroc", 2, 752, 480, 40);
  measure("mri2", 2, 640, 360, 40);
  measure("pet4", 4, 1288, 964, 12);
}

}  // namespace
}  // namespace headtrack
