// Control protocol commands: one request line -> ControlCommand (pure, no I/O).
#pragma once

#include <cstddef>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "pipeline/core/result.hpp"

namespace headtrack::daemon {

// Longest request line accepted, excluding the terminating '\n'.
inline constexpr std::size_t kMaxCommandBytes = 4096;

enum class ControlVerb { status, stats, reset_reference, db_save, db_load, record_start,
                         record_stop, ping, help };

struct ControlCommand {
  ControlVerb verb = ControlVerb::ping;
  // FILE for db save/load, DIR for record start (absent = daemon's default directory).
  std::optional<std::string> path;
  bool operator==(const ControlCommand&) const = default;
};

// Grammar: words separated by spaces/tabs, one trailing "\r" tolerated (telnet/socat CRLF).
// Bytes must be printable ASCII; paths must be absolute (the daemon's working directory is "/"
// and not the caller's, so headtrackctl makes relative paths absolute before sending) and
// cannot contain whitespace.
Result<ControlCommand> parse_command(std::string_view line);

// The spelling of a verb on the wire: "status", "reset-reference", "db save", "record start" ...
std::string_view verb_name(ControlVerb verb);

// One usage line per command, as sent by "help".
std::vector<std::string> command_usage();

}  // namespace headtrack::daemon
