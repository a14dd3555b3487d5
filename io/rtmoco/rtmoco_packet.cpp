#include "io/rtmoco/rtmoco_packet.hpp"

#include <cmath>

namespace headtrack::rtmoco {

uint32_t status_bits(const PublishedPose& pose) {
  uint32_t s = 0;
  if (pose.status == PoseStatus::lost) s |= kMarkerNotFound;
  if (pose.flags & kFlagHighVelocity) s |= kHighVelocity;
  if (pose.flags & kFlagIllConditioned) s |= kIllCond;
  if (pose.flags & kFlagInsufficientPoints) s |= kInsufficientPoints;
  if (pose.reference_id == 0) s |= kReferencePosNotSet;
  // The scanner applies the pose in its own frame; tracker-frame poses are only usable once a
  // cross-calibration is configured (section 6), so say so rather than let it guess.
  if (pose.frame == PoseFrame::tracker) s |= kSystemUncalibrated;
  return s;
}

TrackerPacket make_tracker_packet(const PublishedPose& pose, int packet_type, SeqType seq_type) {
  TrackerPacket p;
  p.packet_type = packet_type;
  p.status = status_bits(pose);
  p.seq_type = static_cast<int>(seq_type);
  const Eigen::Matrix3d R = pose.q.normalized().toRotationMatrix();
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) p.R_row_major[static_cast<size_t>(3 * r + c)] = static_cast<float>(R(r, c));
  for (int i = 0; i < 3; ++i) p.t_mm[static_cast<size_t>(i)] = static_cast<float>(pose.t_mm[i]);
  return p;
}

std::array<uint8_t, kTrackerPacketSize> encode_tracker_packet(const TrackerPacket& p, ByteOrder o) {
  std::array<uint8_t, kTrackerPacketSize> d{};
  // Every field is a float32, the integers too (scanner.py unpacks 15 floats); masks below
  // 2^24 are exact in a float.
  wire::put_f32(d.data() + 0, static_cast<float>(p.packet_type), o);
  wire::put_f32(d.data() + 4, static_cast<float>(p.status), o);
  wire::put_f32(d.data() + 8, static_cast<float>(p.seq_type), o);
  for (size_t i = 0; i < 9; ++i) wire::put_f32(d.data() + 12 + 4 * i, p.R_row_major[i], o);
  for (size_t i = 0; i < 3; ++i) wire::put_f32(d.data() + 48 + 4 * i, p.t_mm[i], o);
  return d;
}

Result<TrackerPacket> decode_tracker_packet(std::span<const uint8_t> b, ByteOrder o) {
  if (b.size() != kTrackerPacketSize)
    return make_error("rtmoco tracker packet: " + std::to_string(b.size()) + " bytes, expected 60");
  float f[15];
  for (size_t i = 0; i < 15; ++i) {
    f[i] = wire::get_f32(b.data() + 4 * i, o);
    if (!std::isfinite(f[i]))
      return make_error("rtmoco tracker packet: non-finite value at byte " + std::to_string(4 * i));
  }
  auto integral = [&](size_t i, float hi) { return f[i] >= 0 && f[i] < hi && std::floor(f[i]) == f[i]; };
  if (!integral(0, 4)) return make_error("rtmoco tracker packet: packet type at byte 0 not 0..3");
  if (!integral(1, 8192)) return make_error("rtmoco tracker packet: status at byte 4 not a 13-bit mask");
  if (!integral(2, 3)) return make_error("rtmoco tracker packet: sequence type at byte 8 not 0..2");
  TrackerPacket p;
  p.packet_type = static_cast<int>(f[0]);
  p.status = static_cast<uint32_t>(f[1]);
  p.seq_type = static_cast<int>(f[2]);
  for (size_t i = 0; i < 9; ++i) p.R_row_major[i] = f[3 + i];
  for (size_t i = 0; i < 3; ++i) p.t_mm[i] = f[12 + i];
  return p;
}

std::array<uint8_t, kScannerPacketSize> encode_scanner_packet(const ScannerPacket& p, ByteOrder o) {
  std::array<uint8_t, kScannerPacketSize> d{};
  wire::put_i32(d.data() + 0, p.frame, o);
  wire::put_i32(d.data() + 4, p.slice, o);
  wire::put_i32(d.data() + 8, p.table_location, o);
  wire::put_i32(d.data() + 12, p.initial_position, o);
  for (size_t i = 0; i < 6; ++i) wire::put_i32(d.data() + 16 + 4 * i, p.reserved[i], o);
  return d;
}

Result<ScannerPacket> decode_scanner_packet(std::span<const uint8_t> b, ByteOrder o) {
  // The packet has no magic or checksum: its exact size is the only check there is.
  if (b.size() != kScannerPacketSize)
    return make_error("rtmoco scanner packet: " + std::to_string(b.size()) + " bytes, expected 40");
  ScannerPacket p;
  p.frame = wire::get_i32(b.data() + 0, o);
  p.slice = wire::get_i32(b.data() + 4, o);
  p.table_location = wire::get_i32(b.data() + 8, o);
  p.initial_position = wire::get_i32(b.data() + 12, o);
  for (size_t i = 0; i < 6; ++i) p.reserved[i] = wire::get_i32(b.data() + 16 + 4 * i, o);
  return p;
}

Result<ByteOrder> parse_byte_order(const std::string& text) {
  if (text == "little") return ByteOrder::little;
  if (text == "big") return ByteOrder::big;
  return make_error("rtmoco.byte_order: '" + text + "': expected little or big");
}

}  // namespace headtrack::rtmoco
