// Configuration of the scanner outputs (docs/protocol.md), registered into the shared schema.
#pragma once

#include <string>
#include <vector>

#include "config/config_schema.hpp"

namespace headtrack {

struct UdpOutputConfig {
  bool enabled = true;
  // "host:port" unicast or multicast group destinations; one datagram per pose to each.
  std::vector<std::string> destinations{"127.0.0.1:27500"};
  std::string multicast_interface;  // interface name or address for multicast; "" = default route
  int multicast_ttl = 1;
  bool multicast_loop = true;
  bool events = true;  // also send event datagrams
};

struct ShmOutputConfig {
  bool enabled = true;
  std::string name = "/headtrack";  // POSIX shared-memory object (shm_open)
  int capacity = 1024;              // poses kept in the ring
};

struct IgtlOutputConfig {
  bool enabled = false;
  std::string bind = "127.0.0.1";
  int port = 18944;
  int max_clients = 8;
};

struct RtmocoOutputConfig {
  bool enabled = false;
  std::string destination = "127.0.0.1:4950";  // scanner host:port for tracker->scanner packets
  int listen_port = 0;                         // scanner->tracker packets (0 = do not listen)
  std::string byte_order = "little";           // "little" (scanner.py) or "big" (tracker_client.py)
  int packet_type = 0;                         // 0 OPTICAL
};

struct PoseLogConfig {
  bool enabled = false;
  std::string path = "poses.csv";  // current log file; rotated files get .1, .2, ...
  double max_size_mb = 64;
  double max_age_s = 3600;
  int max_files = 8;
};

struct OutputsConfig {
  // File holding T_scanner_tracker (docs/protocol.md, "Scanner frame"); "" = tracker frame.
  std::string scanner_calibration;
  UdpOutputConfig udp;
  ShmOutputConfig shm;
  IgtlOutputConfig igtl;
  RtmocoOutputConfig rtmoco;
  PoseLogConfig pose_log;

  void register_into(ConfigSchema& schema);
};

}  // namespace headtrack
