// Control client: blocking-with-deadline socket I/O; headtrackctl exits on every failure.
#include "daemon/ctl/control_client.hpp"

#include <poll.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>

namespace headtrack::ctl {
namespace {

using Clock = std::chrono::steady_clock;
constexpr std::size_t kMaxReplyBytes = 4u << 20;

class Fd {
 public:
  explicit Fd(int fd) : fd_(fd) {}
  ~Fd() {
    if (fd_ >= 0) ::close(fd_);
  }
  Fd(const Fd&) = delete;
  Fd& operator=(const Fd&) = delete;
  int get() const { return fd_; }

 private:
  int fd_;
};

RequestOutcome fail(RequestFailure failure, std::string message) {
  return {failure, std::move(message), {}};
}

// Waits for `events` until the deadline; false on timeout or poll error.
bool wait_for(int fd, short events, Clock::time_point deadline) {
  for (;;) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now());
    if (left.count() <= 0) return false;
    pollfd p{fd, events, 0};
    const int rc = ::poll(&p, 1, static_cast<int>(left.count()));
    if (rc > 0) return true;
    if (rc == 0) return false;
    if (errno != EINTR) return false;
  }
}

}  // namespace

std::filesystem::path default_socket_path() {
  const char* env = std::getenv("HEADTRACK_CONTROL_SOCKET");
  if (env != nullptr && env[0] != '\0') return env;
  return kDefaultSocketPath;
}

RequestOutcome request(const std::filesystem::path& socket_path, std::string_view line,
                       std::chrono::milliseconds timeout) {
  const std::string where = socket_path.string();
  const auto deadline = Clock::now() + timeout;
  sockaddr_un addr{};
  addr.sun_family = AF_UNIX;
  if (where.empty() || where.size() >= sizeof(addr.sun_path)) {
    return fail(RequestFailure::io, "control socket path '" + where + "' is empty or too long");
  }
  std::memcpy(addr.sun_path, where.c_str(), where.size() + 1);

  Fd fd(::socket(AF_UNIX, SOCK_STREAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0));
  if (fd.get() < 0) return fail(RequestFailure::io, std::string("socket(): ") + std::strerror(errno));
  if (::connect(fd.get(), reinterpret_cast<const sockaddr*>(&addr), sizeof addr) != 0) {
    const int err = errno;
    if (err == ENOENT || err == ECONNREFUSED || err == ENOTDIR) {
      return fail(RequestFailure::not_running,
                  "headtrackd is not running (no daemon listening on " + where + ": " +
                      std::strerror(err) + ")");
    }
    if (err == EACCES || err == EPERM) {
      return fail(RequestFailure::no_permission,
                  "permission denied on " + where +
                      " (run as root or as a member of the headtrack group)");
    }
    if (err == EAGAIN) {
      return fail(RequestFailure::io, "headtrackd at " + where + " is not accepting connections");
    }
    return fail(RequestFailure::io, "cannot connect to " + where + ": " + std::strerror(err));
  }

  std::string out(line);
  out += '\n';
  std::size_t sent = 0;
  while (sent < out.size()) {
    const ssize_t n = ::send(fd.get(), out.data() + sent, out.size() - sent, MSG_NOSIGNAL);
    if (n > 0) {
      sent += static_cast<std::size_t>(n);
    } else if (n < 0 && errno == EINTR) {
      continue;
    } else if (n < 0 && errno == EAGAIN) {
      if (!wait_for(fd.get(), POLLOUT, deadline)) {
        return fail(RequestFailure::io, "headtrackd at " + where + " did not take the request in time");
      }
    } else {
      return fail(RequestFailure::io, "sending to " + where + ": " + std::strerror(errno));
    }
  }

  std::string in;
  char buf[8192];
  for (;;) {
    const std::size_t newline = in.find('\n');
    if (newline != std::string::npos) {
      in.resize(newline);
      break;
    }
    if (in.size() > kMaxReplyBytes) {
      return fail(RequestFailure::io, "reply from " + where + " exceeds 4 MiB");
    }
    const ssize_t n = ::recv(fd.get(), buf, sizeof buf, 0);
    if (n > 0) {
      in.append(buf, static_cast<std::size_t>(n));
    } else if (n == 0) {
      return fail(RequestFailure::io, "headtrackd at " + where + " closed the connection without a reply");
    } else if (errno == EINTR) {
      continue;
    } else if (errno == EAGAIN) {
      if (!wait_for(fd.get(), POLLIN, deadline)) {
        return fail(RequestFailure::io, "headtrackd at " + where + " did not reply within " +
                                            std::to_string(timeout.count()) + " ms");
      }
    } else {
      return fail(RequestFailure::io, "reading from " + where + ": " + std::strerror(errno));
    }
  }
  auto reply = nlohmann::json::parse(in, nullptr, false);
  if (reply.is_discarded() || !reply.is_object() || !reply.contains("ok") || !reply["ok"].is_boolean()) {
    return fail(RequestFailure::io, "malformed reply from " + where + ": " + in.substr(0, 200));
  }
  return {RequestFailure::none, {}, std::move(reply)};
}

}  // namespace headtrack::ctl
