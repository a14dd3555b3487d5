// headtrackctl end to end: the real binary against a ControlServer with a fake handler.
#include <gtest/gtest.h>

#include <fcntl.h>
#include <poll.h>
#include <spawn.h>
#include <sys/wait.h>

#include "daemon/control/control_server.hpp"
#include "socket_util.hpp"
#include "tests/common/test_data.hpp"

extern char** environ;

namespace {

using headtrack::daemon::ControlServer;
using headtrack::daemon::ControlServerOptions;
using headtrack::test::FakeHandler;

struct Run {
  int code = -1;
  std::string out;
  std::string err;
};

// Runs headtrackctl with args; env_socket (if not empty) becomes $HEADTRACK_CONTROL_SOCKET.
Run run_ctl(const std::vector<std::string>& args, const std::string& env_socket = "") {
  int out_pipe[2];
  int err_pipe[2];
  if (::pipe2(out_pipe, O_CLOEXEC) != 0 || ::pipe2(err_pipe, O_CLOEXEC) != 0) return {};
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_adddup2(&actions, out_pipe[1], 1);
  posix_spawn_file_actions_adddup2(&actions, err_pipe[1], 2);
  std::vector<std::string> env_strings;
  for (char** e = environ; *e != nullptr; ++e) {
    if (std::string_view(*e).rfind("HEADTRACK_CONTROL_SOCKET=", 0) != 0) env_strings.emplace_back(*e);
  }
  if (!env_socket.empty()) env_strings.push_back("HEADTRACK_CONTROL_SOCKET=" + env_socket);
  std::vector<char*> envp;
  for (auto& s : env_strings) envp.push_back(s.data());
  envp.push_back(nullptr);
  std::vector<std::string> argv_strings{HEADTRACKCTL_PATH};
  argv_strings.insert(argv_strings.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (auto& s : argv_strings) argv.push_back(s.data());
  argv.push_back(nullptr);
  pid_t pid = -1;
  const int rc = ::posix_spawn(&pid, HEADTRACKCTL_PATH, &actions, nullptr, argv.data(), envp.data());
  posix_spawn_file_actions_destroy(&actions);
  ::close(out_pipe[1]);
  ::close(err_pipe[1]);
  Run result;
  if (rc == 0) {
    pollfd fds[2] = {{out_pipe[0], POLLIN, 0}, {err_pipe[0], POLLIN, 0}};
    std::string* sinks[2] = {&result.out, &result.err};
    int open_fds = 2;
    while (open_fds > 0 && ::poll(fds, 2, 10000) > 0) {
      for (int i = 0; i < 2; ++i) {
        if (fds[i].fd < 0 || fds[i].revents == 0) continue;
        char buf[4096];
        const ssize_t n = ::read(fds[i].fd, buf, sizeof buf);
        if (n > 0) {
          sinks[i]->append(buf, static_cast<std::size_t>(n));
        } else {
          fds[i].fd = -1;
          --open_fds;
        }
      }
    }
    int status = 0;
    ::waitpid(pid, &status, 0);
    result.code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  }
  ::close(out_pipe[0]);
  ::close(err_pipe[0]);
  return result;
}

class CtlTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = headtrack::test::temp_dir(std::string("ctl-") +
                                     ::testing::UnitTest::GetInstance()->current_test_info()->name());
    options_.socket_path = dir_ / "c.sock";
    handler_.set_status(nlohmann::json::parse(R"({"state":"lost","fps":0.0,"tracked_percent":42.0,
        "latency_ms":{"p50":10.0,"p99":20.0},"cameras":[{"name":"cam0","fps":30,"errors":2}],
        "recording":{"active":false},"last_error":"cam1 timeout"})"));
    auto server = ControlServer::start(options_, handler_);
    ASSERT_TRUE(server.ok()) << server.error().message;
    server_ = std::move(server).value();
    sock_ = options_.socket_path.string();
  }
  void TearDown() override {
    server_.reset();
    std::filesystem::remove_all(dir_);
  }
  std::filesystem::path dir_;
  ControlServerOptions options_;
  FakeHandler handler_;
  std::unique_ptr<ControlServer> server_;
  std::string sock_;
};

TEST_F(CtlTest, StatusHumanAndJson) {
  auto human = run_ctl({"--socket", sock_, "status"});
  EXPECT_EQ(human.code, 0) << human.err;
  EXPECT_NE(human.out.find("state       lost\n"), std::string::npos) << human.out;
  EXPECT_NE(human.out.find("tracked     42.0 %\n"), std::string::npos) << human.out;
  EXPECT_NE(human.out.find("  cam0      30.0 fps   2 errors\n"), std::string::npos) << human.out;
  EXPECT_NE(human.out.find("last error  cam1 timeout\n"), std::string::npos) << human.out;
  auto json = run_ctl({"--socket", sock_, "status", "--json"});
  EXPECT_EQ(json.code, 0) << json.err;
  auto parsed = nlohmann::json::parse(json.out);
  EXPECT_EQ(parsed["ok"], true);
  EXPECT_EQ(parsed["state"], "lost");
}

TEST_F(CtlTest, EnvironmentSelectsTheSocket) {
  auto r = run_ctl({"ping"}, sock_);
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("pong from " + sock_), std::string::npos) << r.out;
}

TEST_F(CtlTest, CommandsReachTheHandlerWithAbsolutePaths) {
  const auto cwd = std::filesystem::current_path();
  EXPECT_EQ(run_ctl({"--socket", sock_, "reset-reference"}).code, 0);
  EXPECT_EQ(run_ctl({"--socket", sock_, "db", "save", "maps/a.db"}).code, 0);
  EXPECT_EQ(run_ctl({"--socket", sock_, "db", "load", "/tmp/b.db"}).code, 0);
  EXPECT_EQ(run_ctl({"--socket", sock_, "record", "start"}).code, 0);
  EXPECT_EQ(run_ctl({"--socket", sock_, "record", "start", "/data/r"}).code, 0);
  EXPECT_EQ(run_ctl({"--socket", sock_, "record", "stop"}).code, 0);
  auto stats = run_ctl({"--socket", sock_, "stats"});
  EXPECT_EQ(stats.code, 0);
  EXPECT_NE(stats.out.find("frames.in"), std::string::npos) << stats.out;
  EXPECT_EQ(handler_.calls(),
            (std::vector<std::string>{"reset-reference", "db save " + (cwd / "maps/a.db").string(),
                                      "db load /tmp/b.db", "record start", "record start /data/r",
                                      "record stop", "stats"}));
}

TEST_F(CtlTest, DaemonErrorExitsOne) {
  auto r = run_ctl({"--socket", sock_, "db", "load", "/tmp/missing.db"});
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("no such file"), std::string::npos) << r.err;
}

TEST_F(CtlTest, NoDaemonExits69) {
  auto missing = run_ctl({"--socket", (dir_ / "absent.sock").string(), "status"});
  EXPECT_EQ(missing.code, 69);
  EXPECT_NE(missing.err.find("headtrackd is not running"), std::string::npos) << missing.err;
  server_.reset();
  // A stale socket file (nobody listening) must read the same as no daemon.
  const int fd = ::socket(AF_UNIX, SOCK_STREAM, 0);
  sockaddr_un addr{};
  addr.sun_family = AF_UNIX;
  std::strncpy(addr.sun_path, sock_.c_str(), sizeof(addr.sun_path) - 1);
  ASSERT_EQ(::bind(fd, reinterpret_cast<const sockaddr*>(&addr), sizeof addr), 0);
  ::close(fd);
  auto refused = run_ctl({"--socket", sock_, "ping"});
  EXPECT_EQ(refused.code, 69);
  EXPECT_NE(refused.err.find("not running"), std::string::npos) << refused.err;
}

TEST_F(CtlTest, UsageErrorsExit64) {
  EXPECT_EQ(run_ctl({"--socket", sock_, "frobnicate"}).code, 64);
  EXPECT_EQ(run_ctl({"--socket", sock_, "db", "save"}).code, 64);
  EXPECT_EQ(run_ctl({"--socket", sock_, "db", "save", "/a b.db"}).code, 64);
  EXPECT_EQ(run_ctl({"--help"}).code, 0);
  EXPECT_TRUE(handler_.calls().empty());
}

}  // namespace
