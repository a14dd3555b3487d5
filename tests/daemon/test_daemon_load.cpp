// Load: headtrackd at full rate (replay at maximum pace, every frame set tracked) publishing to
// 8 UDP receivers, 8 shared-memory readers and 8 OpenIGTLink clients at once (issue 5 "Bad input
// and load"): every receiver gets every pose, and neither the pipeline nor an output drops any.
#include <gtest/gtest.h>

#include <netinet/in.h>

#include <nlohmann/json.hpp>

#include "io/dataset.hpp"
#include "io/shm/headtrack_shm.h"
#include "io/udp/datagram.hpp"
#include "tests/common/test_data.hpp"
#include "tests/daemon/daemon_harness.hpp"

namespace headtrack {
namespace {

using namespace std::chrono_literals;

std::string run_ctl(const std::string& socket, const std::string& command) {
  const std::string cmd = std::string(HEADTRACK_BINARY_DIR) + "/bin/headtrackctl --socket " + socket + " " + command;
  std::string out;
  if (FILE* f = popen(cmd.c_str(), "r")) {
    char buf[4096];
    size_t n;
    while ((n = fread(buf, 1, sizeof buf, f)) > 0) out.append(buf, n);
    pclose(f);
  }
  return out;
}

// Drains an OpenIGTLink connection, counting TRANSFORM messages by their 58-byte headers.
struct IgtlClient {
  std::atomic<uint64_t> transforms{0};
  std::atomic<bool> connected{false};
  void run(int port, const std::atomic<bool>& stop) {
    int fd = -1;
    while (!stop && fd < 0) {
      fd = socket(AF_INET, SOCK_STREAM, 0);
      sockaddr_in a{};
      a.sin_family = AF_INET;
      a.sin_port = htons(uint16_t(port));
      a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
      if (connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) {
        close(fd);
        fd = -1;
        std::this_thread::sleep_for(5ms);
      }
    }
    if (fd < 0) return;
    connected = true;
    std::vector<uint8_t> buf;
    uint8_t chunk[65536];
    while (!stop) {
      pollfd p{fd, POLLIN, 0};
      if (poll(&p, 1, 20) <= 0) continue;
      const ssize_t n = read(fd, chunk, sizeof chunk);
      if (n <= 0) break;
      buf.insert(buf.end(), chunk, chunk + n);
      size_t off = 0;
      while (buf.size() - off >= 58) {
        uint64_t body = 0;
        for (int i = 0; i < 8; ++i) body = (body << 8) | buf[off + 42 + size_t(i)];  // big-endian BODY_SIZE
        if (buf.size() - off < 58 + body) break;
        if (std::memcmp(&buf[off + 2], "TRANSFORM", 9) == 0) ++transforms;
        off += 58 + body;
      }
      buf.erase(buf.begin(), buf.begin() + long(off));
    }
    close(fd);
  }
};

TEST(DaemonLoad, EightReceiversPerOutputAtFullRateLoseNothing) {
  const auto data = test::render_sim("daemon-load", "--rig mri2 --motion robot-steps-z --frames 40 --seed 5 --skin-detail 0.6");
  const auto dir = data.parent_path();
  ASSERT_FALSE(HasFailure());
  auto dataset = load_dataset(data);
  ASSERT_TRUE(dataset.ok());
  const size_t sets = dataset->frame_sets.size();

  std::vector<std::unique_ptr<test::UdpReceiver>> udp;
  std::string destinations = "[";
  for (int i = 0; i < 8; ++i) {
    udp.push_back(std::make_unique<test::UdpReceiver>());
    destinations += (i ? ",\"" : "\"") + udp.back()->destination() + "\"";
  }
  destinations += "]";
  const std::string shm_name = "/headtrack-load-" + std::to_string(getpid());
  const int igtl_port = 20000 + getpid() % 20000;
  const std::string socket = (dir / "control.sock").string();
  test::DaemonProcess d({"--set", "replay.dataset=" + data.string(), "--set", "replay.speed=0",
                         "--set", "pipeline.latest_frame_wins=false",
                         "--set", "daemon.exit_at_end_of_stream=false",
                         "--set", "udp.destinations=" + destinations,
                         "--set", "shm.name=" + shm_name,
                         "--set", "igtl.enabled=true", "--set", "igtl.port=" + std::to_string(igtl_port),
                         "--set", "daemon.control_socket=" + socket,
                         "--set", "daemon.state_dir=" + dir.string()},
                        {}, dir / "log");

  std::atomic<bool> stop{false};
  std::vector<std::thread> threads;
  std::vector<std::unique_ptr<IgtlClient>> igtl;
  for (int i = 0; i < 8; ++i) {
    igtl.push_back(std::make_unique<IgtlClient>());
    threads.emplace_back([&, c = igtl.back().get()] { c->run(igtl_port, stop); });
  }
  std::atomic<uint64_t> shm_poses{0}, shm_missed{0};
  for (int i = 0; i < 8; ++i)
    threads.emplace_back([&] {
      ht_shm_reader r{};
      while (!stop && ht_shm_open(&r, shm_name.c_str()) != HT_SHM_OK) std::this_thread::sleep_for(2ms);
      ht_shm_pose p;
      uint64_t missed = 0;
      while (!stop) {
        const int rc = ht_shm_read_next(&r, &p, &missed);
        shm_missed += missed;
        if (rc == HT_SHM_OK && p.frame_set >= 0) ++shm_poses;
        else if (rc != HT_SHM_OK) std::this_thread::sleep_for(200us);
      }
      ht_shm_close(&r);
    });

  // All frame sets tracked and delivered to every UDP receiver.
  std::vector<size_t> got(udp.size(), 0);
  const auto deadline = std::chrono::steady_clock::now() + 180s;
  auto done = [&] {
    for (size_t n : got)
      if (n < sets) return false;
    return true;
  };
  while (!done() && std::chrono::steady_clock::now() < deadline) {
    for (size_t i = 0; i < udp.size(); ++i)
      while (auto dg = udp[i]->receive(1ms))
        if (auto p = udp::decode_pose(*dg); p && p->frame_set >= 0) ++got[i];
  }
  std::this_thread::sleep_for(300ms);
  const auto stats = nlohmann::json::parse(run_ctl(socket, "stats --json"), nullptr, false);
  stop = true;
  for (auto& t : threads) t.join();
  d.signal(SIGTERM);
  ASSERT_EQ(d.wait(10s).value_or(-1), 0) << d.log();

  for (size_t i = 0; i < udp.size(); ++i) EXPECT_EQ(got[i], sets) << "udp receiver " << i;
  EXPECT_EQ(shm_poses.load(), 8 * sets);
  EXPECT_EQ(shm_missed.load(), 0u);
  for (size_t i = 0; i < igtl.size(); ++i) {
    EXPECT_TRUE(igtl[i]->connected) << "igtl client " << i;
    // A client connects while the first frames are processed: allow it to miss the first two.
    EXPECT_GE(igtl[i]->transforms.load() + 2, sets) << "igtl client " << i;
  }
  ASSERT_FALSE(stats.is_discarded());
  const auto& p = stats["pipeline"];
  EXPECT_EQ(p.value("dropped_behind", -1), 0);
  EXPECT_EQ(p.value("dropped_no_slot", -1), 0);
  EXPECT_EQ(p.value("map_skipped", -1), 0);
  for (const auto& [name, o] : stats["outputs"].items()) EXPECT_EQ(o.value("dropped", -1), 0) << name;
  EXPECT_EQ(stats["outputs"]["igtl"].value("clients", 0), 8);
}

}  // namespace
}  // namespace headtrack
