// ReplayDriver: completeness at speed 0, pacing at speed 1 and 4, loop, start_s, gaps, corrupt
// images, prompt stop; registry errors.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <map>
#include <thread>

#include "config/config_schema.hpp"
#include "drivers/registry.hpp"
#include "drivers/replay/replay_driver.hpp"
#include "tests/drivers/driver_test_util.hpp"

namespace headtrack {
namespace {

using namespace std::chrono_literals;
using test::SeenFrame;

constexpr int64_t kT0 = 1'000'000'000;

std::map<int, std::vector<SeenFrame>> by_camera(const std::vector<SeenFrame>& frames) {
  std::map<int, std::vector<SeenFrame>> m;
  for (const SeenFrame& f : frames) m[f.camera].push_back(f);
  return m;
}

std::unique_ptr<ReplayDriver> open_replay(const std::filesystem::path& dir, double speed,
                                          bool loop = false, double start_s = 0) {
  ReplayConfig c;
  c.dataset = dir.string();
  c.speed = speed;
  c.loop = loop;
  c.start_s = start_s;
  c.read_ahead = 4;
  auto d = ReplayDriver::open(c);
  EXPECT_TRUE(d.ok()) << (d.ok() ? "" : d.error().message);
  return d.ok() ? std::move(d.value()) : nullptr;
}

TEST(Replay, MaxSpeedDeliversEveryFrameToASlowSink) {
  const Rig rig = test::make_rig(2, 64, 48, 30);
  const auto st = test::stamps(20, kT0, 33'333'333);
  const auto dir = test::make_dataset("replay-max", rig, {st, st});
  auto d = open_replay(dir, 0);
  ASSERT_TRUE(d);
  // Two buffers per camera and 2 ms per frame: the driver has to wait for buffers, not drop.
  test::TestSink sink(d->rig(), 2, 2ms);
  ASSERT_TRUE(d->start(sink).ok());
  ASSERT_TRUE(sink.wait_eos(10s));
  d->stop();
  const auto seen = sink.seen();
  ASSERT_EQ(seen.size(), 40u);
  const auto cams = by_camera(seen);
  for (int c = 0; c < 2; ++c) {
    const auto& f = cams.at(c);
    ASSERT_EQ(f.size(), 20u);
    for (size_t i = 0; i < f.size(); ++i) {
      EXPECT_EQ(f[i].camera, c);
      EXPECT_EQ(f[i].trigger, i);
      EXPECT_EQ(f[i].sequence, i);
      EXPECT_EQ(f[i].t_dataset_ns, st[i]);
      EXPECT_TRUE(f[i].error.empty()) << f[i].error;
      EXPECT_TRUE(f[i].image_matches) << "cam" << c << " frame " << i;
      EXPECT_EQ(f[i].exposure_ns, 2'000'000);
      EXPECT_EQ(f[i].t_exposure_start_ns, f[i].t_arrival_monotonic_ns - 1'000'000 - 2'000'000);
      if (i > 0) {
        EXPECT_GE(f[i].t_arrival_monotonic_ns, f[i - 1].t_arrival_monotonic_ns);
      }
    }
  }
  const DriverCounters k = d->counters();
  EXPECT_EQ(k.frames, 40u);
  EXPECT_EQ(k.dropped, 0u);
  EXPECT_EQ(k.errors, 0u);
  EXPECT_TRUE(d->finished());
  EXPECT_TRUE(sink.pool().buffers_intact());
  EXPECT_GT(sink.pool().counters(0).exhausted, 0u);  // the sink really was the bottleneck
}

// Plays a 2-camera 60 Hz dataset of width x height at `speed` and checks the stamps: strictly
// increasing, and the whole stream as long as the dataset / speed (absolute deadlines: no drift).
void check_pacing(double speed, int sets, int width, int height) {
  const Rig rig = test::make_rig(2, width, height, 60);
  const auto st = test::stamps(sets, kT0, 16'666'667);
  const auto dir = test::make_dataset("replay-pace-" + std::to_string(static_cast<int>(speed)), rig,
                                      {st, st});
  auto d = open_replay(dir, speed);
  ASSERT_TRUE(d);
  test::TestSink sink(d->rig(), 8);
  ASSERT_TRUE(d->start(sink).ok());
  ASSERT_TRUE(sink.wait_eos(10s));
  d->stop();
  const auto cams = by_camera(sink.seen());
  for (int c = 0; c < 2; ++c) {
    const auto& f = cams.at(c);
    ASSERT_EQ(f.size(), static_cast<size_t>(sets));
    for (size_t i = 1; i < f.size(); ++i) {
      EXPECT_GT(f[i].t_arrival_monotonic_ns, f[i - 1].t_arrival_monotonic_ns);
      EXPECT_GT(f[i].t_exposure_start_ns, f[i - 1].t_exposure_start_ns);
      EXPECT_EQ(f[i].trigger, i);
    }
    const double span = static_cast<double>(f.back().t_arrival_monotonic_ns -
                                            f.front().t_arrival_monotonic_ns);
    const double want = static_cast<double>(st.back() - st.front()) / speed;
    // 15 ms: room for a scheduler delay of the first or last set on a loaded CI machine.
    EXPECT_NEAR(span, want, 15e6) << "speed " << speed;
    // Realtime stamps track the monotonic ones (no clock step expected during the test).
    EXPECT_NEAR(static_cast<double>(f.back().t_arrival_realtime_ns - f.front().t_arrival_realtime_ns),
                span, 5e6);
  }
  const PacingStats p = d->pacing();
  EXPECT_EQ(p.samples, static_cast<uint64_t>(sets));
  EXPECT_GE(p.p50_ns, 0);
  EXPECT_LT(p.p50_ns, 1'000'000);  // the typical set leaves within 1 ms of its deadline
  std::printf("pacing speed %.0f, %d sets of 2x%dx%d: lateness p50 %.1f us, p99 %.1f us, max %.1f us, late frames %llu\n",
              speed, sets, width, height, static_cast<double>(p.p50_ns) * 1e-3,
              static_cast<double>(p.p99_ns) * 1e-3, static_cast<double>(p.max_ns) * 1e-3,
              static_cast<unsigned long long>(d->counters().late));
}

// mri2's size at real time (1.5 s); a quarter of it at 4x, which one decode thread sustains
// even on a shared 2-core machine (240 sets/s).
TEST(Replay, PacesAtRealTime) { check_pacing(1.0, 90, 640, 360); }
TEST(Replay, PacesAtFourTimes) { check_pacing(4.0, 120, 320, 180); }

TEST(Replay, LoopKeepsTimestampsIncreasingAndCountsLoops) {
  const Rig rig = test::make_rig(2, 32, 24, 20);
  const auto st = test::stamps(5, kT0, 50'000'000);
  const auto dir = test::make_dataset("replay-loop", rig, {st, st});
  auto d = open_replay(dir, 0, /*loop=*/true);
  ASSERT_TRUE(d);
  test::TestSink sink(d->rig(), 4);
  ASSERT_TRUE(d->start(sink).ok());
  ASSERT_TRUE(sink.wait_frames(2 * 17, 5s));  // 3 passes and a bit
  d->stop();
  EXPECT_FALSE(sink.eos());
  const auto cams = by_camera(sink.seen());
  for (int c = 0; c < 2; ++c) {
    const auto& f = cams.at(c);
    ASSERT_GE(f.size(), 17u);
    for (size_t i = 0; i < f.size(); ++i) {
      EXPECT_EQ(f[i].trigger, i);  // frame-set index + loop * 5
      EXPECT_EQ(f[i].sequence, i);
      // The wrap looks like one more frame period (50 ms): t = t0 + i * period.
      EXPECT_EQ(f[i].t_dataset_ns, kT0 + static_cast<int64_t>(i) * 50'000'000);
      if (i > 0) {
        EXPECT_GE(f[i].t_arrival_monotonic_ns, f[i - 1].t_arrival_monotonic_ns);
      }
      EXPECT_TRUE(f[i].error.empty());
    }
    for (size_t i = 0; i < 5; ++i) EXPECT_TRUE(f[i].image_matches) << i;  // first pass
  }
  EXPECT_GE(d->counters().loops, 3u);
}

TEST(Replay, StartOffsetSkipsTheBeginning) {
  const Rig rig = test::make_rig(1, 32, 24, 20);
  const auto st = test::stamps(10, kT0, 50'000'000);
  const auto dir = test::make_dataset("replay-start", rig, {st});
  auto d = open_replay(dir, 0, false, 0.2);
  ASSERT_TRUE(d);
  EXPECT_EQ(d->first_set(), 4u);
  test::TestSink sink(d->rig(), 4);
  ASSERT_TRUE(d->start(sink).ok());
  ASSERT_TRUE(sink.wait_eos(5s));
  d->stop();
  const auto f = sink.seen();
  ASSERT_EQ(f.size(), 6u);
  EXPECT_EQ(f.front().t_dataset_ns, kT0 + 200'000'000);
  EXPECT_EQ(f.front().trigger, 4u);
  EXPECT_TRUE(f.front().image_matches);

  ReplayConfig c;
  c.dataset = dir.string();
  c.start_s = 0.6;  // the last set is at 0.45 s
  auto past = ReplayDriver::open(c);
  ASSERT_FALSE(past.ok());
  EXPECT_NE(past.error().message.find("replay.start_s"), std::string::npos) << past.error().message;
  EXPECT_NE(past.error().message.find(dir.string()), std::string::npos) << past.error().message;
}

TEST(Replay, MissingCameraImageLeavesAGap) {
  const Rig rig = test::make_rig(2, 32, 24, 20);
  const auto st = test::stamps(5, kT0, 50'000'000);
  auto st1 = st;
  st1.erase(st1.begin() + 2);  // cam1 lost the third frame
  const auto dir = test::make_dataset("replay-gap", rig, {st, st1});
  auto d = open_replay(dir, 0);
  ASSERT_TRUE(d);
  test::TestSink sink(d->rig(), 4);
  ASSERT_TRUE(d->start(sink).ok());
  ASSERT_TRUE(sink.wait_eos(5s));
  d->stop();
  const auto cams = by_camera(sink.seen());
  ASSERT_EQ(cams.at(0).size(), 5u);
  const auto& f1 = cams.at(1);
  ASSERT_EQ(f1.size(), 4u);
  const std::vector<uint64_t> want{0, 1, 3, 4};
  for (size_t i = 0; i < 4; ++i) {
    EXPECT_EQ(f1[i].trigger, want[i]);
    EXPECT_EQ(f1[i].sequence, want[i]);  // the sequence skips too, as a lost frame would
    EXPECT_TRUE(f1[i].image_matches);
  }
  EXPECT_EQ(d->counters().frames, 9u);
}

TEST(Replay, TruncatedPngGivesAnErrorFrameNamingTheFile) {
  const Rig rig = test::make_rig(2, 64, 48, 20);
  const auto st = test::stamps(4, kT0, 50'000'000);
  const auto dir = test::make_dataset("replay-trunc", rig, {st, st});
  const auto bad = dir / "cam1" / "data" / (std::to_string(st[1]) + ".png");
  std::filesystem::resize_file(bad, std::filesystem::file_size(bad) / 2);
  auto d = open_replay(dir, 0);
  ASSERT_TRUE(d);
  test::TestSink sink(d->rig(), 4);
  ASSERT_TRUE(d->start(sink).ok());
  ASSERT_TRUE(sink.wait_eos(5s));
  d->stop();
  const auto cams = by_camera(sink.seen());
  const auto& f1 = cams.at(1);
  ASSERT_EQ(f1.size(), 4u);
  const std::string& e = f1[1].error;
  EXPECT_EQ(e.rfind("cam1 frame " + std::to_string(st[1]) + ": ", 0), 0u) << e;
  EXPECT_NE(e.find(bad.string()), std::string::npos) << e;
  EXPECT_NE(e.find("truncated PNG"), std::string::npos) << e;
  EXPECT_TRUE(f1[0].error.empty());
  EXPECT_TRUE(f1[2].image_matches);
  EXPECT_EQ(d->counters().errors, 1u);
  EXPECT_EQ(d->counters().frames, 8u);

  // A file that vanished after loading reads as an error frame too, not a crash.
  std::filesystem::remove(dir / "cam0" / "data" / (std::to_string(st[3]) + ".png"));
  test::TestSink sink2(d->rig(), 4);
  ASSERT_TRUE(d->start(sink2).ok());  // a restart plays from the beginning
  ASSERT_TRUE(sink2.wait_eos(5s));
  d->stop();
  const auto cams2 = by_camera(sink2.seen());
  ASSERT_EQ(cams2.at(0).size(), 4u);
  EXPECT_NE(cams2.at(0)[3].error.find("cam0 frame " + std::to_string(st[3])), std::string::npos);
}

TEST(Replay, StopIsPromptInEveryWaitingState) {
  const Rig rig = test::make_rig(2, 32, 24, 20);
  const auto st = test::stamps(10, kT0, 50'000'000);
  const auto dir = test::make_dataset("replay-stop", rig, {st, st});
  for (double speed : {0.01, 0.0}) {  // sleeping to a far deadline; waiting for the sink's buffers
    auto d = open_replay(dir, speed, true);
    ASSERT_TRUE(d);
    test::TestSink sink(d->rig(), 1, speed == 0 ? 200ms : 0ms);
    ASSERT_TRUE(d->start(sink).ok());
    std::this_thread::sleep_for(100ms);
    const auto t = std::chrono::steady_clock::now();
    d->stop();
    const auto ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t).count();
    // The sleep it interrupts is 5 s long (speed 0.01) or unbounded (speed 0); 500 ms leaves room
    // for a loaded 2-core CI machine without hiding a stop that waits the sleep out.
    EXPECT_LT(ms, 500.0) << "speed " << speed;
    std::printf("stop() at speed %.2f took %.2f ms\n", speed, ms);
    d->stop();  // idempotent
  }
}

TEST(Replay, RejectsBadConfiguration) {
  ReplayConfig c;
  EXPECT_NE(ReplayDriver::open(c).error().message.find("replay.dataset"), std::string::npos);
  c.dataset = "/nonexistent/headtrack-replay";
  auto r = ReplayDriver::open(c);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().message.find("/nonexistent/headtrack-replay"), std::string::npos)
      << r.error().message;
  c.speed = -1;
  EXPECT_NE(ReplayDriver::open(c).error().message.find("replay.speed"), std::string::npos);
}

TEST(Registry, ReplayOnlyAndClearErrors) {
  DriverConfig cfg;
  for (const char* type : {"aravis", "v4l2"}) {
    auto r = make_driver(type, cfg);
    ASSERT_FALSE(r.ok());
    EXPECT_EQ(r.error().message, std::string("camera driver '") + type + "' is not built yet (replay only)");
  }
  auto unknown = make_driver("gige", cfg);
  ASSERT_FALSE(unknown.ok());
  EXPECT_NE(unknown.error().message.find("'gige'"), std::string::npos);

  cfg.replay.dataset = "/nonexistent/headtrack-registry";
  auto missing = make_driver(cfg);
  ASSERT_FALSE(missing.ok());
  EXPECT_NE(missing.error().message.find("/nonexistent/headtrack-registry"), std::string::npos)
      << missing.error().message;

  const Rig rig = test::make_rig(2, 32, 24, 20);
  const auto st = test::stamps(3, kT0, 50'000'000);
  cfg.replay.dataset = test::make_dataset("registry-ok", rig, {st, st}).string();
  auto ok = make_driver(cfg);
  ASSERT_TRUE(ok.ok()) << ok.error().message;
  EXPECT_EQ((*ok)->rig().cameras.size(), 2u);
  EXPECT_EQ((*ok)->name(), "replay " + cfg.replay.dataset);
}

TEST(Registry, ConfigKeys) {
  DriverConfig cfg;
  ConfigSchema s;
  cfg.register_into(s);
  for (const char* k : {"camera.driver", "replay.dataset", "replay.speed", "replay.loop",
                        "replay.start_s", "replay.exposure_us", "replay.readout_us",
                        "replay.read_ahead"}) {
    EXPECT_TRUE(s.has(k)) << k;
  }
  ASSERT_TRUE(s.load_string("camera:\n  driver: v4l2\nreplay:\n  speed: 4\n  loop: true\n", "test").ok());
  EXPECT_EQ(cfg.type, "v4l2");
  EXPECT_EQ(cfg.replay.speed, 4.0);
  EXPECT_TRUE(cfg.replay.loop);
  EXPECT_FALSE(s.apply_override("camera.driver=gige").ok());
  EXPECT_FALSE(s.apply_override("replay.speed=-1").ok());
}

}  // namespace
}  // namespace headtrack
