// ServiceNotifier / WatchdogKeeper against a fake $NOTIFY_SOCKET (AF_UNIX datagram).
#include <gtest/gtest.h>

#include <poll.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <cstdlib>
#include <cstring>
#include <thread>

#include "daemon/notify/service_notifier.hpp"
#include "daemon/notify/watchdog_keeper.hpp"
#include "tests/common/test_data.hpp"

namespace {

using namespace std::chrono_literals;
using headtrack::daemon::ServiceNotifier;
using headtrack::daemon::WatchdogKeeper;

class FakeSystemd {
 public:
  explicit FakeSystemd(const std::string& watchdog_usec) {
    dir_ = headtrack::test::temp_dir("notify");
    path_ = (dir_ / "notify.sock").string();
    fd_ = ::socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0);
    sockaddr_un addr{};
    addr.sun_family = AF_UNIX;
    std::strncpy(addr.sun_path, path_.c_str(), sizeof(addr.sun_path) - 1);
    bound_ = ::bind(fd_, reinterpret_cast<const sockaddr*>(&addr), sizeof addr) == 0;
    ::setenv("NOTIFY_SOCKET", path_.c_str(), 1);
    if (watchdog_usec.empty()) {
      ::unsetenv("WATCHDOG_USEC");
    } else {
      ::setenv("WATCHDOG_USEC", watchdog_usec.c_str(), 1);
    }
    ::unsetenv("WATCHDOG_PID");
  }
  ~FakeSystemd() {
    ::unsetenv("NOTIFY_SOCKET");
    ::unsetenv("WATCHDOG_USEC");
    ::close(fd_);
    std::filesystem::remove_all(dir_);
  }
  bool bound() const { return bound_; }
  // Every datagram received within `wait`.
  std::vector<std::string> drain(std::chrono::milliseconds wait = 50ms) {
    std::vector<std::string> out;
    pollfd p{fd_, POLLIN, 0};
    while (::poll(&p, 1, static_cast<int>(wait.count())) > 0) {
      char buf[4096];
      const ssize_t n = ::recv(fd_, buf, sizeof buf, 0);
      if (n <= 0) break;
      out.emplace_back(buf, static_cast<std::size_t>(n));
    }
    return out;
  }

 private:
  std::filesystem::path dir_;
  std::string path_;
  int fd_ = -1;
  bool bound_ = false;
};

TEST(ServiceNotifier, NoOpWithoutNotifySocket) {
  ::unsetenv("NOTIFY_SOCKET");
  ServiceNotifier n;
  EXPECT_FALSE(n.enabled());
  EXPECT_EQ(n.watchdog_interval(), 0us);
  EXPECT_TRUE(n.ready().ok());
  EXPECT_TRUE(n.watchdog_ping().ok());
  EXPECT_TRUE(n.stopping().ok());
  WatchdogKeeper keeper(n);
  EXPECT_TRUE(keeper.start().ok());  // no watchdog: no thread, nothing sent
  keeper.progress();
  keeper.stop();
}

TEST(ServiceNotifier, SendsEveryMessageInOrder) {
  FakeSystemd systemd("2000000");
  ASSERT_TRUE(systemd.bound());
  ServiceNotifier n;
  EXPECT_TRUE(n.enabled());
  EXPECT_EQ(n.watchdog_interval(), 2s);
  ASSERT_TRUE(n.extend_timeout(15s).ok());
  ASSERT_TRUE(n.status("waiting for cameras\nREADY=1").ok());
  ASSERT_TRUE(n.ready().ok());
  ASSERT_TRUE(n.reloading().ok());
  ASSERT_TRUE(n.watchdog_ping().ok());
  ASSERT_TRUE(n.watchdog_trigger().ok());
  ASSERT_TRUE(n.errno_(5).ok());
  ASSERT_TRUE(n.stopping().ok());
  EXPECT_EQ(systemd.drain(),
            (std::vector<std::string>{"EXTEND_TIMEOUT_USEC=15000000",
                                      "STATUS=waiting for cameras READY=1",  // newline flattened
                                      "READY=1", "RELOADING=1", "WATCHDOG=1", "WATCHDOG=trigger",
                                      "ERRNO=5", "STOPPING=1"}));
}

TEST(ServiceNotifier, ReportsADeadNotifySocket) {
  std::string path;
  {
    FakeSystemd systemd("");
    path = ::getenv("NOTIFY_SOCKET");
  }
  ::setenv("NOTIFY_SOCKET", path.c_str(), 1);  // points at a removed socket
  ServiceNotifier n;
  auto r = n.ready();
  ::unsetenv("NOTIFY_SOCKET");
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().message.find("READY=1"), std::string::npos) << r.error().message;
}

TEST(WatchdogKeeper, PingsOnlyAfterReadyAndOnlyWithProgress) {
  FakeSystemd systemd("2000000");
  ServiceNotifier n;
  WatchdogKeeper keeper(n);
  EXPECT_EQ(keeper.ping_period(), 1s);
  keeper.progress();
  EXPECT_FALSE(keeper.tick());  // before READY: never
  EXPECT_TRUE(systemd.drain().empty());
  ASSERT_TRUE(n.ready().ok());
  EXPECT_TRUE(keeper.tick());   // progress happened (even before READY): ping
  EXPECT_FALSE(keeper.tick());  // no progress since the last ping: no ping
  EXPECT_FALSE(keeper.tick());
  keeper.progress();
  keeper.progress();
  EXPECT_TRUE(keeper.tick());
  ASSERT_TRUE(n.stopping().ok());
  keeper.progress();
  EXPECT_FALSE(keeper.tick());  // after STOPPING: never
  EXPECT_EQ(keeper.pings_sent(), 2u);
  EXPECT_EQ(keeper.ticks_without_progress(), 2u);
  EXPECT_EQ(systemd.drain(),
            (std::vector<std::string>{"READY=1", "WATCHDOG=1", "WATCHDOG=1", "STOPPING=1"}));
}

TEST(WatchdogKeeper, TimerThreadPingsAtHalfThePeriodWhileProgressing) {
  FakeSystemd systemd("200000");  // 200 ms watchdog: ping every 100 ms
  ServiceNotifier n;
  WatchdogKeeper keeper(n);
  ASSERT_TRUE(keeper.start().ok());
  std::this_thread::sleep_for(250ms);
  for (int i = 0; i < 5; ++i) keeper.progress();  // progress, but not READY yet
  std::this_thread::sleep_for(150ms);
  EXPECT_TRUE(systemd.drain(0ms).empty());
  ASSERT_TRUE(n.ready().ok());
  // 600 ms of steady progress, then 400 ms of a stalled pipeline.
  const auto t0 = std::chrono::steady_clock::now();
  while (std::chrono::steady_clock::now() - t0 < 600ms) {
    keeper.progress();
    std::this_thread::sleep_for(10ms);
  }
  const auto progressing = systemd.drain(0ms);
  std::this_thread::sleep_for(400ms);
  const auto stalled = systemd.drain(0ms);
  const auto t_stop = std::chrono::steady_clock::now();
  keeper.stop();
  EXPECT_LT(std::chrono::steady_clock::now() - t_stop, 50ms);
  ASSERT_FALSE(progressing.empty());
  EXPECT_EQ(progressing.front(), "READY=1");
  const auto pings = std::count(progressing.begin(), progressing.end(), "WATCHDOG=1");
  EXPECT_GE(pings, 4);  // ~6 expected at 100 ms; leave room for a loaded CI machine
  EXPECT_LE(pings, 7);
  // At most one ping for progress made just before the stall, then silence.
  EXPECT_LE(std::count(stalled.begin(), stalled.end(), "WATCHDOG=1"), 1);
  EXPECT_GE(keeper.ticks_without_progress(), 2u);
}

}  // namespace
