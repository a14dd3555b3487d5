#include "io/udp/endpoint.hpp"

#include <arpa/inet.h>
#include <net/if.h>
#include <netdb.h>
#include <sys/socket.h>

#include <algorithm>
#include <charconv>
#include <cstring>

namespace headtrack::udp {
namespace {

Result<uint16_t> parse_port(const std::string& spec, const std::string& text, bool allow_zero) {
  if (text.empty()) return make_error("'" + spec + "': missing port");
  unsigned long v = 0;
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), v);
  if (ec == std::errc::result_out_of_range) return make_error("'" + spec + "': port out of range");
  if (ec != std::errc() || end != text.data() + text.size())
    return make_error("'" + spec + "': port '" + text + "' is not a number");
  if (v > 65535 || (v == 0 && !allow_zero)) return make_error("'" + spec + "': port out of range");
  return static_cast<uint16_t>(v);
}

}  // namespace

Result<Endpoint> parse_endpoint(const std::string& spec, bool allow_port_only) {
  Endpoint ep;
  ep.text = spec;
  ep.addr.sin_family = AF_INET;
  const auto colon = spec.rfind(':');
  std::string host, port_text;
  if (colon == std::string::npos) {
    if (!allow_port_only) return make_error("'" + spec + "': expected host:port");
    port_text = spec;
  } else {
    host = spec.substr(0, colon);
    port_text = spec.substr(colon + 1);
    if (host.empty()) return make_error("'" + spec + "': missing host");
    if (host.find(':') != std::string::npos)
      return make_error("'" + spec + "': IPv6 addresses are not supported");
  }
  auto port = parse_port(spec, port_text, allow_port_only);
  if (!port) return port.error();
  ep.addr.sin_port = htons(*port);
  if (host.empty()) {
    ep.addr.sin_addr.s_addr = htonl(INADDR_ANY);
  } else if (inet_pton(AF_INET, host.c_str(), &ep.addr.sin_addr) != 1) {
    // Resolved once, at configuration time: a name that stops resolving later does not stall
    // the publish thread.
    addrinfo hints{};
    hints.ai_family = AF_INET;
    hints.ai_socktype = SOCK_DGRAM;
    addrinfo* res = nullptr;
    const int rc = getaddrinfo(host.c_str(), nullptr, &hints, &res);
    if (rc != 0 || res == nullptr)
      return make_error("'" + spec + "': cannot resolve host '" + host + "': " + gai_strerror(rc));
    sockaddr_in resolved{};
    std::memcpy(&resolved, res->ai_addr, std::min<size_t>(sizeof resolved, res->ai_addrlen));
    ep.addr.sin_addr = resolved.sin_addr;
    freeaddrinfo(res);
  }
  ep.multicast = IN_MULTICAST(ntohl(ep.addr.sin_addr.s_addr));
  return ep;
}

Result<ip_mreqn> multicast_interface(const std::string& s) {
  ip_mreqn m{};
  if (s.empty()) return m;
  if (inet_pton(AF_INET, s.c_str(), &m.imr_address) == 1) return m;
  const unsigned index = if_nametoindex(s.c_str());
  if (index == 0) return make_error("multicast interface '" + s + "': no such interface or address");
  m.imr_ifindex = static_cast<int>(index);
  return m;
}

std::string to_string(const sockaddr_in& a) {
  char buf[INET_ADDRSTRLEN] = {};
  inet_ntop(AF_INET, &a.sin_addr, buf, sizeof buf);
  return std::string(buf) + ":" + std::to_string(ntohs(a.sin_port));
}

}  // namespace headtrack::udp
