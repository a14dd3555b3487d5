// Human-readable renderings of the daemon's status and stats replies (headtrackctl).
#pragma once

#include <string>

#include <nlohmann/json.hpp>

namespace headtrack::ctl {

// A few aligned lines for the technician; fields are described in daemon/ctl/README.md.
// Missing or mistyped fields print "n/a": an older or newer daemon never crashes the client.
std::string format_status(const nlohmann::json& status);

// Every leaf of the stats object as "dotted.key  value", in key order.
std::string format_stats(const nlohmann::json& stats);

// "1.2 GiB", "512 B": used for recording sizes.
std::string format_bytes(double bytes);

}  // namespace headtrack::ctl
