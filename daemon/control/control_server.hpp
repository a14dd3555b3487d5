// ControlServer: the daemon's local Unix stream socket, served by one poll() thread.
#pragma once

#include <sys/types.h>

#include <atomic>
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <thread>

#include "daemon/control/control_command.hpp"
#include "daemon/control/control_handler.hpp"
#include "pipeline/core/result.hpp"

namespace headtrack::daemon {

struct ControlServerOptions {
  std::filesystem::path socket_path = "/run/headtrack/control.sock";
  mode_t socket_mode = 0660;  // owner + group (technicians in group headtrack), never others
  std::chrono::milliseconds idle_timeout{5000};  // no complete request / no reply progress
  std::size_t max_clients = 16;
  std::size_t max_pending_reply_bytes = 256 * 1024;  // per client; beyond it the client is dropped
};

struct ControlServerStats {
  std::uint64_t accepted = 0;
  std::uint64_t rejected_busy = 0;     // over max_clients
  std::uint64_t requests = 0;
  std::uint64_t request_errors = 0;    // parse errors, too long, handler errors
  std::uint64_t timed_out = 0;         // idle clients dropped
  std::uint64_t dropped_slow = 0;      // clients that did not read their replies
  std::size_t connected = 0;
};

// Lifetime: start() binds and listens before returning, so a failure (path too long, another
// daemon listening, permission) is reported to the caller; the serving thread then runs until
// stop() or destruction. The handler is borrowed and must outlive the server.
// Socket path handling: <path>.lock is flock()ed for the server's life (two daemons starting
// at once cannot both pass the stale check); an existing socket file is removed only if
// nobody accepts a connection on it; a non-socket file at the path is never removed.
class ControlServer {
 public:
  static Result<std::unique_ptr<ControlServer>> start(ControlServerOptions options,
                                                      ControlHandler& handler);
  ~ControlServer();  // stop()
  ControlServer(const ControlServer&) = delete;
  ControlServer& operator=(const ControlServer&) = delete;

  // Wakes the thread through an eventfd, closes every client, removes the socket file (if it
  // is still ours) and joins. Returns within a few ms unless a handler call is in progress.
  void stop();

  const std::filesystem::path& socket_path() const { return options_.socket_path; }
  ControlServerStats stats() const;  // thread-safe snapshot

  struct Impl;

 private:
  ControlServer(ControlServerOptions options, ControlHandler& handler);
  Result<void> open();

  ControlServerOptions options_;
  std::unique_ptr<Impl> impl_;
  std::thread thread_;
};

// Executes one request line against handler and returns the reply line (without '\n').
// Pure apart from the handler call; the server uses it, tests and tools may too.
std::string handle_request(std::string_view line, ControlHandler& handler);

}  // namespace headtrack::daemon
