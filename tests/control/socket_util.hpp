// Test helpers: raw Unix-socket clients and a recording fake ControlHandler.
#pragma once

#include <poll.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <chrono>
#include <cstring>
#include <filesystem>
#include <mutex>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "daemon/control/control_handler.hpp"

namespace headtrack::test {

class Conn {
 public:
  explicit Conn(const std::filesystem::path& path) {
    fd_ = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
    sockaddr_un addr{};
    addr.sun_family = AF_UNIX;
    std::strncpy(addr.sun_path, path.c_str(), sizeof(addr.sun_path) - 1);
    connected_ = ::connect(fd_, reinterpret_cast<const sockaddr*>(&addr), sizeof addr) == 0;
  }
  ~Conn() { close(); }
  Conn(const Conn&) = delete;
  Conn& operator=(const Conn&) = delete;
  bool connected() const { return connected_; }
  int fd() const { return fd_; }
  void close() {
    if (fd_ >= 0) ::close(fd_);
    fd_ = -1;
  }
  bool send_all(const std::string& data) {
    std::size_t sent = 0;
    while (sent < data.size()) {
      const ssize_t n = ::send(fd_, data.data() + sent, data.size() - sent, MSG_NOSIGNAL);
      if (n <= 0) return false;
      sent += static_cast<std::size_t>(n);
    }
    return true;
  }
  // Non-blocking-ish send used by the "never reads" client: stops when the socket is full.
  std::size_t send_some(const std::string& data) {
    const ssize_t n = ::send(fd_, data.data(), data.size(), MSG_NOSIGNAL | MSG_DONTWAIT);
    return n > 0 ? static_cast<std::size_t>(n) : 0;
  }
  // One line (without '\n'), or "" on timeout/EOF.
  std::string read_line(std::chrono::milliseconds timeout = std::chrono::milliseconds(2000)) {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    for (;;) {
      const auto nl = buffer_.find('\n');
      if (nl != std::string::npos) {
        std::string line = buffer_.substr(0, nl);
        buffer_.erase(0, nl + 1);
        return line;
      }
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
          deadline - std::chrono::steady_clock::now());
      if (left.count() <= 0) return "";
      pollfd p{fd_, POLLIN, 0};
      if (::poll(&p, 1, static_cast<int>(left.count())) <= 0) return "";
      char buf[65536];
      const ssize_t n = ::recv(fd_, buf, sizeof buf, 0);
      if (n <= 0) return "";
      buffer_.append(buf, static_cast<std::size_t>(n));
    }
  }
  nlohmann::json request(const std::string& line) {
    if (!send_all(line + "\n")) return nullptr;
    const std::string reply = read_line();
    if (reply.empty()) return nullptr;
    return nlohmann::json::parse(reply);
  }
  // True when the server closed the connection (EOF) within timeout.
  bool closed_by_peer(std::chrono::milliseconds timeout) {
    pollfd p{fd_, POLLIN, 0};
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    while (std::chrono::steady_clock::now() < deadline) {
      if (::poll(&p, 1, 50) > 0) {
        char buf[65536];
        const ssize_t n = ::recv(fd_, buf, sizeof buf, MSG_DONTWAIT);
        if (n == 0 || (n < 0 && errno == ECONNRESET)) return true;
      }
    }
    return false;
  }

 private:
  int fd_ = -1;
  bool connected_ = false;
  std::string buffer_;
};

class FakeHandler : public daemon::ControlHandler {
 public:
  nlohmann::json status() override {
    std::lock_guard lock(mutex_);
    calls_.push_back("status");
    nlohmann::json s = status_;
    if (padding_ > 0) s["padding"] = std::string(padding_, 'x');
    return s;
  }
  nlohmann::json stats() override {
    record("stats");
    return {{"frames", {{"in", 10}, {"out", 9}}}, {"queues", {{"detect", 2}}}};
  }
  Result<nlohmann::json> reset_reference() override {
    record("reset-reference");
    return nlohmann::json{{"reference_id", 4}};
  }
  Result<nlohmann::json> db_save(const std::filesystem::path& file) override {
    record("db save " + file.string());
    return nlohmann::json{{"landmarks", 120}, {"file", file.string()}};
  }
  Result<nlohmann::json> db_load(const std::filesystem::path& file) override {
    record("db load " + file.string());
    if (file.filename() == "missing.db") return make_error("db load " + file.string() + ": no such file");
    return nlohmann::json{{"landmarks", 120}};
  }
  Result<nlohmann::json> record_start(const std::optional<std::filesystem::path>& dir) override {
    record("record start" + (dir ? " " + dir->string() : std::string()));
    if (!dir) return nlohmann::json{{"dir", "/var/lib/headtrack/rec-1"}};
    if (dir->filename() == "throw") throw std::runtime_error("boom");
    return nlohmann::json{{"dir", dir->string()}};
  }
  Result<nlohmann::json> record_stop() override {
    record("record stop");
    return nlohmann::json::object();
  }

  std::vector<std::string> calls() {
    std::lock_guard lock(mutex_);
    return calls_;
  }
  void set_status(nlohmann::json s, std::size_t padding = 0) {
    std::lock_guard lock(mutex_);
    status_ = std::move(s);
    padding_ = padding;
  }

 private:
  void record(std::string call) {
    std::lock_guard lock(mutex_);
    calls_.push_back(std::move(call));
  }
  std::mutex mutex_;
  std::vector<std::string> calls_;
  nlohmann::json status_ = {{"state", "tracking"}, {"fps", 30.0}};
  std::size_t padding_ = 0;
};

}  // namespace headtrack::test
