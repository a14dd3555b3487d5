// Small on-disk datasets and a recording FrameSink for the driver tests.
#pragma once

#include <gtest/gtest.h>

#include <chrono>
#include <condition_variable>
#include <deque>
#include <filesystem>
#include <mutex>
#include <opencv2/core.hpp>
#include <string>
#include <thread>
#include <vector>

#include "drivers/camera_driver.hpp"
#include "drivers/frame_pool.hpp"
#include "io/dataset.hpp"
#include "tests/common/test_data.hpp"
#include "tests/common/test_rig.hpp"

namespace headtrack::test {

// A deterministic image that differs per camera and stamp, so that mixed-up frames show.
inline cv::Mat pattern(int camera, int64_t t_ns, int width, int height) {
  cv::Mat m(height, width, CV_8UC1);
  const auto k = static_cast<unsigned>((t_ns / 1000) % 251) + 31u * static_cast<unsigned>(camera);
  for (int y = 0; y < height; ++y) {
    auto* row = m.ptr<unsigned char>(y);
    for (int x = 0; x < width; ++x) row[x] = static_cast<unsigned char>(k + 3u * x + 7u * y);
  }
  return m;
}

inline std::vector<int64_t> stamps(int n, int64_t t0, int64_t period_ns) {
  std::vector<int64_t> v;
  for (int i = 0; i < n; ++i) v.push_back(t0 + i * period_ns);
  return v;
}

// Writes a dataset with DatasetWriter: per camera, images at the given stamps.
inline std::filesystem::path make_dataset(const std::string& name, const Rig& rig,
                                          const std::vector<std::vector<int64_t>>& per_camera) {
  const auto dir = temp_dir(name) / "set";
  auto w = DatasetWriter::create(dir, rig);
  EXPECT_TRUE(w.ok()) << (w.ok() ? "" : w.error().message);
  if (!w.ok()) return dir;
  for (size_t c = 0; c < per_camera.size(); ++c) {
    const CameraModel& cam = rig.cameras[c];
    for (int64_t t : per_camera[c]) {
      auto r = w->add_image(static_cast<int>(c), t, pattern(static_cast<int>(c), t, cam.width, cam.height));
      EXPECT_TRUE(r.ok()) << (r.ok() ? "" : r.error().message);
    }
  }
  auto r = w->finish();
  EXPECT_TRUE(r.ok()) << (r.ok() ? "" : r.error().message);
  return dir;
}

struct SeenFrame {
  int camera = 0;
  uint64_t sequence = 0, trigger = 0;
  int64_t t_exposure_start_ns = 0, exposure_ns = 0, t_dataset_ns = 0;
  int64_t t_arrival_monotonic_ns = 0, t_arrival_realtime_ns = 0;
  std::string error;
  bool image_matches = false;  // equals pattern(camera, t_dataset_ns) (first pass only)
  const unsigned char* data = nullptr;
};

// A FrameSink over a FramePool. deliver() queues the frame; a consumer thread inspects it,
// optionally sleeps (a slow pipeline) and releases the buffer.
class TestSink : public FrameSink {
 public:
  TestSink(const Rig& rig, int frames_per_camera, std::chrono::microseconds work = {})
      : rig_(rig), work_(work) {
    auto p = FramePool::create(rig, frames_per_camera);
    EXPECT_TRUE(p.ok());
    pool_ = std::move(p.value());
    consumer_ = std::thread([this] { consume(); });
  }
  ~TestSink() override {
    {
      const std::lock_guard lock(mutex_);
      quit_ = true;
    }
    cv_.notify_all();
    consumer_.join();
  }
  CameraFrame* acquire(int camera) override { return pool_->acquire(camera); }
  void deliver(CameraFrame* frame) override {
    {
      const std::lock_guard lock(mutex_);
      queue_.push_back(frame);
    }
    cv_.notify_all();
  }
  void release(CameraFrame* frame) override { pool_->release(frame); }
  void camera_error(int, const std::string&) override {}
  void camera_recovered(int) override {}
  void end_of_stream() override {
    const std::lock_guard lock(mutex_);
    eos_ = true;
    cv_.notify_all();
  }
  // Waits until end_of_stream and every delivered frame has been consumed.
  bool wait_eos(std::chrono::milliseconds timeout) {
    std::unique_lock lock(mutex_);
    return cv_.wait_for(lock, timeout, [&] { return eos_ && queue_.empty() && !busy_; });
  }
  bool wait_frames(size_t n, std::chrono::milliseconds timeout) {
    std::unique_lock lock(mutex_);
    return cv_.wait_for(lock, timeout, [&] { return seen_.size() >= n; });
  }
  std::vector<SeenFrame> seen() {
    const std::lock_guard lock(mutex_);
    return seen_;
  }
  bool eos() {
    const std::lock_guard lock(mutex_);
    return eos_;
  }
  FramePool& pool() { return *pool_; }

 private:
  void consume() {
    std::unique_lock lock(mutex_);
    for (;;) {
      cv_.wait(lock, [&] { return quit_ || !queue_.empty(); });
      if (queue_.empty()) return;
      CameraFrame* f = queue_.front();
      queue_.pop_front();
      busy_ = true;
      lock.unlock();
      SeenFrame s;
      s.camera = f->camera;
      s.sequence = f->sequence;
      s.trigger = f->trigger;
      s.t_exposure_start_ns = f->t_exposure_start_ns;
      s.exposure_ns = f->exposure_ns;
      s.t_dataset_ns = f->t_dataset_ns;
      s.t_arrival_monotonic_ns = f->t_arrival_monotonic_ns;
      s.t_arrival_realtime_ns = f->t_arrival_realtime_ns;
      s.error = f->error;
      s.data = f->image.data;
      if (f->error.empty()) {
        const CameraModel& cam = rig_.cameras[static_cast<size_t>(f->camera)];
        const cv::Mat want = pattern(f->camera, f->t_dataset_ns, cam.width, cam.height);
        s.image_matches = cv::countNonZero(want != f->image) == 0;
      }
      if (work_.count() > 0) std::this_thread::sleep_for(work_);
      pool_->release(f);
      lock.lock();
      busy_ = false;
      seen_.push_back(std::move(s));
      cv_.notify_all();
    }
  }

  Rig rig_;
  std::chrono::microseconds work_;
  std::unique_ptr<FramePool> pool_;
  std::mutex mutex_;
  std::condition_variable cv_;
  std::deque<CameraFrame*> queue_;
  std::vector<SeenFrame> seen_;
  bool eos_ = false, quit_ = false, busy_ = false;
  std::thread consumer_;
};

}  // namespace headtrack::test
