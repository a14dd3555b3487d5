#include "io/udp/datagram.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <string>

#include "io/udp/crc32.hpp"
#include "io/udp/wire.hpp"

namespace headtrack::udp {
namespace {

using namespace headtrack::wire;

// Byte offsets of the pose datagram; docs/protocol.md section 1 is the same table.
namespace pose_off {
constexpr size_t magic = 0, version = 4, length = 6, sequence = 8, frame_set = 16,
                 t_mid_rt = 24, t_mid_mono = 32, t_pub_rt = 40, t_pub_mono = 48, latency = 56,
                 status = 64, frame = 65, reserved = 66, flags = 68, reference_id = 72,
                 landmarks = 76, inliers = 80, rms_px = 84, cov = 88, q = 112, t = 144, crc = 168;
}  // namespace pose_off
static_assert(pose_off::crc + 4 == kPoseDatagramSize);

namespace event_off {
constexpr size_t magic = 0, version = 4, length = 6, sequence = 8, type = 16, text_length = 18,
                 reserved = 20, t_rt = 24, t_mono = 32, value = 40, text = 48, crc = 112;
}  // namespace event_off
static_assert(event_off::text + kEventTextSize == event_off::crc);
static_assert(event_off::crc + 4 == kEventDatagramSize);

std::string hex32(uint32_t v) {
  char buf[16];
  std::snprintf(buf, sizeof buf, "0x%08X", v);
  return buf;
}

// The checks shared by both datagram types, in the order a receiver should make them.
Result<void> check_header(std::span<const uint8_t> b, const std::array<uint8_t, 4>& magic,
                          size_t size, const char* what) {
  const std::string name = what;
  if (b.size() < 8)
    return make_error(name + " datagram: " + std::to_string(b.size()) +
                      " bytes, too short for the 8-byte header");
  if (!std::equal(magic.begin(), magic.end(), b.begin()))
    return make_error(name + " datagram: bad magic at byte 0");
  const uint16_t version = get_u16(b.data() + 4);
  if (version != kProtocolVersion)
    return make_error(name + " datagram: unsupported version " + std::to_string(version) +
                      " at byte 4 (this receiver reads " + std::to_string(kProtocolVersion) + ")");
  const uint16_t length = get_u16(b.data() + 6);
  if (length != size)
    return make_error(name + " datagram: length field " + std::to_string(length) +
                      " at byte 6, expected " + std::to_string(size));
  if (b.size() < size)
    return make_error(name + " datagram: truncated, " + std::to_string(b.size()) + " of " +
                      std::to_string(size) + " bytes");
  if (b.size() > size)
    return make_error(name + " datagram: oversized, " + std::to_string(b.size()) + " bytes, expected " +
                      std::to_string(size));
  const uint32_t stored = get_u32(b.data() + size - 4);
  const uint32_t computed = crc32(b.data(), size - 4);
  if (stored != computed)
    return make_error(name + " datagram: CRC mismatch at byte " + std::to_string(size - 4) +
                      ": stored " + hex32(stored) + ", computed " + hex32(computed));
  return {};
}

}  // namespace

DatagramKind classify(std::span<const uint8_t> b) {
  if (b.size() < 4) return DatagramKind::unknown;
  if (std::equal(kPoseMagic.begin(), kPoseMagic.end(), b.begin())) return DatagramKind::pose;
  if (std::equal(kEventMagic.begin(), kEventMagic.end(), b.begin())) return DatagramKind::event;
  return DatagramKind::unknown;
}

PoseDatagram encode_pose(const PublishedPose& p) {
  using namespace pose_off;
  PoseDatagram d{};
  uint8_t* b = d.data();
  std::copy(kPoseMagic.begin(), kPoseMagic.end(), b + magic);
  put_u16(b + version, kProtocolVersion);
  put_u16(b + length, static_cast<uint16_t>(kPoseDatagramSize));
  put_u64(b + sequence, p.sequence);
  put_i64(b + frame_set, p.frame_set);
  put_i64(b + t_mid_rt, p.t_mid_exposure_realtime_ns);
  put_i64(b + t_mid_mono, p.t_mid_exposure_monotonic_ns);
  put_i64(b + t_pub_rt, p.t_publish_realtime_ns);
  put_i64(b + t_pub_mono, p.t_publish_monotonic_ns);
  put_i64(b + latency, p.latency_ns());
  put_u8(b + status, static_cast<uint8_t>(p.status));
  put_u8(b + frame, static_cast<uint8_t>(p.frame));
  put_u16(b + reserved, 0);
  put_u32(b + flags, p.flags);
  put_u32(b + reference_id, p.reference_id);
  put_i32(b + landmarks, p.landmarks);
  put_i32(b + inliers, p.inliers);
  put_f32(b + rms_px, p.rms_px);
  for (size_t i = 0; i < 6; ++i) put_f32(b + cov + 4 * i, p.covariance_diag[i]);
  put_f64(b + q + 0, p.q.w());
  put_f64(b + q + 8, p.q.x());
  put_f64(b + q + 16, p.q.y());
  put_f64(b + q + 24, p.q.z());
  for (Eigen::Index i = 0; i < 3; ++i) put_f64(b + t + 8 * static_cast<size_t>(i), p.t_mm[i]);
  put_u32(b + crc, crc32(b, crc));
  return d;
}

Result<PublishedPose> decode_pose(std::span<const uint8_t> bytes) {
  using namespace pose_off;
  if (auto h = check_header(bytes, kPoseMagic, kPoseDatagramSize, "pose"); !h) return h.error();
  const uint8_t* b = bytes.data();
  PublishedPose p;
  p.sequence = get_u64(b + sequence);
  p.frame_set = get_i64(b + frame_set);
  p.t_mid_exposure_realtime_ns = get_i64(b + t_mid_rt);
  p.t_mid_exposure_monotonic_ns = get_i64(b + t_mid_mono);
  p.t_publish_realtime_ns = get_i64(b + t_pub_rt);
  p.t_publish_monotonic_ns = get_i64(b + t_pub_mono);
  const uint8_t st = b[status];
  if (st > static_cast<uint8_t>(PoseStatus::lost))
    return make_error("pose datagram: status " + std::to_string(st) + " at byte 64 out of range 0..2");
  p.status = static_cast<PoseStatus>(st);
  const uint8_t fr = b[frame];
  if (fr > static_cast<uint8_t>(PoseFrame::scanner))
    return make_error("pose datagram: frame " + std::to_string(fr) + " at byte 65 out of range 0..1");
  p.frame = static_cast<PoseFrame>(fr);
  p.flags = get_u32(b + flags);
  p.reference_id = get_u32(b + reference_id);
  p.landmarks = get_i32(b + landmarks);
  p.inliers = get_i32(b + inliers);
  p.rms_px = get_f32(b + rms_px);
  for (size_t i = 0; i < 6; ++i) p.covariance_diag[i] = get_f32(b + cov + 4 * i);
  p.q = Eigen::Quaterniond(get_f64(b + q), get_f64(b + q + 8), get_f64(b + q + 16), get_f64(b + q + 24));
  for (Eigen::Index i = 0; i < 3; ++i) p.t_mm[i] = get_f64(b + t + 8 * static_cast<size_t>(i));

  if (!std::isfinite(p.rms_px) ||
      !std::all_of(p.covariance_diag.begin(), p.covariance_diag.end(), [](float v) { return std::isfinite(v); }))
    return make_error("pose datagram: non-finite quality value (bytes 84..111)");
  if (!p.q.coeffs().allFinite()) return make_error("pose datagram: non-finite quaternion (bytes 112..143)");
  if (!p.t_mm.allFinite()) return make_error("pose datagram: non-finite translation (bytes 144..167)");
  const double norm = p.q.norm();
  if (std::abs(norm - 1.0) > kQuaternionNormTolerance)
    return make_error("pose datagram: quaternion norm " + std::to_string(norm) +
                      " at bytes 112..143 is not 1");
  return p;
}

EventDatagram encode_event(const TrackerEvent& e) {
  using namespace event_off;
  EventDatagram d{};
  uint8_t* b = d.data();
  std::copy(kEventMagic.begin(), kEventMagic.end(), b + magic);
  put_u16(b + version, kProtocolVersion);
  put_u16(b + length, static_cast<uint16_t>(kEventDatagramSize));
  put_u64(b + sequence, e.sequence);
  put_u16(b + type, static_cast<uint16_t>(e.type));
  const size_t n = std::min(e.text.size(), kEventTextSize);
  put_u16(b + text_length, static_cast<uint16_t>(n));
  put_u32(b + reserved, 0);
  put_i64(b + t_rt, e.t_realtime_ns);
  put_i64(b + t_mono, e.t_monotonic_ns);
  put_i64(b + value, e.value);
  std::memcpy(b + text, e.text.data(), n);  // the rest stays zero
  put_u32(b + crc, crc32(b, crc));
  return d;
}

Result<TrackerEvent> decode_event(std::span<const uint8_t> bytes) {
  using namespace event_off;
  if (auto h = check_header(bytes, kEventMagic, kEventDatagramSize, "event"); !h) return h.error();
  const uint8_t* b = bytes.data();
  TrackerEvent e;
  e.sequence = get_u64(b + sequence);
  const uint16_t ty = get_u16(b + type);
  // Unknown non-zero types are passed on: receivers ignore types they do not know (section 2).
  if (ty == 0) return make_error("event datagram: event type 0 at byte 16 is not defined");
  e.type = static_cast<EventType>(ty);
  const uint16_t n = get_u16(b + text_length);
  if (n > kEventTextSize)
    return make_error("event datagram: text length " + std::to_string(n) + " at byte 18 exceeds " +
                      std::to_string(kEventTextSize));
  e.t_realtime_ns = get_i64(b + t_rt);
  e.t_monotonic_ns = get_i64(b + t_mono);
  e.value = get_i64(b + value);
  e.text.assign(reinterpret_cast<const char*>(b + text), n);
  return e;
}

}  // namespace headtrack::udp
