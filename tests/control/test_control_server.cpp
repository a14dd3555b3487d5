// ControlServer on a real socket: round trips, permissions, hostile clients, start/stop rules.
#include <gtest/gtest.h>

#include <sys/stat.h>

#include <fstream>
#include <thread>

#include "daemon/control/control_server.hpp"
#include "socket_util.hpp"
#include "tests/common/test_data.hpp"

namespace {

using namespace std::chrono_literals;
using headtrack::daemon::ControlServer;
using headtrack::daemon::ControlServerOptions;
using headtrack::test::Conn;
using headtrack::test::FakeHandler;
using Clock = std::chrono::steady_clock;

class ControlServerTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = headtrack::test::temp_dir(::testing::UnitTest::GetInstance()->current_test_info()->name());
    options_.socket_path = dir_ / "c.sock";
  }
  void TearDown() override {
    server_.reset();
    std::filesystem::remove_all(dir_);
  }
  void start() {
    auto server = ControlServer::start(options_, handler_);
    ASSERT_TRUE(server.ok()) << server.error().message;
    server_ = std::move(server).value();
  }

  std::filesystem::path dir_;
  ControlServerOptions options_;
  FakeHandler handler_;
  std::unique_ptr<ControlServer> server_;
};

TEST_F(ControlServerTest, EveryCommandRoundTrips) {
  start();
  Conn c(options_.socket_path);
  ASSERT_TRUE(c.connected());
  auto status = c.request("status");
  EXPECT_EQ(status, (nlohmann::json{{"ok", true}, {"state", "tracking"}, {"fps", 30.0}}));
  auto stats = c.request("stats");
  EXPECT_EQ(stats["frames"]["in"], 10);
  EXPECT_EQ(c.request("reset-reference"), (nlohmann::json{{"ok", true}, {"reference_id", 4}}));
  EXPECT_EQ(c.request("db save /tmp/a.db")["file"], "/tmp/a.db");
  EXPECT_EQ(c.request("db load /tmp/a.db"), (nlohmann::json{{"ok", true}, {"landmarks", 120}}));
  EXPECT_EQ(c.request("db load /tmp/missing.db"),
            (nlohmann::json{{"ok", false}, {"error", "db load /tmp/missing.db: no such file"}}));
  EXPECT_EQ(c.request("record start")["dir"], "/var/lib/headtrack/rec-1");
  EXPECT_EQ(c.request("record start /data/r2")["dir"], "/data/r2");
  EXPECT_EQ(c.request("record stop"), (nlohmann::json{{"ok", true}}));
  EXPECT_EQ(c.request("ping"), (nlohmann::json{{"ok", true}, {"pong", true}}));
  auto help = c.request("help");
  ASSERT_TRUE(help["commands"].is_array());
  EXPECT_EQ(help["commands"].size(), 9u);
  auto bad = c.request("stauts");
  EXPECT_EQ(bad["ok"], false);
  EXPECT_NE(bad["error"].get<std::string>().find("unknown command 'stauts'"), std::string::npos);

  EXPECT_EQ(handler_.calls(), (std::vector<std::string>{
                                  "status", "stats", "reset-reference", "db save /tmp/a.db",
                                  "db load /tmp/a.db", "db load /tmp/missing.db", "record start",
                                  "record start /data/r2", "record stop"}));
  const auto s = server_->stats();
  EXPECT_EQ(s.requests, 12u);
  EXPECT_EQ(s.request_errors, 2u);
}

TEST_F(ControlServerTest, ReplyPutsOkFirst) {
  start();
  Conn c(options_.socket_path);
  ASSERT_TRUE(c.send_all("status\n"));
  EXPECT_EQ(c.read_line().rfind("{\"ok\":true,", 0), 0u);
  ASSERT_TRUE(c.send_all("nope\n"));
  EXPECT_EQ(c.read_line().rfind("{\"ok\":false,\"error\":", 0), 0u);
}

TEST_F(ControlServerTest, PipelinedRequestsAnsweredInOrder) {
  start();
  Conn c(options_.socket_path);
  std::string burst;
  for (int i = 0; i < 30; ++i) burst += (i % 2 == 0) ? "ping\n" : "record stop\r\n";
  ASSERT_TRUE(c.send_all(burst));
  for (int i = 0; i < 30; ++i) {
    auto reply = nlohmann::json::parse(c.read_line());
    EXPECT_EQ(reply.contains("pong"), i % 2 == 0) << i;
  }
}

TEST_F(ControlServerTest, HandlerExceptionCostsOneReply) {
  start();
  Conn c(options_.socket_path);
  auto reply = c.request("record start /x/throw");
  EXPECT_EQ(reply["ok"], false);
  EXPECT_EQ(reply["error"], "internal error in 'record start': boom");
  EXPECT_EQ(c.request("ping")["ok"], true);
}

TEST_F(ControlServerTest, SocketModeIs0660WhateverTheUmask) {
  const mode_t old = ::umask(0077);  // stricter than the unit's 0027: the server must not rely on it
  start();
  ::umask(old);
  struct stat st {};
  ASSERT_EQ(::lstat(options_.socket_path.c_str(), &st), 0);
  EXPECT_TRUE(S_ISSOCK(st.st_mode));
  EXPECT_EQ(st.st_mode & 07777, 0660u);
}

TEST_F(ControlServerTest, OversizedCommandGetsErrorThenClose) {
  start();
  {
    Conn c(options_.socket_path);
    ASSERT_TRUE(c.send_all(std::string(5000, 'a')));  // no newline at all
    auto reply = nlohmann::json::parse(c.read_line());
    EXPECT_EQ(reply["ok"], false);
    EXPECT_NE(reply["error"].get<std::string>().find("command too long"), std::string::npos);
    EXPECT_TRUE(c.closed_by_peer(1s));
  }
  {
    Conn c(options_.socket_path);
    ASSERT_TRUE(c.send_all(std::string(4097, 'a') + "\nping\n"));  // terminated but too long
    auto reply = nlohmann::json::parse(c.read_line());
    EXPECT_NE(reply["error"].get<std::string>().find("command too long"), std::string::npos);
    EXPECT_TRUE(c.closed_by_peer(1s));
  }
  Conn ok(options_.socket_path);
  EXPECT_EQ(ok.request("ping")["ok"], true);
}

TEST_F(ControlServerTest, HostileClientsNeverDelayAWellBehavedOne) {
  options_.max_pending_reply_bytes = 64 * 1024;
  handler_.set_status({{"state", "tracking"}}, 4096);  // ~4 KiB per reply: 1000 of them overflow
  start();
  Conn silent(options_.socket_path);  // connects, sends nothing
  ASSERT_TRUE(silent.connected());
  {
    Conn half(options_.socket_path);  // half a line, then vanishes
    ASSERT_TRUE(half.send_all("db sa"));
  }
  Conn deaf(options_.socket_path);  // never reads its replies
  std::string requests;
  for (int i = 0; i < 1000; ++i) requests += "status\n";
  std::size_t offered = 0;
  const auto until = Clock::now() + 2s;
  Conn good(options_.socket_path);
  ASSERT_TRUE(good.connected());
  Clock::duration worst{};
  int answered = 0;
  while (Clock::now() < until && (offered < requests.size() || answered < 50)) {
    if (offered < requests.size()) offered += deaf.send_some(requests.substr(offered, 8192));
    const auto t0 = Clock::now();
    auto reply = good.request("ping");
    worst = std::max(worst, Clock::now() - t0);
    ASSERT_EQ(reply["ok"], true);
    ++answered;
  }
  EXPECT_GE(answered, 50);
  EXPECT_LT(worst, 100ms) << "worst ping round trip "
                          << std::chrono::duration<double, std::milli>(worst).count() << " ms";
  // The deaf client piled up replies beyond the cap and was dropped; the others were not.
  const auto deadline = Clock::now() + 2s;
  while (server_->stats().dropped_slow == 0 && Clock::now() < deadline) std::this_thread::sleep_for(10ms);
  EXPECT_EQ(server_->stats().dropped_slow, 1u);
  EXPECT_EQ(good.request("status")["ok"], true);
}

TEST_F(ControlServerTest, IdleClientIsDropped) {
  options_.idle_timeout = 300ms;
  start();
  Conn silent(options_.socket_path);
  Conn slowloris(options_.socket_path);
  ASSERT_TRUE(slowloris.send_all("st"));
  const auto t0 = Clock::now();
  EXPECT_TRUE(silent.closed_by_peer(2s));
  EXPECT_TRUE(slowloris.closed_by_peer(2s));
  EXPECT_GE(Clock::now() - t0, 250ms);
  EXPECT_EQ(server_->stats().timed_out, 2u);
}

TEST_F(ControlServerTest, SixteenClientsServedSeventeenthRefused) {
  start();
  std::vector<std::unique_ptr<Conn>> clients;
  for (int i = 0; i < 16; ++i) {
    clients.push_back(std::make_unique<Conn>(options_.socket_path));
    ASSERT_TRUE(clients.back()->connected());
  }
  for (auto& c : clients) EXPECT_EQ(c->request("ping")["ok"], true);
  Conn extra(options_.socket_path);
  auto line = extra.read_line();
  ASSERT_FALSE(line.empty());
  auto reply = nlohmann::json::parse(line);
  EXPECT_EQ(reply["ok"], false);
  EXPECT_NE(reply["error"].get<std::string>().find("too many control clients"), std::string::npos);
  EXPECT_EQ(server_->stats().rejected_busy, 1u);
  clients.pop_back();  // a slot frees up
  std::this_thread::sleep_for(50ms);
  Conn again(options_.socket_path);
  EXPECT_EQ(again.request("ping")["ok"], true);
}

TEST_F(ControlServerTest, StopIsQuickWithClientsConnected) {
  start();
  std::vector<std::unique_ptr<Conn>> clients;
  for (int i = 0; i < 10; ++i) {
    clients.push_back(std::make_unique<Conn>(options_.socket_path));
    clients.back()->send_all("sta");
  }
  std::this_thread::sleep_for(50ms);
  const auto t0 = Clock::now();
  server_->stop();
  EXPECT_LT(Clock::now() - t0, 100ms);
  EXPECT_FALSE(std::filesystem::exists(options_.socket_path));
  for (auto& c : clients) EXPECT_TRUE(c->closed_by_peer(500ms));
}

TEST_F(ControlServerTest, TakesOverStaleSocketFile) {
  {
    Conn unused(dir_ / "nothing");  // just to make sure connecting to nothing fails
    EXPECT_FALSE(unused.connected());
  }
  const int fd = ::socket(AF_UNIX, SOCK_STREAM, 0);
  sockaddr_un addr{};
  addr.sun_family = AF_UNIX;
  std::strncpy(addr.sun_path, options_.socket_path.c_str(), sizeof(addr.sun_path) - 1);
  ASSERT_EQ(::bind(fd, reinterpret_cast<const sockaddr*>(&addr), sizeof addr), 0);
  ::close(fd);  // a crashed daemon leaves exactly this: a socket file nobody listens on
  ASSERT_TRUE(std::filesystem::is_socket(options_.socket_path));
  start();
  Conn c(options_.socket_path);
  EXPECT_EQ(c.request("ping")["ok"], true);
}

TEST_F(ControlServerTest, RefusesWhenAnotherProcessListens) {
  const int fd = ::socket(AF_UNIX, SOCK_STREAM, 0);
  sockaddr_un addr{};
  addr.sun_family = AF_UNIX;
  std::strncpy(addr.sun_path, options_.socket_path.c_str(), sizeof(addr.sun_path) - 1);
  ASSERT_EQ(::bind(fd, reinterpret_cast<const sockaddr*>(&addr), sizeof addr), 0);
  ASSERT_EQ(::listen(fd, 4), 0);
  auto refused = ControlServer::start(options_, handler_);
  ASSERT_FALSE(refused.ok());
  EXPECT_NE(refused.error().message.find("already listening"), std::string::npos)
      << refused.error().message;
  EXPECT_NE(refused.error().message.find(options_.socket_path.string()), std::string::npos);
  EXPECT_TRUE(std::filesystem::is_socket(options_.socket_path));  // the live socket is untouched
  ::close(fd);
}

TEST_F(ControlServerTest, SecondServerOnSamePathIsRefused) {
  start();
  auto second = ControlServer::start(options_, handler_);
  ASSERT_FALSE(second.ok());
  EXPECT_NE(second.error().message.find("already serving"), std::string::npos)
      << second.error().message;
  Conn c(options_.socket_path);
  EXPECT_EQ(c.request("ping")["ok"], true);  // the first keeps working
  server_.reset();
  start();  // and once it is gone the path can be served again
}

TEST_F(ControlServerTest, NeverRemovesANonSocketFile) {
  { std::ofstream(options_.socket_path) << "precious"; }
  auto refused = ControlServer::start(options_, handler_);
  ASSERT_FALSE(refused.ok());
  EXPECT_NE(refused.error().message.find("not a socket"), std::string::npos);
  EXPECT_TRUE(std::filesystem::is_regular_file(options_.socket_path));
}

TEST_F(ControlServerTest, PathTooLongNamesThePath) {
  options_.socket_path = dir_ / std::string(120, 'p');
  auto refused = ControlServer::start(options_, handler_);
  ASSERT_FALSE(refused.ok());
  EXPECT_NE(refused.error().message.find("longer than 107 bytes"), std::string::npos);
}

}  // namespace
