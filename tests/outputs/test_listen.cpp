// headtrack-listen end to end: the binary on an ephemeral port, fed real datagrams, garbage and
// a sequence gap; its pose CSV, its per-pose output and its summary are checked.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <chrono>
#include <cstdlib>
#include <fstream>
#include <functional>
#include <future>
#include <sstream>
#include <sys/wait.h>
#include <thread>

#include "io/pose_csv.hpp"
#include "io/udp/datagram.hpp"
#include "tests/common/test_data.hpp"
#include "tests/outputs/sample_pose.hpp"
#include "tests/outputs/udp_test_socket.hpp"
#include "tools/listen/listen_report.hpp"

namespace headtrack {
namespace {

namespace fs = std::filesystem;

std::string slurp(const fs::path& f) {
  std::ifstream in(f);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

struct ListenRun {
  int rc = -1;
  std::string out, err;
};

// Starts the binary, waits for "listening on", calls feed(port), waits for it to exit.
ListenRun run_listen(const fs::path& dir, const std::string& extra_args, uint16_t port,
               const std::function<void()>& feed) {
  const fs::path bin = fs::path(HEADTRACK_BINARY_DIR) / "bin" / "headtrack-listen";
  fs::remove(dir / "err.txt");  // "listening on" must come from this run
  const std::string cmd = bin.string() + " --udp 127.0.0.1:" + std::to_string(port) + " " + extra_args +
                          " > " + (dir / "out.txt").string() + " 2> " + (dir / "err.txt").string();
  auto done = std::async(std::launch::async, [cmd] { return std::system(cmd.c_str()); });
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  while (slurp(dir / "err.txt").find("listening on") == std::string::npos &&
         std::chrono::steady_clock::now() < until)
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  feed();
  ListenRun r;
  if (done.wait_for(std::chrono::seconds(15)) != std::future_status::ready) return r;
  const int status = done.get();
  r.rc = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  r.out = slurp(dir / "out.txt");
  r.err = slurp(dir / "err.txt");
  return r;
}

TEST(Listen, EndToEndCsvAndSummary) {
  const auto dir = test::temp_dir("listen-e2e");
  const uint16_t port = test::free_udp_port();
  test::UdpTestSocket tx;
  const ListenRun r = run_listen(dir, "--count 19 --timeout 10 --csv " + (dir / "poses.csv").string(), port, [&] {
    const uint8_t junk[] = {'H', 'T', 'P', 'S', 1, 0};
    tx.send_to(port, junk, sizeof junk);  // truncated
    std::vector<uint8_t> big(3000, 0x55);
    tx.send_to(port, big.data(), big.size());  // oversized, unknown magic
    auto corrupt = udp::encode_pose(test::sample_pose(0));
    corrupt[120] ^= 0x10;
    tx.send_to(port, corrupt.data(), corrupt.size());  // CRC
    TrackerEvent e;
    e.type = EventType::sync_pulse;
    const auto ev = udp::encode_event(e);
    tx.send_to(port, ev.data(), ev.size());
    for (uint64_t s = 0; s < 20; ++s) {
      if (s == 5) continue;  // one datagram lost on the way
      PublishedPose p = test::sample_pose(s);
      p.frame_set = static_cast<int64_t>(100 + s);
      p.t_mid_exposure_realtime_ns += static_cast<int64_t>(s) * 16'666'667;
      p.t_publish_realtime_ns += static_cast<int64_t>(s) * 16'666'667;
      p.status = s == 7 ? PoseStatus::lost : PoseStatus::ok;
      const auto d = udp::encode_pose(p);
      tx.send_to(port, d.data(), d.size());
    }
  });
  ASSERT_EQ(r.rc, 0) << r.err;
  auto rows = load_pose_csv(dir / "poses.csv");
  ASSERT_TRUE(rows) << rows.error().message;
  ASSERT_EQ(rows->size(), 19u);
  EXPECT_EQ(rows->front().frame, 100);
  EXPECT_EQ(rows->back().frame, 119);
  EXPECT_EQ(rows->front().t_ns, test::sample_pose().t_mid_exposure_realtime_ns);
  EXPECT_NE(r.err.find("poses 19\n"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("sequence_gaps 1\n"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("bad_input 3\n"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("events 1\n"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("lost 1\n"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("latency_p50_ms 20.0"), std::string::npos) << r.err;  // the pose's own field
  // Piped: one line per pose.
  EXPECT_EQ(std::count(r.out.begin(), r.out.end(), '\n'), 19);
  fs::remove_all(dir);
}

TEST(Listen, JsonLinesAndTimeoutWithoutData) {
  const auto dir = test::temp_dir("listen-json");
  const uint16_t port = test::free_udp_port();
  test::UdpTestSocket tx;
  const ListenRun r = run_listen(dir, "--json --count 2", port, [&] {
    for (uint64_t s = 0; s < 2; ++s) {
      const auto d = udp::encode_pose(test::sample_pose(s));
      tx.send_to(port, d.data(), d.size());
    }
  });
  ASSERT_EQ(r.rc, 0) << r.err;
  std::istringstream lines(r.out);
  std::string line;
  int n = 0;
  while (std::getline(lines, line)) {
    const auto j = nlohmann::json::parse(line);
    EXPECT_EQ(j["sequence"].get<uint64_t>(), static_cast<uint64_t>(n));
    EXPECT_EQ(j["status"], "suspect");
    EXPECT_EQ(j["flags_text"], "high_velocity|camera_missing");
    EXPECT_EQ(j["q"].size(), 4u);
    EXPECT_DOUBLE_EQ(j["t_mm"][1].get<double>(), -2.5);
    ++n;
  }
  EXPECT_EQ(n, 2);

  const ListenRun t = run_listen(dir, "--timeout 0.5", test::free_udp_port(), [] {});
  EXPECT_EQ(t.rc, 3) << t.err;  // no pose at all
  EXPECT_NE(t.err.find("poses 0\n"), std::string::npos) << t.err;
  fs::remove_all(dir);
}

TEST(ListenStats, GapsReorderAndPercentiles) {
  listen::ListenStats s;
  for (uint64_t seq : {0, 1, 2, 6, 5, 7}) {
    ReceivedPose r;
    r.pose.sequence = seq;
    r.pose.t_mid_exposure_monotonic_ns = 0;
    r.pose.t_publish_monotonic_ns = static_cast<int64_t>(seq) * 1'000'000;
    r.t_received_monotonic_ns = static_cast<int64_t>(seq) * 10'000'000;
    s.add(r);
  }
  EXPECT_EQ(s.poses(), 6u);
  EXPECT_EQ(s.sequence_gaps(), 3u);  // 3, 4, 5 missing when 6 arrived
  EXPECT_EQ(s.out_of_order(), 1u);   // 5 came late
  EXPECT_EQ(s.lost(), 6u);           // default status is lost
  EXPECT_NEAR(*s.latency_percentile_ms(0), 0.0, 1e-9);
  EXPECT_NEAR(*s.latency_percentile_ms(100), 7.0, 1e-9);
  ReceivedPose igtl;  // transports without publish times: receive - mid-exposure (realtime)
  igtl.has_publish_time = false;
  igtl.pose.t_mid_exposure_realtime_ns = 1000;
  igtl.t_received_realtime_ns = 3'001'000;
  EXPECT_EQ(listen::latency_ns(igtl), 3'000'000);
  EXPECT_FALSE(listen::ListenStats().latency_percentile_ms(50));
}

}  // namespace
}  // namespace headtrack
