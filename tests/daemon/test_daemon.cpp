// headtrackd end to end, as technicians and scanners use it: the real binary on a rendered
// replay, its UDP poses checked against ground truth, the sd_notify sequence through a fake
// NOTIFY_SOCKET (READY before WATCHDOG, no WATCHDOG while stalled), SIGHUP, SIGTERM, broken
// configuration and control input.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <fstream>
#include <iterator>
#include <mutex>
#include <nlohmann/json.hpp>
#include <set>

#include "io/dataset.hpp"
#include "io/udp/datagram.hpp"
#include "tests/common/test_data.hpp"
#include "tests/daemon/daemon_harness.hpp"
#include "tools/eval/inputs.hpp"

namespace headtrack {
namespace {

using namespace std::chrono_literals;
using test::DaemonProcess;
using test::NotifyListener;
using test::UdpReceiver;

// One short mri2 sequence with a textured forehead (the engine tracks it to < 1 mm offline),
// rendered once for the whole suite.
const std::filesystem::path& phantom() {
  static std::filesystem::path dir;
  static std::once_flag once;
  std::call_once(once, [] {
    dir = test::render_sim("daemon-phantom", "--rig mri2 --motion robot-steps-z --frames 24 --seed 5 --skin-detail 0.6");
  });
  return dir;
}

struct DaemonRun {
  std::filesystem::path dir = test::temp_dir("daemon-" + std::to_string(counter()++));
  std::vector<std::string> args;
  static int& counter() {
    static int n = 0;
    return n;
  }
  // The common settings: replay of the phantom, private socket, state dir and shm name.
  explicit DaemonRun(const std::vector<std::string>& extra = {}) {
    args = {"--set", "replay.dataset=" + phantom().string(),
            "--set", "daemon.control_socket=" + (dir / "control.sock").string(),
            "--set", "daemon.state_dir=" + dir.string(),
            "--set", "shm.name=/headtrack-test-" + std::to_string(getpid()) + "-" + std::to_string(counter())};
    args.insert(args.end(), extra.begin(), extra.end());
  }
  std::string socket() const { return (dir / "control.sock").string(); }
};

std::vector<std::string> set(const std::string& kv) { return {"--set", kv}; }

std::vector<std::string> concat(std::initializer_list<std::vector<std::string>> parts) {
  std::vector<std::string> out;
  for (const auto& p : parts) out.insert(out.end(), p.begin(), p.end());
  return out;
}

std::string ctl(const std::string& socket, const std::string& command) {
  const std::string cmd = std::string(HEADTRACK_BINARY_DIR) + "/bin/headtrackctl --socket " + socket +
                          " " + command + " 2>&1";
  std::string out;
  if (FILE* f = popen(cmd.c_str(), "r")) {
    char buf[4096];
    size_t n;
    while ((n = fread(buf, 1, sizeof buf, f)) > 0) out.append(buf, n);
    pclose(f);
  }
  return out;
}

// Waits until one of the daemon's notifications contains `text`; false when `timeout` passed.
bool wait_for_notification(const NotifyListener& notify, const std::string& text, std::chrono::seconds timeout) {
  const auto end = std::chrono::steady_clock::now() + timeout;
  for (;;) {
    for (const auto& m : notify.messages())
      if (m.text.find(text) != std::string::npos) return true;
    if (std::chrono::steady_clock::now() >= end) return false;
    std::this_thread::sleep_for(50ms);
  }
}

bool wait_for_socket(const std::string& path, std::chrono::milliseconds timeout) {
  const auto end = std::chrono::steady_clock::now() + timeout;
  while (std::chrono::steady_clock::now() < end) {
    if (std::filesystem::exists(path)) return true;
    std::this_thread::sleep_for(20ms);
  }
  return false;
}

// What a replay run sent over UDP until the daemon exited or `limit` passed.
struct ReplayOutput {
  std::vector<PublishedPose> poses;  // heartbeats (frame_set < 0) included
  std::vector<TrackerEvent> events;
  std::optional<int> rc;  // exit status; none when it did not exit in time
};

ReplayOutput receive_until_exit(DaemonProcess& d, UdpReceiver& rx, std::chrono::seconds limit) {
  ReplayOutput out;
  const auto take = [&](const std::vector<uint8_t>& dg) {
    if (auto p = udp::decode_pose(dg)) out.poses.push_back(*p);
    else if (auto e = udp::decode_event(dg)) out.events.push_back(*e);
    else ADD_FAILURE() << "undecodable datagram: " << p.error().message;
  };
  const auto end = std::chrono::steady_clock::now() + limit;
  while (!out.rc && std::chrono::steady_clock::now() < end) {
    while (auto dg = rx.receive(20ms)) take(*dg);
    out.rc = d.wait(1ms);
  }
  while (auto dg = rx.receive(50ms)) take(*dg);  // what was still on its way
  return out;
}

// Replays the phantom as fast as the daemon goes and checks that every frame set became one
// accurate pose, in sequence, and that the daemon exits at the end.
void expect_max_pace_replay_publishes_every_pose(const std::vector<std::string>& extra) {
  auto dataset = load_dataset(phantom());
  ASSERT_TRUE(dataset.ok()) << dataset.error().message;
  UdpReceiver rx;
  DaemonRun run(concat({set("replay.speed=0"), set("pipeline.latest_frame_wins=false"),
                  set("udp.destinations=[\"" + rx.destination() + "\"]"), extra}));
  DaemonProcess d(run.args, {}, run.dir / "log");
  const auto [poses, events, rc] = receive_until_exit(d, rx, 120s);
  ASSERT_TRUE(rc.has_value()) << d.log();
  EXPECT_EQ(*rc, 0) << d.log();

  // Every frame set became exactly one pose, in sequence, with consistent timing.
  std::vector<PoseRecord> records;
  std::set<int64_t> frame_sets;
  for (size_t i = 0; i < poses.size(); ++i) {
    const auto& p = poses[i];
    EXPECT_EQ(p.sequence, i) << "sequence gap";
    EXPECT_GE(p.t_publish_monotonic_ns, p.t_mid_exposure_monotonic_ns);
    if (p.frame_set < 0) continue;  // a lost heartbeat (no frame set arrived for a while)
    EXPECT_TRUE(frame_sets.insert(p.frame_set).second) << "frame set " << p.frame_set << " twice";
    ASSERT_LT(size_t(p.frame_set), dataset->frame_sets.size());
    PoseRecord r;
    r.frame = p.frame_set;
    r.t_ns = dataset->frame_sets[size_t(p.frame_set)].t_ns;
    r.status = p.status;
    r.q = p.q;
    r.t_mm = p.t_mm;
    records.push_back(r);
    if (p.status == PoseStatus::lost) {  // never a stale pose under "lost"
      EXPECT_EQ(p.t_mm.norm(), 0.0);
      EXPECT_EQ(p.q.w(), 1.0);
    }
  }
  EXPECT_EQ(frame_sets.size(), dataset->frame_sets.size());
  auto report = eval::evaluate_dataset(*dataset, records);
  ASSERT_TRUE(report.ok()) << report.error().message;
  ASSERT_TRUE(report->rmse_global_mm.has_value());
  // Offline the same sequence tracks at 0.056 mm (0.053 with detector.interval 4), and so does
  // the daemon: its pose stage waits for the last set's map update, as the offline runner does.
  EXPECT_GE(report->tracked_fraction, 0.95);
  EXPECT_LT(*report->rmse_global_mm, 0.15);
  bool started = false;
  for (const auto& e : events) started |= e.type == EventType::daemon_started;
  EXPECT_TRUE(started);
}

TEST(Daemon, MaxPaceReplayPublishesEveryPoseAccuratelyAndExitsAtTheEnd) {
  expect_max_pace_replay_publishes_every_pose({});
}

TEST(Daemon, MaxPaceReplayWithDetectionOnEveryFourthFrameSet) {
  // detector.interval: the detect stage skips keypoints on most sets, the pose stage tracks
  // them by their templates (and detects a set itself when that is weak).
  expect_max_pace_replay_publishes_every_pose(set("detector.interval=4"));
}

// At camera pace on a machine slower than the cameras (2 cores: ~0.2 s per mri2 set at 60 Hz),
// the daemon tracks the latest frame set and drops the ones behind it. Each tracked set is still
// predicted from the last ones and updates the map: when the tracker counted its gaps in frame
// numbers, every set after the first was relocalised without a prediction and the map never
// grew (600 frames: 37 poses, 0.84 mm; now ~6 poses/s at ~0.35 mm, tools/bench-daemon.sh).
// The map's reference rebuild (database.reference_frames) is applied a few sets after the set
// that asked for it, and the sets after it must go on with the rebuilt map.
TEST(Daemon, CameraPaceReplayPredictsAcrossDroppedFrameSets) {
  const auto data = test::render_sim("daemon-camera-pace", "--rig mri2 --motion clinical --frames 150 --seed 2");
  ASSERT_FALSE(HasFailure());
  UdpReceiver rx;
  DaemonRun run(concat({set("replay.dataset=" + data.string()), set("replay.speed=1"),
                        set("pipeline.latest_frame_wins=true"),
                        set("udp.destinations=[\"" + rx.destination() + "\"]")}));
  DaemonProcess d(run.args, {}, run.dir / "log");
  const ReplayOutput out = receive_until_exit(d, rx, 60s);
  ASSERT_TRUE(out.rc.has_value()) << d.log();
  EXPECT_EQ(*out.rc, 0) << d.log();
  std::vector<PublishedPose> poses;  // of frame sets (no heartbeats)
  std::copy_if(out.poses.begin(), out.poses.end(), std::back_inserter(poses),
               [](const PublishedPose& p) { return p.frame_set >= 0; });
  ASSERT_GE(poses.size(), 4u) << d.log();
  for (size_t i = 1; i < poses.size(); ++i) {
    EXPECT_GT(poses[i].frame_set, poses[i - 1].frame_set);
    EXPECT_EQ(poses[i].status, PoseStatus::ok) << "frame set " << poses[i].frame_set;
    EXPECT_EQ(poses[i].flags & (kFlagRelocalized | kFlagNoPrediction), 0u)
        << "frame set " << poses[i].frame_set << " (after " << poses[i - 1].frame_set << "): flags "
        << poses[i].flags;
    // The reference rebuild lands a few sets late here; the set after it continues the new
    // map's templates (before: 371 -> 111 inliers, guided stereo on; 146 -> 83 off).
    EXPECT_GE(poses[i].inliers * 2, poses[i - 1].inliers)
        << "frame set " << poses[i].frame_set << " (after " << poses[i - 1].frame_set << ")";
  }
  std::filesystem::remove_all(data.parent_path());
}

TEST(Daemon, NotifySequenceReadyBeforeWatchdogStatusAndCleanStop) {
  DaemonRun run(concat({set("replay.loop=true"), set("udp.enabled=false"), set("daemon.status_interval_s=0.2")}));
  NotifyListener notify(run.dir / "notify.sock");
  // A 2 s watchdog: one progress-gated ping per second. With 1 s, a ping needs a pose every
  // 0.5 s, which a busy 2-core machine running another test beside it does not always deliver
  // (mri2 frame sets take ~0.2 s alone).
  DaemonProcess d(run.args, {notify.env(), "WATCHDOG_USEC=2000000"}, run.dir / "log");
  // 5 s from READY (frames stream), not from the start: loading the replay is not tracking.
  wait_for_notification(notify, "READY=1", 60s);
  std::this_thread::sleep_for(5s);
  const auto t_term = std::chrono::steady_clock::now();
  d.signal(SIGTERM);
  const auto rc = d.wait(5s);
  ASSERT_TRUE(rc.has_value()) << "no exit after SIGTERM\n" << d.log();
  EXPECT_EQ(*rc, 0) << d.log();
  EXPECT_LT(std::chrono::steady_clock::now() - t_term, 2s);  // clean stop within 2 s
  std::this_thread::sleep_for(100ms);
  const auto msgs = notify.messages();
  int ready = -1, first_watchdog = -1, stopping = -1, watchdogs = 0, status = 0;
  for (size_t i = 0; i < msgs.size(); ++i) {
    const auto& m = msgs[i].text;
    if (m.find("READY=1") != std::string::npos && ready < 0) ready = int(i);
    if (m.find("WATCHDOG=1") != std::string::npos) {
      ++watchdogs;
      if (first_watchdog < 0) first_watchdog = int(i);
    }
    if (m.find("STATUS=") != std::string::npos) ++status;
    if (m.find("STOPPING=1") != std::string::npos) stopping = int(i);
  }
  std::string all;
  for (const auto& m : msgs) all += m.text + "\n";
  ASSERT_GE(ready, 0) << all;
  ASSERT_GE(first_watchdog, 0) << all;
  EXPECT_LT(ready, first_watchdog) << all;
  EXPECT_GE(watchdogs, 3) << all;  // 5 s at one ping per second while tracking
  EXPECT_GE(status, 3) << all;
  EXPECT_GT(stopping, ready) << all;
}

TEST(Daemon, WatchdogPingsStopWhenThePipelineStalls) {
  DaemonRun run(concat({set("replay.loop=true"), set("udp.enabled=false"),
                  set("pipeline.fault_stall_after_sets=3")}));
  NotifyListener notify(run.dir / "notify.sock");
  DaemonProcess d(run.args, {notify.env(), "WATCHDOG_USEC=1000000"}, run.dir / "log");
  // From READY (the first frame set) the pose stage advances 3 sets, then stalls; on a loaded
  // machine those sets take longer, so the test waits for the pings to stop (a fixed 5 s wait
  // failed once under ctest -j2 with other work running).
  wait_for_notification(notify, "READY=1", 60s);
  auto last_ping = [&]() -> std::optional<std::chrono::steady_clock::time_point> {
    std::optional<std::chrono::steady_clock::time_point> t;
    for (const auto& m : notify.messages())
      if (m.text.find("WATCHDOG=1") != std::string::npos) t = m.t;
    return t;
  };
  const auto t_ready = std::chrono::steady_clock::now(), deadline = t_ready + 30s;
  bool stopped = false;
  while (!stopped && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(250ms);
    const auto now = std::chrono::steady_clock::now();
    // Frames keep coming but no pose leaves: no ping for twice WATCHDOG_USEC (systemd would
    // kill and restart the service after WatchdogSec).
    stopped = now - last_ping().value_or(t_ready) > 2000ms;
  }
  EXPECT_TRUE(stopped) << "watchdog still pinged while stalled";
  EXPECT_FALSE(d.wait(10ms).has_value()) << "headtrackd exited while stalled\n" << d.log();
  d.signal(SIGTERM);
  ASSERT_TRUE(d.wait(5s).has_value()) << d.log();
  bool ready = false;
  for (const auto& m : notify.messages()) ready |= m.text.find("READY=1") != std::string::npos;
  EXPECT_TRUE(ready);
}

TEST(Daemon, SighupRebuildsOutputsAndRejectsEngineChanges) {
  UdpReceiver a, b;
  DaemonRun run(concat({set("replay.loop=true")}));
  const auto config = run.dir / "headtrackd.yaml";
  auto write_config = [&](const UdpReceiver& rx, int max_features) {
    std::ofstream(config) << "udp:\n  destinations: [\"" << rx.destination() << "\"]\n"
                          << "detector:\n  max_features: " << max_features << "\n";
  };
  write_config(a, 2000);
  auto args = run.args;
  args.insert(args.begin(), {"--config", config.string()});
  DaemonProcess d(args, {}, run.dir / "log");
  ASSERT_TRUE(a.receive(20s).has_value()) << d.log();
  write_config(b, 500);
  d.signal(SIGHUP);
  bool moved = false;
  const auto end = std::chrono::steady_clock::now() + 10s;
  while (!moved && std::chrono::steady_clock::now() < end) moved = b.receive(100ms).has_value();
  EXPECT_TRUE(moved) << d.log();
  d.signal(SIGTERM);
  const auto rc = d.wait(5s);
  ASSERT_TRUE(rc.has_value());
  EXPECT_EQ(*rc, 0);
  const std::string log = d.log();
  EXPECT_NE(log.find("detector.max_features changed but cannot change while running"), std::string::npos) << log;
  EXPECT_NE(log.find("outputs rebuilt"), std::string::npos) << log;

  // A reload with a broken file keeps the running configuration.
  DaemonRun run2(concat({set("replay.loop=true"), set("udp.enabled=false")}));
  const auto config2 = run2.dir / "headtrackd.yaml";
  std::ofstream(config2) << "udp:\n  enabled: false\n";
  auto args2 = run2.args;
  args2.insert(args2.begin(), {"--config", config2.string()});
  DaemonProcess d2(args2, {}, run2.dir / "log");
  ASSERT_TRUE(wait_for_socket(run2.socket(), 10s));
  std::this_thread::sleep_for(500ms);
  std::ofstream(config2) << "udp:\n  enabled: maybe\n";
  d2.signal(SIGHUP);
  std::this_thread::sleep_for(1s);
  EXPECT_FALSE(d2.wait(1ms).has_value()) << "a bad reload must not stop the daemon\n" << d2.log();
  d2.signal(SIGTERM);
  EXPECT_EQ(d2.wait(5s).value_or(-1), 0);
  EXPECT_NE(d2.log().find("reload rejected"), std::string::npos) << d2.log();
}

TEST(Daemon, BrokenConfigurationExitsWithExConfigNamingTheKey) {
  const auto dir = test::temp_dir("daemon-badconfig");
  struct Case {
    std::string yaml;
    std::vector<std::string> extra;
    std::string expect;
  };
  const std::vector<Case> cases = {
      {"detector:\n  max_featurez: 10\n", {}, "unknown key 'detector.max_featurez'"},
      {"pose:\n  iterations: 1000\n", {}, "pose.iterations"},
      {"udp: [unclosed\n", {}, "invalid YAML"},
      {"", {"--set", "udp.multicast_ttl=999"}, "udp.multicast_ttl"},
      {"", {"--set", "no_such.key=1"}, "unknown key 'no_such.key'"},
  };
  for (const auto& c : cases) {
    const auto file = dir / "bad.yaml";
    std::ofstream(file) << c.yaml;
    std::vector<std::string> args = {"--config", file.string()};
    args.insert(args.end(), c.extra.begin(), c.extra.end());
    DaemonProcess d(args, {}, dir / "log");
    const auto rc = d.wait(10s);
    ASSERT_TRUE(rc.has_value());
    EXPECT_EQ(*rc, 78) << c.yaml << d.log();
    EXPECT_NE(d.log().find(c.expect), std::string::npos) << d.log();
  }
  // A dataset that does not exist: the camera cannot start (EX_UNAVAILABLE), the path is named.
  DaemonProcess d({"--set", "replay.dataset=" + (dir / "nowhere").string(), "--set",
                   "daemon.control_socket=" + (dir / "c.sock").string(), "--set", "shm.enabled=false"},
                  {}, dir / "log2");
  const auto rc = d.wait(10s);
  ASSERT_TRUE(rc.has_value());
  EXPECT_EQ(*rc, 69) << d.log();
  EXPECT_NE(d.log().find((dir / "nowhere").string()), std::string::npos) << d.log();
}

TEST(Daemon, ControlCommandsAndGarbageInput) {
  DaemonRun run(concat({set("replay.loop=true"), set("udp.enabled=false")}));
  DaemonProcess d(run.args, {}, run.dir / "log");
  ASSERT_TRUE(wait_for_socket(run.socket(), 10s)) << d.log();
  std::this_thread::sleep_for(2s);
  const auto status = nlohmann::json::parse(ctl(run.socket(), "status --json"), nullptr, false);
  ASSERT_FALSE(status.is_discarded());
  EXPECT_EQ(status.value("ok", false), true);
  EXPECT_TRUE(status.contains("state"));
  EXPECT_GT(status.value("poses_out", 0), 0);
  EXPECT_NE(ctl(run.socket(), "status").find("state"), std::string::npos);

  // Garbage and oversized commands get error replies; a client that stalls changes nothing.
  {
    const int fd = socket(AF_UNIX, SOCK_STREAM, 0);
    sockaddr_un a{};
    a.sun_family = AF_UNIX;
    std::strncpy(a.sun_path, run.socket().c_str(), sizeof a.sun_path - 1);
    ASSERT_EQ(connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a), 0);
    const std::string junk = "\x01\x02\xff garbage\n";
    ASSERT_EQ(write(fd, junk.data(), junk.size()), ssize_t(junk.size()));
    char buf[1024] = {};
    pollfd p{fd, POLLIN, 0};
    ASSERT_GT(poll(&p, 1, 2000), 0);
    const ssize_t n = read(fd, buf, sizeof buf - 1);
    ASSERT_GT(n, 0);
    EXPECT_NE(std::string(buf).find("\"ok\":false"), std::string::npos) << buf;
    close(fd);
    const int stall = socket(AF_UNIX, SOCK_STREAM, 0);
    ASSERT_EQ(connect(stall, reinterpret_cast<sockaddr*>(&a), sizeof a), 0);
    const std::string half = "stat";
    ASSERT_EQ(write(stall, half.data(), half.size()), ssize_t(half.size()));
    EXPECT_NE(ctl(run.socket(), "ping").find("pong"), std::string::npos);  // served meanwhile
    close(stall);
  }

  // Database and recording round trips.
  const auto db = run.dir / "subject.db";
  EXPECT_NE(ctl(run.socket(), "db save " + db.string()).find("ok"), std::string::npos);
  EXPECT_TRUE(std::filesystem::exists(db));
  const auto rec = run.dir / "rec";
  EXPECT_NE(ctl(run.socket(), "record start " + rec.string()).find("ok"), std::string::npos);
  // Until a few frame sets are in (the recorder flushes poses.csv when idle): the rate depends
  // on the machine's load, so a fixed wait recorded only 3 on a busy 2-core machine.
  const auto rows = [&] {
    std::ifstream in(rec / "poses.csv");
    return std::count(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>(), '\n');
  };
  std::this_thread::sleep_for(1500ms);
  for (auto until = std::chrono::steady_clock::now() + 15s;
       rows() < 8 && std::chrono::steady_clock::now() < until;)
    std::this_thread::sleep_for(200ms);
  EXPECT_NE(ctl(run.socket(), "record stop").find("ok"), std::string::npos);
  auto recorded = load_dataset(rec);
  ASSERT_TRUE(recorded.ok()) << recorded.error().message;
  EXPECT_GT(recorded->frame_sets.size(), 3u);
  EXPECT_TRUE(std::filesystem::exists(rec / "poses.csv"));
  EXPECT_NE(ctl(run.socket(), "reset-reference").find("ok"), std::string::npos);
  EXPECT_NE(ctl(run.socket(), "db load " + (run.dir / "missing.db").string()).find("cannot open"), std::string::npos);
  EXPECT_FALSE(d.wait(1ms).has_value()) << d.log();
  d.signal(SIGTERM);
  EXPECT_EQ(d.wait(5s).value_or(-1), 0) << d.log();
}

}  // namespace
}  // namespace headtrack
