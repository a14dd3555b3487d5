// Client side of the control socket: one request line, one JSON reply line.
#pragma once

#include <chrono>
#include <filesystem>
#include <string>
#include <string_view>

#include <nlohmann/json.hpp>

#include "pipeline/core/result.hpp"

namespace headtrack::ctl {

inline constexpr const char* kDefaultSocketPath = "/run/headtrack/control.sock";

// $HEADTRACK_CONTROL_SOCKET if set and non-empty, else kDefaultSocketPath.
std::filesystem::path default_socket_path();

enum class RequestFailure {
  none,
  not_running,   // socket missing or nobody listening (EX_UNAVAILABLE)
  no_permission, // EACCES/EPERM on connect (EX_NOPERM)
  io,            // timeout, broken reply, oversized reply
};

struct RequestOutcome {
  RequestFailure failure = RequestFailure::none;
  std::string message;   // why it failed, naming the socket path
  nlohmann::json reply;  // valid when failure == none
};

// Connects, sends `line` + '\n', reads one reply line (at most 4 MiB) within `timeout`.
RequestOutcome request(const std::filesystem::path& socket_path, std::string_view line,
                       std::chrono::milliseconds timeout);

}  // namespace headtrack::ctl
