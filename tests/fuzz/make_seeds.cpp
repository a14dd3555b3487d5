// Writes a seed corpus of valid encodings for the fuzz targets: <out>/<target>/<n>.bin.
#include <filesystem>
#include <fstream>
#include <iostream>

#include "io/rtmoco/rtmoco_packet.hpp"
#include "io/udp/datagram.hpp"

namespace {

template <typename Bytes>
void put(const std::filesystem::path& dir, int n, const Bytes& b) {
  std::filesystem::create_directories(dir);
  std::ofstream(dir / (std::to_string(n) + ".bin"), std::ios::binary)
      .write(reinterpret_cast<const char*>(b.data()), static_cast<std::streamsize>(b.size()));
}

}  // namespace

int main(int argc, char** argv) {
  using namespace headtrack;
  if (argc != 2) {
    std::cerr << "usage: make_seeds OUT_DIR\n";
    return 1;
  }
  const std::filesystem::path out = argv[1];
  for (int i = 0; i < 3; ++i) {
    PublishedPose p;
    p.sequence = static_cast<uint64_t>(i);
    p.status = static_cast<PoseStatus>(i);
    p.flags = 1u << i;
    p.q = Eigen::Quaterniond(Eigen::AngleAxisd(0.1 * i, Eigen::Vector3d::UnitZ()));
    p.t_mm = Eigen::Vector3d(i, -i, 2.5 * i);
    put(out / "fuzz_udp_pose", i, udp::encode_pose(p));
    TrackerEvent e;
    e.sequence = static_cast<uint64_t>(i);
    e.type = static_cast<EventType>(i + 1);
    e.text = std::string(static_cast<size_t>(20 * i), 'a');
    put(out / "fuzz_udp_event", i, udp::encode_event(e));
    rtmoco::ScannerPacket s;
    s.frame = i;
    s.initial_position = i % 2;
    s.table_location = 1000 * i;
    put(out / "fuzz_rtmoco", 2 * i, rtmoco::encode_scanner_packet(s, rtmoco::ByteOrder::little));
    put(out / "fuzz_rtmoco", 2 * i + 1,
        rtmoco::encode_tracker_packet(rtmoco::make_tracker_packet(p, 0), rtmoco::ByteOrder::big));
  }
  return 0;
}
