// FramePool: exhaustion, reuse, counters, no reallocation, misuse, concurrent use.
#include <gtest/gtest.h>

#include <atomic>
#include <opencv2/imgcodecs.hpp>
#include <set>
#include <thread>
#include <vector>

#include "drivers/frame_pool.hpp"
#include "tests/drivers/driver_test_util.hpp"

namespace headtrack {
namespace {

TEST(FramePool, ExhaustsPerCameraAndReusesReleasedBuffers) {
  auto pool = FramePool::create(test::make_rig(2, 32, 24, 30), 3);
  ASSERT_TRUE(pool.ok()) << pool.error().message;
  FramePool& p = **pool;
  std::vector<CameraFrame*> got;
  for (int i = 0; i < 3; ++i) {
    CameraFrame* f = p.acquire(0);
    ASSERT_NE(f, nullptr);
    EXPECT_EQ(f->camera, 0);
    EXPECT_EQ(f->image.cols, 32);
    EXPECT_EQ(f->image.rows, 24);
    EXPECT_EQ(f->image.type(), CV_8UC1);
    got.push_back(f);
  }
  EXPECT_EQ(std::set<CameraFrame*>(got.begin(), got.end()).size(), 3u);
  EXPECT_EQ(p.acquire(0), nullptr);  // camera 0 exhausted
  EXPECT_EQ(p.acquire(0), nullptr);
  CameraFrame* other = p.acquire(1);  // camera 1 has its own buffers
  ASSERT_NE(other, nullptr);
  EXPECT_EQ(other->camera, 1);
  EXPECT_EQ(p.acquire(2), nullptr);  // no such camera
  EXPECT_EQ(p.acquire(-1), nullptr);

  FramePoolCounters c0 = p.counters(0);
  EXPECT_EQ(c0.in_use, 3u);
  EXPECT_EQ(c0.high_water, 3u);
  EXPECT_EQ(c0.exhausted, 2u);

  got[1]->sequence = 77;
  got[1]->error = "x";
  p.release(got[1]);
  CameraFrame* again = p.acquire(0);
  EXPECT_EQ(again, got[1]);  // the only free buffer comes back
  EXPECT_EQ(again->sequence, 0u);  // metadata reset on release
  EXPECT_TRUE(again->error.empty());
  for (CameraFrame* f : got) p.release(f);
  p.release(other);
  EXPECT_EQ(p.total().in_use, 0u);
  EXPECT_EQ(p.counters(0).high_water, 3u);
  EXPECT_EQ(p.total().bad_releases, 0u);
}

TEST(FramePool, WritingIntoBuffersNeverReallocates) {
  auto pool = FramePool::create(test::make_rig(1, 64, 48, 30), 2);
  ASSERT_TRUE(pool.ok());
  FramePool& p = **pool;
  CameraFrame* f = p.acquire(0);
  ASSERT_NE(f, nullptr);
  const unsigned char* data = f->image.data;
  // The two ways a driver fills a buffer: copyTo and imdecode with a destination.
  const cv::Mat src = test::pattern(0, 5, 64, 48);
  src.copyTo(f->image);
  EXPECT_EQ(f->image.data, data);
  std::vector<unsigned char> png;
  ASSERT_TRUE(cv::imencode(".png", test::pattern(0, 9, 64, 48), png));
  cv::imdecode(png, cv::IMREAD_GRAYSCALE, &f->image);
  EXPECT_EQ(f->image.data, data);
  EXPECT_EQ(cv::countNonZero(f->image != test::pattern(0, 9, 64, 48)), 0);
  p.release(f);
  EXPECT_TRUE(p.buffers_intact());
  EXPECT_EQ(p.total().reattached, 0u);
}

TEST(FramePool, ReplacedImageIsReattachedAndCounted) {
  auto pool = FramePool::create(test::make_rig(1, 16, 12, 30), 1);
  ASSERT_TRUE(pool.ok());
  FramePool& p = **pool;
  CameraFrame* f = p.acquire(0);
  ASSERT_NE(f, nullptr);
  const unsigned char* data = f->image.data;
  f->image = cv::Mat(24, 32, CV_8UC1, cv::Scalar(1));  // a driver bug: assigns a new Mat
  EXPECT_FALSE(p.buffers_intact());
  p.release(f);
  EXPECT_TRUE(p.buffers_intact());
  EXPECT_EQ(p.counters(0).reattached, 1u);
  CameraFrame* g = p.acquire(0);
  ASSERT_EQ(g, f);
  EXPECT_EQ(g->image.data, data);
  EXPECT_EQ(g->image.cols, 16);
}

TEST(FramePool, ForeignAndDoubleReleasesAreIgnoredAndCounted) {
  auto pool = FramePool::create(test::make_rig(1, 16, 12, 30), 2);
  ASSERT_TRUE(pool.ok());
  FramePool& p = **pool;
  CameraFrame stranger;
  p.release(&stranger);
  CameraFrame* f = p.acquire(0);
  ASSERT_NE(f, nullptr);
  p.release(f);
  p.release(f);  // second release must not put the buffer on the free list twice
  EXPECT_EQ(p.total().bad_releases, 2u);
  EXPECT_EQ(p.counters(0).in_use, 0u);
  CameraFrame* a = p.acquire(0);
  CameraFrame* b = p.acquire(0);
  EXPECT_NE(a, nullptr);
  EXPECT_NE(b, nullptr);
  EXPECT_NE(a, b);
  EXPECT_EQ(p.acquire(0), nullptr);
  EXPECT_FALSE(p.owns(&stranger));
  EXPECT_TRUE(p.owns(a));
}

TEST(FramePool, RejectsBadSizes) {
  EXPECT_FALSE(FramePool::create(test::make_rig(1, 16, 12, 30), 0).ok());
  EXPECT_FALSE(FramePool::create(test::make_rig(1, 16, 12, 30), 5000).ok());
  EXPECT_FALSE(FramePool::create(Rig{}, 4).ok());
  auto r = FramePool::create(test::make_rig(1, 0, 12, 30), 4);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().message.find("cam0"), std::string::npos) << r.error().message;
}

TEST(FramePool, ConcurrentAcquireReleaseKeepsOwnershipExclusive) {
  auto pool = FramePool::create(test::make_rig(2, 16, 12, 30), 4);
  ASSERT_TRUE(pool.ok());
  FramePool& p = **pool;
  std::atomic<int> conflicts{0};
  std::atomic<uint64_t> acquired{0};
  std::vector<std::thread> threads;
  for (int t = 0; t < 4; ++t) {
    threads.emplace_back([&, t] {
      for (int i = 0; i < 20000; ++i) {
        CameraFrame* f = p.acquire(i % 2);
        if (f == nullptr) continue;
        acquired.fetch_add(1);
        const uint64_t mark = static_cast<uint64_t>(t + 1) * 1000000u + static_cast<uint64_t>(i);
        f->trigger = mark;
        f->image.data[0] = static_cast<unsigned char>(t);
        std::this_thread::yield();
        if (f->trigger != mark || f->image.data[0] != static_cast<unsigned char>(t)) {
          conflicts.fetch_add(1);  // another thread got the same buffer
        }
        p.release(f);
      }
    });
  }
  for (auto& th : threads) th.join();
  EXPECT_EQ(conflicts.load(), 0);
  EXPECT_GT(acquired.load(), 0u);
  EXPECT_EQ(p.total().in_use, 0u);
  EXPECT_LE(p.counters(0).high_water, 4u);
  EXPECT_EQ(p.total().bad_releases, 0u);
  EXPECT_TRUE(p.buffers_intact());
}

}  // namespace
}  // namespace headtrack
