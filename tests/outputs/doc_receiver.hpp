// A receiver written from docs/protocol.md sections 1-2 alone: it includes nothing from io/udp
// and reads the bytes at the offsets the document gives, with its own bitwise CRC-32. Tests
// check that it agrees with the sender, so the document and the code cannot drift apart.
#pragma once

#include <cmath>
#include <cstdint>
#include <cstring>
#include <optional>
#include <string>
#include <vector>

namespace headtrack::doc_receiver {

struct Pose {
  uint64_t sequence;
  int64_t frame_set, t_mid_rt, t_mid_mono, t_pub_rt, t_pub_mono, latency;
  uint8_t status, frame;
  uint32_t flags, reference_id;
  int32_t landmarks, inliers;
  float rms_px, cov[6];
  double qw, qx, qy, qz, tx, ty, tz;
};

struct Event {
  uint64_t sequence;
  uint16_t type;
  int64_t t_rt, t_mono, value;
  std::string text;
};

// "CRC-32 (IEEE 802.3, as zlib.crc32)", computed bit by bit as the document describes it.
inline uint32_t crc32_bitwise(const uint8_t* p, size_t n) {
  uint32_t c = 0xFFFFFFFFu;
  for (size_t i = 0; i < n; ++i) {
    c ^= p[i];
    for (int k = 0; k < 8; ++k) c = (c >> 1) ^ (0xEDB88320u & (0u - (c & 1u)));
  }
  return ~c;
}

// "All integers little-endian two's complement, floats IEEE 754."
inline uint64_t le(const uint8_t* p, int n) {
  uint64_t v = 0;
  for (int i = n - 1; i >= 0; --i) v = (v << 8) | p[i];
  return v;
}
inline int64_t i64(const uint8_t* p) { return static_cast<int64_t>(le(p, 8)); }
inline int32_t i32(const uint8_t* p) { return static_cast<int32_t>(static_cast<uint32_t>(le(p, 4))); }
inline float f32(const uint8_t* p) {
  const uint32_t u = static_cast<uint32_t>(le(p, 4));
  float f;
  std::memcpy(&f, &u, 4);
  return f;
}
inline double f64(const uint8_t* p) {
  const uint64_t u = le(p, 8);
  double d;
  std::memcpy(&d, &u, 8);
  return d;
}

// Section 1's receiver checklist: size 172, "HTPS", version 1, length 172, CRC over 0..167.
inline std::optional<Pose> parse_pose(const std::vector<uint8_t>& d) {
  if (d.size() != 172 || std::memcmp(d.data(), "HTPS", 4) != 0) return std::nullopt;
  if (le(&d[4], 2) != 1 || le(&d[6], 2) != 172) return std::nullopt;
  if (le(&d[168], 4) != crc32_bitwise(d.data(), 168)) return std::nullopt;
  const uint8_t* b = d.data();
  Pose p{};
  p.sequence = le(b + 8, 8);
  p.frame_set = i64(b + 16);
  p.t_mid_rt = i64(b + 24);
  p.t_mid_mono = i64(b + 32);
  p.t_pub_rt = i64(b + 40);
  p.t_pub_mono = i64(b + 48);
  p.latency = i64(b + 56);
  p.status = b[64];
  p.frame = b[65];
  p.flags = static_cast<uint32_t>(le(b + 68, 4));
  p.reference_id = static_cast<uint32_t>(le(b + 72, 4));
  p.landmarks = i32(b + 76);
  p.inliers = i32(b + 80);
  p.rms_px = f32(b + 84);
  for (int i = 0; i < 6; ++i) p.cov[i] = f32(b + 88 + 4 * i);
  p.qw = f64(b + 112);
  p.qx = f64(b + 120);
  p.qy = f64(b + 128);
  p.qz = f64(b + 136);
  p.tx = f64(b + 144);
  p.ty = f64(b + 152);
  p.tz = f64(b + 160);
  if (p.status > 2) return std::nullopt;
  return p;
}

// Section 2: size 116, "HTEV", version 1, length 116, CRC over 0..111.
inline std::optional<Event> parse_event(const std::vector<uint8_t>& d) {
  if (d.size() != 116 || std::memcmp(d.data(), "HTEV", 4) != 0) return std::nullopt;
  if (le(&d[4], 2) != 1 || le(&d[6], 2) != 116) return std::nullopt;
  if (le(&d[112], 4) != crc32_bitwise(d.data(), 112)) return std::nullopt;
  const uint8_t* b = d.data();
  Event e{};
  e.sequence = le(b + 8, 8);
  e.type = static_cast<uint16_t>(le(b + 16, 2));
  const size_t n = static_cast<size_t>(le(b + 18, 2));
  if (n > 64) return std::nullopt;
  e.t_rt = i64(b + 24);
  e.t_mono = i64(b + 32);
  e.value = i64(b + 40);
  e.text.assign(reinterpret_cast<const char*>(b + 48), n);
  return e;
}

}  // namespace headtrack::doc_receiver
