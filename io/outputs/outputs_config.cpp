#include "io/outputs/outputs_config.hpp"

namespace headtrack {

void OutputsConfig::register_into(ConfigSchema& s) {
  s.add("outputs.scanner_calibration", &scanner_calibration, {}, "file with T_scanner_tracker (docs/protocol.md); empty = poses in the tracker frame");

  s.add("udp.enabled", &udp.enabled, "send one native datagram per pose (docs/protocol.md)");
  s.add("udp.destinations", &udp.destinations, 0, 64, "host:port unicast or multicast destinations");
  s.add("udp.multicast_interface", &udp.multicast_interface, {}, "interface name or address for multicast; empty = default");
  s.add("udp.multicast_ttl", &udp.multicast_ttl, 0, 255, "", "multicast time-to-live");
  s.add("udp.multicast_loop", &udp.multicast_loop, "deliver multicast to receivers on this host");
  s.add("udp.events", &udp.events, "also send event datagrams (sync pulses, reference resets, camera errors)");

  s.add("shm.enabled", &shm.enabled, "publish poses into a POSIX shared-memory ring");
  s.add("shm.name", &shm.name, {}, "shared-memory object name (starts with /)");
  s.add("shm.capacity", &shm.capacity, 2, 1 << 20, "poses", "ring size");

  s.add("igtl.enabled", &igtl.enabled, "OpenIGTLink v2 TRANSFORM server");
  s.add("igtl.bind", &igtl.bind, {}, "address to listen on");
  s.add("igtl.port", &igtl.port, 1, 65535, "", "TCP port");
  s.add("igtl.max_clients", &igtl.max_clients, 1, 64, "", "simultaneous clients");

  s.add("rtmoco.enabled", &rtmoco.enabled, "Stanford RTMOCO 60-byte packets to the scanner");
  s.add("rtmoco.destination", &rtmoco.destination, {}, "scanner host:port");
  s.add("rtmoco.listen_port", &rtmoco.listen_port, 0, 65535, "", "port for the scanner's 40-byte packets (0 = off)");
  s.add("rtmoco.byte_order", &rtmoco.byte_order, {"little", "big"}, "byte order of both packet types");
  s.add("rtmoco.packet_type", &rtmoco.packet_type, 0, 3, "", "packet type field (0 OPTICAL)");

  s.add("pose_log.enabled", &pose_log.enabled, "append every published pose to a rotating pose CSV log");
  s.add("pose_log.path", &pose_log.path, {}, "log file (relative = to the state directory)");
  s.add("pose_log.max_size_mb", &pose_log.max_size_mb, 0.01, 1e6, "MiB", "rotate when the file reaches this size");
  s.add("pose_log.max_age_s", &pose_log.max_age_s, 1, 1e8, "s", "rotate when the file is this old");
  s.add("pose_log.max_files", &pose_log.max_files, 1, 1000, "", "rotated files kept");
}

}  // namespace headtrack
