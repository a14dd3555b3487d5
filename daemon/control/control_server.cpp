// Control server: non-blocking Unix stream socket, one poll() thread, bounded per-client state,
// so a stalled, vanished or non-reading client never delays the others.
#include "daemon/control/control_server.hpp"

#include <fcntl.h>
#include <poll.h>
#include <sys/eventfd.h>
#include <sys/file.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <exception>
#include <mutex>
#include <system_error>
#include <vector>

namespace headtrack::daemon {
namespace {

using Clock = std::chrono::steady_clock;

// Requests answered per client per poll round: a client pipelining many requests gets its turn
// without starving the others (each answer costs a handler call).
constexpr int kLinesPerRound = 8;
constexpr std::size_t kReadChunk = 4096;

std::string errno_text(int err) { return std::strerror(err); }

using Ordered = nlohmann::ordered_json;

// Replies keep "ok" first so a human reading socat output sees the verdict at once.
Ordered error_reply(const std::string& message) {
  Ordered reply;
  reply["ok"] = false;
  reply["error"] = message;
  return reply;
}

Ordered ok_reply(const nlohmann::json& body) {
  Ordered reply;
  reply["ok"] = true;
  if (body.is_object()) {
    for (const auto& [key, value] : body.items()) {
      if (key != "ok") reply[key] = value;
    }
  } else if (!body.is_null()) {
    reply["result"] = body;
  }
  return reply;
}

Ordered from_result(const Result<nlohmann::json>& result) {
  if (!result) return error_reply(result.error().message);
  return ok_reply(result.value());
}

std::string dump_line(const Ordered& reply) {
  // replace: a handler string with invalid UTF-8 (e.g. a device name) must not throw here.
  return reply.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace) + "\n";
}

std::string too_long_reply() {
  return dump_line(error_reply("command too long (over " + std::to_string(kMaxCommandBytes) +
                               " bytes)"));
}

struct Answer {
  std::string line;  // with '\n'
  bool ok = false;
};

Answer answer(std::string_view request, ControlHandler& handler) {
  auto parsed = parse_command(request);
  if (!parsed) return {dump_line(error_reply(parsed.error().message)), false};
  const ControlCommand& command = parsed.value();
  Ordered reply;
  try {
    switch (command.verb) {
      case ControlVerb::status: reply = ok_reply(handler.status()); break;
      case ControlVerb::stats: reply = ok_reply(handler.stats()); break;
      case ControlVerb::reset_reference: reply = from_result(handler.reset_reference()); break;
      case ControlVerb::db_save: reply = from_result(handler.db_save(*command.path)); break;
      case ControlVerb::db_load: reply = from_result(handler.db_load(*command.path)); break;
      case ControlVerb::record_start: {
        std::optional<std::filesystem::path> dir;
        if (command.path) dir = *command.path;
        reply = from_result(handler.record_start(dir));
        break;
      }
      case ControlVerb::record_stop: reply = from_result(handler.record_stop()); break;
      case ControlVerb::ping: reply = ok_reply(nlohmann::json{{"pong", true}}); break;
      case ControlVerb::help: reply = ok_reply(nlohmann::json{{"commands", command_usage()}}); break;
    }
  } catch (const std::exception& e) {
    // The handler is daemon code: its bug must cost one reply, not the control thread.
    reply = error_reply(std::string("internal error in '") + std::string(verb_name(command.verb)) +
                        "': " + e.what());
  }
  const bool ok = reply["ok"].get<bool>();
  return {dump_line(reply), ok};
}

bool fill_address(const std::filesystem::path& path, sockaddr_un& addr) {
  const std::string& native = path.native();
  if (native.empty() || native.size() >= sizeof(addr.sun_path)) return false;
  std::memset(&addr, 0, sizeof addr);
  addr.sun_family = AF_UNIX;
  std::memcpy(addr.sun_path, native.c_str(), native.size() + 1);
  return true;
}

void close_fd(int& fd) {
  if (fd >= 0) ::close(fd);
  fd = -1;
}

struct Client {
  int fd = -1;
  std::string in;
  std::string out;
  std::size_t out_sent = 0;
  Clock::time_point last_activity;
  bool read_closed = false;        // peer sent EOF, or we stopped reading (too long)
  bool close_after_flush = false;  // reply queued, then close (too long / EOF)
  bool dead = false;
  bool has_complete_line() const { return !read_closed && in.find('\n') != std::string::npos; }
  std::size_t pending() const { return out.size() - out_sent; }
};

}  // namespace

std::string handle_request(std::string_view line, ControlHandler& handler) {
  std::string reply = answer(line, handler).line;
  reply.pop_back();
  return reply;
}

struct ControlServer::Impl {
  explicit Impl(ControlHandler& h) : handler(h) {}
  ~Impl() { cleanup(); }

  ControlHandler& handler;
  ControlServerOptions options;
  int listen_fd = -1;
  int wake_fd = -1;
  int lock_fd = -1;
  dev_t socket_dev = 0;
  ino_t socket_ino = 0;
  bool socket_created = false;
  std::vector<Client> clients;

  mutable std::mutex stats_mutex;
  ControlServerStats stats;

  template <typename F>
  void count(F&& update) {
    std::lock_guard lock(stats_mutex);
    update(stats);
  }

  void cleanup() {
    for (auto& client : clients) close_fd(client.fd);
    clients.clear();
    close_fd(listen_fd);
    if (socket_created) {
      // Remove the file only if it is still the one we bound (a successor may own the path).
      struct stat st {};
      if (::lstat(options.socket_path.c_str(), &st) == 0 && st.st_dev == socket_dev &&
          st.st_ino == socket_ino) {
        ::unlink(options.socket_path.c_str());
      }
      socket_created = false;
    }
    close_fd(wake_fd);
    close_fd(lock_fd);  // the lock file stays: unlinking it would reopen the start-up race
    count([](ControlServerStats& s) { s.connected = 0; });
  }

  void drop(Client& client) {
    close_fd(client.fd);
    client.dead = true;
  }

  void queue(Client& client, const std::string& line) {
    if (client.pending() + line.size() > options.max_pending_reply_bytes) {
      count([](ControlServerStats& s) { ++s.dropped_slow; });
      drop(client);
      return;
    }
    if (client.out_sent > 0 && client.out_sent == client.out.size()) {
      client.out.clear();
      client.out_sent = 0;
    }
    client.out += line;
  }

  void flush(Client& client, Clock::time_point now) {
    while (!client.dead && client.pending() > 0) {
      const ssize_t n = ::send(client.fd, client.out.data() + client.out_sent, client.pending(),
                               MSG_NOSIGNAL | MSG_DONTWAIT);
      if (n > 0) {
        client.out_sent += static_cast<std::size_t>(n);
        client.last_activity = now;
      } else if (n < 0 && errno == EINTR) {
        continue;
      } else if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) {
        break;
      } else {
        drop(client);  // EPIPE / ECONNRESET: the client went away
      }
    }
    if (!client.dead && client.pending() == 0) {
      client.out.clear();
      client.out_sent = 0;
      if (client.close_after_flush && !client.has_complete_line()) drop(client);
    }
  }

  void answer_lines(Client& client, Clock::time_point now) {
    for (int served = 0; served < kLinesPerRound && !client.dead; ++served) {
      const std::size_t newline = client.in.find('\n');
      if (newline == std::string::npos) break;
      const bool too_long = newline > kMaxCommandBytes;
      const Answer reply = too_long ? Answer{too_long_reply(), false}
                                    : answer(std::string_view(client.in).substr(0, newline), handler);
      client.in.erase(0, newline + 1);
      client.last_activity = now;
      count([ok = reply.ok](ControlServerStats& s) {
        ++s.requests;
        if (!ok) ++s.request_errors;
      });
      queue(client, reply.line);
      if (too_long) {
        stop_reading(client);
        break;
      }
    }
  }

  void stop_reading(Client& client) {
    client.read_closed = true;
    client.close_after_flush = true;
    client.in.clear();
  }

  void read_from(Client& client) {
    char buf[kReadChunk];
    const ssize_t n = ::recv(client.fd, buf, sizeof buf, MSG_DONTWAIT);
    if (n > 0) {
      client.in.append(buf, static_cast<std::size_t>(n));
      // An over-long line is refused as soon as it is known, not when (if ever) '\n' arrives.
      if (client.in.find('\n') == std::string::npos && client.in.size() > kMaxCommandBytes) {
        count([](ControlServerStats& s) {
          ++s.requests;
          ++s.request_errors;
        });
        queue(client, too_long_reply());
        stop_reading(client);
      }
    } else if (n == 0) {
      // EOF: finish answering complete lines, discard a half line, close after the replies.
      const std::size_t last_newline = client.in.rfind('\n');
      client.in.resize(last_newline == std::string::npos ? 0 : last_newline + 1);
      client.close_after_flush = true;
      if (client.in.empty()) client.read_closed = true;
    } else if (errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR) {
      drop(client);
    }
  }

  void accept_all(Clock::time_point now) {
    for (;;) {
      const int fd = ::accept4(listen_fd, nullptr, nullptr, SOCK_NONBLOCK | SOCK_CLOEXEC);
      if (fd < 0) return;  // EAGAIN, or a transient error (EMFILE, ECONNABORTED): retry next round
      if (clients.size() >= options.max_clients) {
        const std::string busy = dump_line(error_reply(
            "too many control clients (" + std::to_string(options.max_clients) + "), try again"));
        count([](ControlServerStats& s) { ++s.rejected_busy; });
        (void)!::send(fd, busy.data(), busy.size(), MSG_NOSIGNAL | MSG_DONTWAIT);
        ::close(fd);
        continue;
      }
      Client client;
      client.fd = fd;
      client.last_activity = now;
      clients.push_back(std::move(client));
      count([](ControlServerStats& s) { ++s.accepted; });
    }
  }

  void run() {
    std::vector<pollfd> fds;
    for (;;) {
      const auto now = Clock::now();
      bool work_buffered = false;
      int timeout_ms = -1;
      fds.clear();
      fds.push_back({wake_fd, POLLIN, 0});
      fds.push_back({listen_fd, POLLIN, 0});
      for (const Client& client : clients) {
        short events = 0;
        // Read only when no complete line is waiting: bounds the input buffer per client.
        if (!client.read_closed && !client.has_complete_line() && !client.close_after_flush) {
          events |= POLLIN;
        }
        if (client.pending() > 0) events |= POLLOUT;
        if (client.has_complete_line()) work_buffered = true;
        fds.push_back({client.fd, events, 0});
        const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
            client.last_activity + options.idle_timeout - now);
        const int left_ms = static_cast<int>(std::max<std::int64_t>(0, left.count() + 1));
        timeout_ms = timeout_ms < 0 ? left_ms : std::min(timeout_ms, left_ms);
      }
      if (work_buffered) timeout_ms = 0;

      const int ready = ::poll(fds.data(), fds.size(), timeout_ms);
      if (ready < 0 && errno != EINTR) return;  // cannot happen with valid fds; stop serving
      if (fds[0].revents & POLLIN) return;
      const auto after = Clock::now();

      // fds[2 + i] belongs to clients[i]: accept only after this loop so indices stay valid.
      for (std::size_t i = 0; i < clients.size(); ++i) {
        Client& client = clients[i];
        const short revents = ready > 0 ? fds[2 + i].revents : 0;
        if (revents & (POLLERR | POLLNVAL)) {
          drop(client);
          continue;
        }
        if (revents & (POLLIN | POLLHUP)) {
          if (!client.read_closed && !client.close_after_flush) {
            read_from(client);
          } else if ((revents & POLLHUP) && !(revents & POLLIN)) {
            drop(client);  // peer fully gone: replies can no longer be delivered
            continue;
          }
        }
        if (!client.dead) answer_lines(client, after);
        if (!client.dead) flush(client, after);
        if (!client.dead && client.close_after_flush && client.pending() == 0 &&
            !client.has_complete_line()) {
          drop(client);
        }
        if (!client.dead && after - client.last_activity >= options.idle_timeout) {
          count([](ControlServerStats& s) { ++s.timed_out; });
          drop(client);
        }
      }
      clients.erase(std::remove_if(clients.begin(), clients.end(),
                                   [](const Client& c) { return c.dead; }),
                    clients.end());
      if (ready > 0 && (fds[1].revents & POLLIN)) accept_all(after);
      count([this](ControlServerStats& s) { s.connected = clients.size(); });
    }
  }
};

ControlServer::ControlServer(ControlServerOptions options, ControlHandler& handler)
    : options_(std::move(options)), impl_(std::make_unique<Impl>(handler)) {
  impl_->options = options_;
}

ControlServer::~ControlServer() { stop(); }

Result<std::unique_ptr<ControlServer>> ControlServer::start(ControlServerOptions options,
                                                            ControlHandler& handler) {
  if (options.max_clients == 0) return make_error("control server: max_clients must be > 0");
  if (options.idle_timeout.count() <= 0) {
    return make_error("control server: idle_timeout must be > 0 ms");
  }
  std::unique_ptr<ControlServer> server(new ControlServer(std::move(options), handler));
  if (auto opened = server->open(); !opened) return opened.error();
  try {
    server->thread_ = std::thread([impl = server->impl_.get()] { impl->run(); });
  } catch (const std::system_error& e) {
    return make_error(std::string("control server: cannot start thread: ") + e.what());
  }
  return server;
}

Result<void> ControlServer::open() {
  Impl& s = *impl_;
  const std::filesystem::path& path = options_.socket_path;
  const std::string where = "control socket " + path.string();
  sockaddr_un addr{};
  if (!fill_address(path, addr)) {
    return make_error(where + ": path is empty or longer than " +
                      std::to_string(sizeof(addr.sun_path) - 1) + " bytes");
  }

  const std::string lock_path = path.string() + ".lock";
  s.lock_fd = ::open(lock_path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC | O_NOFOLLOW, 0660);
  if (s.lock_fd < 0) return make_error(where + ": cannot open lock " + lock_path + ": " + errno_text(errno));
  if (::flock(s.lock_fd, LOCK_EX | LOCK_NB) != 0) {
    const int err = errno;
    if (err == EWOULDBLOCK) {
      return make_error(where + ": another headtrackd is already serving it (lock " + lock_path +
                        " is held)");
    }
    return make_error(where + ": cannot lock " + lock_path + ": " + errno_text(err));
  }

  struct stat st {};
  if (::lstat(path.c_str(), &st) == 0) {
    if (!S_ISSOCK(st.st_mode)) {
      return make_error(where + ": path exists and is not a socket; not removing it");
    }
    // Probe: a listener accepts (or queues) us, a stale file refuses. Non-blocking, so a full
    // backlog (EAGAIN) counts as "someone listens" instead of blocking start-up.
    const int probe = ::socket(AF_UNIX, SOCK_STREAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
    if (probe < 0) return make_error(where + ": socket(): " + errno_text(errno));
    const int rc = ::connect(probe, reinterpret_cast<const sockaddr*>(&addr), sizeof addr);
    const int err = rc == 0 ? 0 : errno;
    ::close(probe);
    if (rc == 0 || err == EAGAIN || err == EINPROGRESS) {
      return make_error(where + ": another process is already listening on it; is headtrackd "
                        "already running?");
    }
    if (err != ECONNREFUSED) return make_error(where + ": cannot probe existing socket: " + errno_text(err));
    if (::unlink(path.c_str()) != 0 && errno != ENOENT) {
      return make_error(where + ": cannot remove stale socket: " + errno_text(errno));
    }
  } else if (errno != ENOENT) {
    return make_error(where + ": " + errno_text(errno));
  }

  s.listen_fd = ::socket(AF_UNIX, SOCK_STREAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
  if (s.listen_fd < 0) return make_error(where + ": socket(): " + errno_text(errno));
  // The socket inode's mode, masked by the umask, becomes the file's mode at bind(): setting it
  // first means the file is never more open than socket_mode, without touching the
  // process-wide umask (other threads may be creating files).
  if (::fchmod(s.listen_fd, options_.socket_mode) != 0) {
    return make_error(where + ": fchmod(): " + errno_text(errno));
  }
  if (::bind(s.listen_fd, reinterpret_cast<const sockaddr*>(&addr), sizeof addr) != 0) {
    return make_error(where + ": bind(): " + errno_text(errno));
  }
  s.socket_created = true;
  if (::lstat(path.c_str(), &st) != 0) return make_error(where + ": stat after bind: " + errno_text(errno));
  s.socket_dev = st.st_dev;
  s.socket_ino = st.st_ino;
  // Undo the umask's narrowing, before listen() so no client connects under another mode.
  if (::chmod(path.c_str(), options_.socket_mode) != 0 || ::lstat(path.c_str(), &st) != 0) {
    return make_error(where + ": chmod(): " + errno_text(errno));
  }
  if ((st.st_mode & 07777) != options_.socket_mode) {
    char modes[64];
    std::snprintf(modes, sizeof modes, "%04o, expected %04o", static_cast<unsigned>(st.st_mode & 07777),
                  static_cast<unsigned>(options_.socket_mode));
    return make_error(where + ": mode after chmod is " + modes);
  }
  if (::listen(s.listen_fd, static_cast<int>(options_.max_clients) + 8) != 0) {
    return make_error(where + ": listen(): " + errno_text(errno));
  }
  s.wake_fd = ::eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC);
  if (s.wake_fd < 0) return make_error(where + ": eventfd(): " + errno_text(errno));
  return {};
}

void ControlServer::stop() {
  if (!impl_) return;
  if (thread_.joinable()) {
    const std::uint64_t one = 1;
    (void)!::write(impl_->wake_fd, &one, sizeof one);
    thread_.join();
  }
  impl_->cleanup();
}

ControlServerStats ControlServer::stats() const {
  std::lock_guard lock(impl_->stats_mutex);
  return impl_->stats;
}

}  // namespace headtrack::daemon
