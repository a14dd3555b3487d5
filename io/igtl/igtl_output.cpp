// OpenIGTLink server: one I/O thread, poll() over the listening socket, an eventfd from
// publish() and every client; libopenigtlink packs the outgoing messages.
#include "io/igtl/igtl_output.hpp"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/eventfd.h>
#include <sys/socket.h>
#include <unistd.h>

#include <igtlStatusMessage.h>
#include <igtlTrackingDataMessage.h>
#include <igtlTransformMessage.h>

#include <cerrno>
#include <cstring>
#include <ctime>
#include <vector>

#include "io/igtl/igtl_wire.hpp"

namespace headtrack {
namespace {

int64_t monotonic_ns() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return int64_t{ts.tv_sec} * 1'000'000'000 + ts.tv_nsec;
}

const char* device_name(uint8_t frame) {
  return frame == static_cast<uint8_t>(PoseFrame::scanner) ? "HeadToScanner" : "HeadToTracker";
}

// Tracking loss is reported as NOT_READY: the tracker runs but has no valid pose (code 1 = OK
// again). Clients keep their last transform and must not treat it as current.
constexpr int kStatusLostCode = igtl::StatusMessage::STATUS_NOT_READY;

struct Client {
  int fd = -1;
  std::string peer;
  std::vector<uint8_t> out;  // backlog; reserved once at accept, never grows past the cap
  size_t out_begin = 0;
  int64_t stalled_since_ns = 0;  // backlog present and no send progress since then (0 = fine)
  igtl_wire::Reader reader;
  bool tdata = false;
  int64_t tdata_period_ns = 0;
  int64_t last_tdata_ns = 0;
  enum class Tracking { unknown, ok, lost } tracking = Tracking::unknown;

  size_t pending() const { return out.size() - out_begin; }
};

}  // namespace

struct IgtlOutput::Impl {
  Options options;
  size_t max_clients = 8;
  std::vector<Client> clients;
  igtl::TransformMessage::Pointer transform = igtl::TransformMessage::New();
  igtl::StatusMessage::Pointer status = igtl::StatusMessage::New();
  igtl::TrackingDataMessage::Pointer tdata = igtl::TrackingDataMessage::New();
  igtl::TrackingDataElement::Pointer tdata_element = igtl::TrackingDataElement::New();
  igtl::RTSTrackingDataMessage::Pointer rts = igtl::RTSTrackingDataMessage::New();

  Impl() { tdata->AddTrackingDataElement(tdata_element); }
};

Result<std::unique_ptr<IgtlOutput>> IgtlOutput::create(const IgtlOutputConfig& config) {
  return create(config, Options{});
}

Result<std::unique_ptr<IgtlOutput>> IgtlOutput::create(const IgtlOutputConfig& config, Options options) {
  const std::string where = "igtl " + config.bind + ":" + std::to_string(config.port);
  if (config.port < 0 || config.port > 65535) return make_error(where + ": igtl.port must be 0..65535");
  if (config.max_clients < 1) return make_error(where + ": igtl.max_clients must be >= 1");
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_port = htons(static_cast<uint16_t>(config.port));
  if (inet_pton(AF_INET, config.bind.c_str(), &addr.sin_addr) != 1) {
    return make_error(where + ": igtl.bind '" + config.bind + "' is not an IPv4 address");
  }
  std::unique_ptr<IgtlOutput> out(new IgtlOutput());
  out->impl_ = std::make_unique<Impl>();
  out->impl_->options = options;
  out->impl_->max_clients = static_cast<size_t>(config.max_clients);
  out->impl_->clients.reserve(out->impl_->max_clients);

  out->listen_fd_ = ::socket(AF_INET, SOCK_STREAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
  if (out->listen_fd_ < 0) return make_error(where + ": socket: " + std::strerror(errno));
  const int one = 1;
  ::setsockopt(out->listen_fd_, SOL_SOCKET, SO_REUSEADDR, &one, sizeof(one));
  if (::bind(out->listen_fd_, reinterpret_cast<const sockaddr*>(&addr), sizeof(addr)) != 0 ||
      ::listen(out->listen_fd_, 16) != 0) {
    return make_error(where + ": bind/listen: " + std::strerror(errno));
  }
  socklen_t len = sizeof(addr);
  ::getsockname(out->listen_fd_, reinterpret_cast<sockaddr*>(&addr), &len);
  out->port_ = ntohs(addr.sin_port);
  out->wake_fd_ = ::eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC);
  if (out->wake_fd_ < 0) return make_error(where + ": eventfd: " + std::strerror(errno));
  out->thread_ = std::thread([p = out.get()] { p->run(); });
  return out;
}

IgtlOutput::~IgtlOutput() {
  stop_.store(true, std::memory_order_release);
  if (wake_fd_ >= 0) {
    const uint64_t one = 1;
    [[maybe_unused]] ssize_t n = ::write(wake_fd_, &one, sizeof(one));
  }
  if (thread_.joinable()) thread_.join();
  if (impl_) {
    for (Client& c : impl_->clients) ::close(c.fd);
  }
  if (listen_fd_ >= 0) ::close(listen_fd_);
  if (wake_fd_ >= 0) ::close(wake_fd_);
}

void IgtlOutput::publish(const PublishedPose& pose) {
  QueuedPose q{};
  q.t_mid_exposure_realtime_ns = pose.t_mid_exposure_realtime_ns;
  q.t_publish_monotonic_ns = pose.t_publish_monotonic_ns;
  q.flags = pose.flags;
  q.status = static_cast<uint8_t>(pose.status);
  q.frame = static_cast<uint8_t>(pose.frame);
  const Eigen::Matrix3d R = pose.q.normalized().toRotationMatrix();
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) q.m[r][c] = static_cast<float>(R(r, c));
    q.m[r][3] = static_cast<float>(pose.t_mm[r]);
  }
  if (!queue_.push(q)) {
    stats_.dropped.fetch_add(1, std::memory_order_relaxed);  // I/O thread behind: newest lost, counted
    return;
  }
  const uint64_t one = 1;
  // Non-blocking eventfd: EAGAIN only if the counter saturated, and then a wake-up is pending.
  [[maybe_unused]] ssize_t n = ::write(wake_fd_, &one, sizeof(one));
}

OutputCounters IgtlOutput::counters() const {
  return stats_.snapshot(clients_.load(std::memory_order_relaxed));
}

namespace {

// Appends one whole message or nothing: a partial message would desynchronise the client.
bool enqueue(Client& c, const void* data, size_t size, size_t cap, int64_t now) {
  if (c.pending() + size > cap) {
    if (c.stalled_since_ns == 0) c.stalled_since_ns = now;
    return false;
  }
  if (c.out_begin > 0 && c.out.size() + size > cap) {  // compact before growing past the cap
    c.out.erase(c.out.begin(), c.out.begin() + static_cast<std::ptrdiff_t>(c.out_begin));
    c.out_begin = 0;
  }
  const auto* b = static_cast<const uint8_t*>(data);
  c.out.insert(c.out.end(), b, b + size);
  return true;
}

// Sends what the socket takes now. False on a hard error (peer gone).
bool flush(Client& c, int64_t now) {
  while (c.pending() > 0) {
    const ssize_t n = ::send(c.fd, c.out.data() + c.out_begin, c.pending(), MSG_DONTWAIT | MSG_NOSIGNAL);
    if (n > 0) {
      c.out_begin += static_cast<size_t>(n);
      c.stalled_since_ns = 0;
      continue;
    }
    if (n < 0 && errno == EINTR) continue;
    if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) {
      if (c.stalled_since_ns == 0) c.stalled_since_ns = now;
      return true;
    }
    return false;
  }
  c.out.clear();
  c.out_begin = 0;
  return true;
}

}  // namespace

void IgtlOutput::run() {
  Impl& im = *impl_;
  std::vector<pollfd> fds;
  fds.reserve(im.max_clients + 2);
  std::vector<uint8_t> rx(4096);

  auto drop_client = [&](size_t i, const std::string& why, bool is_error) {
    if (is_error) stats_.record_error("igtl client " + im.clients[i].peer + ": " + why);
    ::close(im.clients[i].fd);
    im.clients.erase(im.clients.begin() + static_cast<std::ptrdiff_t>(i));
    clients_.store(static_cast<uint32_t>(im.clients.size()), std::memory_order_relaxed);
  };

  auto send_to = [&](Client& c, igtl::MessageBase* msg, int64_t now) {
    if (enqueue(c, msg->GetPackPointer(), static_cast<size_t>(msg->GetPackSize()), im.options.client_buffer_bytes, now)) {
      stats_.sent.fetch_add(1, std::memory_order_relaxed);
    } else {
      stats_.dropped.fetch_add(1, std::memory_order_relaxed);
    }
  };

  auto pack_status = [&](const char* device, int code, int64_t subcode, const char* error_name, const char* text,
                         uint64_t stamp) {
    im.status->SetDeviceName(device);
    im.status->SetCode(code);
    im.status->SetSubCode(subcode);
    im.status->SetErrorName(error_name);
    im.status->SetStatusString(text);
    im.status->SetTimeStamp(static_cast<unsigned>(stamp >> 32), static_cast<unsigned>(stamp & 0xffffffffu));
    im.status->Pack();
  };

  auto handle_pose = [&](const QueuedPose& q) {
    const int64_t now = monotonic_ns();
    const char* device = device_name(q.frame);
    const uint64_t stamp = igtl_wire::realtime_ns_to_igtl(q.t_mid_exposure_realtime_ns);
    const unsigned sec = static_cast<unsigned>(stamp >> 32);
    const unsigned frac = static_cast<unsigned>(stamp & 0xffffffffu);
    if (q.status == static_cast<uint8_t>(PoseStatus::lost)) {
      // Never a stale transform: tell each client once that tracking is lost.
      bool packed = false;
      for (Client& c : im.clients) {
        if (c.tracking == Client::Tracking::lost) continue;
        if (!packed) {
          pack_status(device, kStatusLostCode, q.flags, "TRACKING_LOST", "head tracking lost", stamp);
          packed = true;
        }
        send_to(c, im.status, now);
        c.tracking = Client::Tracking::lost;
      }
      return;
    }
    igtl::Matrix4x4 m;
    for (int r = 0; r < 3; ++r)
      for (int col = 0; col < 4; ++col) m[r][col] = q.m[r][col];
    m[3][0] = m[3][1] = m[3][2] = 0;
    m[3][3] = 1;
    im.transform->SetDeviceName(device);
    im.transform->SetMatrix(m);
    im.transform->SetTimeStamp(sec, frac);
    im.transform->Pack();
    bool status_packed = false;
    bool tdata_packed = false;
    for (Client& c : im.clients) {
      if (c.tracking == Client::Tracking::lost) {
        if (!status_packed) {
          pack_status(device, igtl::StatusMessage::STATUS_OK, 0, "TRACKING_OK", "head tracking resumed", stamp);
          status_packed = true;
        }
        send_to(c, im.status, now);
      }
      c.tracking = Client::Tracking::ok;
      send_to(c, im.transform, now);
      if (c.tdata && now - c.last_tdata_ns >= c.tdata_period_ns) {
        if (!tdata_packed) {
          im.tdata_element->SetName(device);
          im.tdata_element->SetType(igtl::TrackingDataElement::TYPE_6D);
          im.tdata_element->SetMatrix(m);
          im.tdata->SetDeviceName(device);
          im.tdata->SetTimeStamp(sec, frac);
          im.tdata->Pack();
          tdata_packed = true;
        }
        send_to(c, im.tdata, now);
        c.last_tdata_ns = now;
      }
    }
  };

  auto handle_message = [&](Client& c, const igtl_wire::Message& msg, int64_t now) {
    switch (msg.kind) {
      case igtl_wire::Kind::start_tdata:
        c.tdata = true;
        c.tdata_period_ns = int64_t{msg.resolution_ms} * 1'000'000;
        c.last_tdata_ns = 0;
        break;
      case igtl_wire::Kind::stop_tdata:
        c.tdata = false;
        break;
      case igtl_wire::Kind::bad:
        stats_.bad_input.fetch_add(1, std::memory_order_relaxed);
        stats_.note_error("igtl client " + c.peer + ": " + msg.problem);
        return;
      default:
        return;  // STATUS, TRANSFORM and other types from clients carry nothing for us
    }
    // RTS_TDATA acknowledges both commands (igtl_tdata.h: 0 = success).
    im.rts->SetDeviceName(msg.header.device.data());
    im.rts->SetStatus(igtl::RTSTrackingDataMessage::STATUS_SUCCESS);
    im.rts->Pack();
    send_to(c, im.rts, now);
  };

  while (!stop_.load(std::memory_order_acquire)) {
    fds.clear();
    fds.push_back({listen_fd_, POLLIN, 0});
    fds.push_back({wake_fd_, POLLIN, 0});
    for (const Client& c : im.clients) {
      fds.push_back({c.fd, static_cast<short>(POLLIN | (c.pending() > 0 ? POLLOUT : 0)), 0});
    }
    // The timeout only bounds how late a stalled client is noticed; wake-ups come by eventfd.
    const int ready = ::poll(fds.data(), fds.size(), 100);
    if (ready < 0 && errno != EINTR) {
      stats_.record_error(std::string("igtl poll: ") + std::strerror(errno));
      break;
    }
    const int64_t now = monotonic_ns();

    // Client sockets first, indices match fds[2 + i]; iterate backwards so erasing is safe.
    for (size_t k = im.clients.size(); k-- > 0;) {
      const short rev = fds[2 + k].revents;
      Client& c = im.clients[k];
      bool gone = false;
      std::string why;
      if (rev & POLLIN) {
        const ssize_t n = ::recv(c.fd, rx.data(), rx.size(), MSG_DONTWAIT);
        if (n == 0) {
          gone = true;  // orderly close
        } else if (n < 0 && errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR) {
          gone = true;
          why = std::string("recv: ") + std::strerror(errno);
        } else if (n > 0) {
          const uint8_t* p = rx.data();
          const uint8_t* end = p + n;
          igtl_wire::Message msg;
          for (;;) {
            const auto step = c.reader.next(p, end, msg);
            if (step == igtl_wire::Reader::Step::need_more) break;
            if (step == igtl_wire::Reader::Step::fatal) {
              stats_.bad_input.fetch_add(1, std::memory_order_relaxed);
              gone = true;
              why = c.reader.problem();
              break;
            }
            handle_message(c, msg, now);
          }
        }
      } else if (rev & (POLLERR | POLLHUP | POLLNVAL)) {
        gone = true;
      }
      if (!gone && c.pending() > 0 && !flush(c, now)) {
        gone = true;
        why = std::string("send: ") + std::strerror(errno);
      }
      if (gone) drop_client(k, why.empty() ? "disconnected" : why, !why.empty());
    }

    if (fds[1].revents & POLLIN) {
      uint64_t v = 0;
      [[maybe_unused]] ssize_t n = ::read(wake_fd_, &v, sizeof(v));
    }
    QueuedPose q{};
    bool any = false;
    while (queue_.pop(q)) {
      handle_pose(q);
      any = true;
    }
    for (size_t k = im.clients.size(); k-- > 0;) {
      Client& c = im.clients[k];
      if (any && !flush(c, now)) {
        drop_client(k, std::string("send: ") + std::strerror(errno), true);
        continue;
      }
      if (c.stalled_since_ns != 0 && now - c.stalled_since_ns > im.options.stall_timeout_ns) {
        slow_dropped_.fetch_add(1, std::memory_order_relaxed);
        drop_client(k, "not reading: backlog of " + std::to_string(c.pending()) + " bytes, dropped", true);
      }
    }

    if (fds[0].revents & POLLIN) {
      for (;;) {
        sockaddr_in peer{};
        socklen_t len = sizeof(peer);
        const int fd = ::accept4(listen_fd_, reinterpret_cast<sockaddr*>(&peer), &len, SOCK_NONBLOCK | SOCK_CLOEXEC);
        if (fd < 0) break;
        char ip[INET_ADDRSTRLEN] = {};
        inet_ntop(AF_INET, &peer.sin_addr, ip, sizeof(ip));
        const std::string name = std::string(ip) + ":" + std::to_string(ntohs(peer.sin_port));
        if (im.clients.size() >= im.max_clients) {
          // Refuse politely: one STATUS saying why, then close (best effort, non-blocking).
          pack_status("HeadToTracker", igtl::StatusMessage::STATUS_BUSY, 0, "TOO_MANY_CLIENTS",
                      "headtrack: maximum number of OpenIGTLink clients reached", 0);
          [[maybe_unused]] ssize_t n = ::send(fd, im.status->GetPackPointer(),
                                              static_cast<size_t>(im.status->GetPackSize()), MSG_DONTWAIT | MSG_NOSIGNAL);
          ::close(fd);
          refused_.fetch_add(1, std::memory_order_relaxed);
          stats_.record_error("igtl client " + name + " refused: max_clients " + std::to_string(im.max_clients) + " reached");
          continue;
        }
        const int one = 1;
        ::setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof(one));  // one pose = one segment, now
        if (im.options.socket_send_buffer_bytes > 0) {
          ::setsockopt(fd, SOL_SOCKET, SO_SNDBUF, &im.options.socket_send_buffer_bytes,
                       sizeof(im.options.socket_send_buffer_bytes));
        }
        Client c;
        c.fd = fd;
        c.peer = name;
        c.out.reserve(im.options.client_buffer_bytes);
        im.clients.push_back(std::move(c));
        clients_.store(static_cast<uint32_t>(im.clients.size()), std::memory_order_relaxed);
      }
    }
  }
}

Result<std::unique_ptr<PoseOutput>> make_igtl_output(const IgtlOutputConfig& config) {
  auto out = IgtlOutput::create(config);
  if (!out) return out.error();
  return std::unique_ptr<PoseOutput>(std::move(out.value()));
}

}  // namespace headtrack
