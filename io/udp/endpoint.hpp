// IPv4 "host:port" endpoints and multicast interface selection, shared by the UDP outputs and
// headtrack-listen. Errors quote the text that was given.
#pragma once

#include <netinet/in.h>

#include <string>

#include "pipeline/core/result.hpp"

namespace headtrack::udp {

struct Endpoint {
  sockaddr_in addr{};
  std::string text;  // as configured, for counters and errors
  bool multicast = false;
};

// "host:port" (host: dotted quad or a name resolved to IPv4) or, when allow_port_only, "port"
// (address 0.0.0.0). Port 1..65535 (0 too when allow_port_only: bind to an ephemeral port).
Result<Endpoint> parse_endpoint(const std::string& spec, bool allow_port_only = false);

// Interface by name ("eth0") or IPv4 address ("10.0.1.2"); "" = the kernel's choice.
Result<ip_mreqn> multicast_interface(const std::string& name_or_address);

std::string to_string(const sockaddr_in& addr);  // "127.0.0.1:27500"

}  // namespace headtrack::udp
