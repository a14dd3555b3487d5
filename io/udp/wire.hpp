// Explicit byte-order encoding for the wire formats (docs/protocol.md): every field is written
// byte by byte, so the layout never depends on struct padding or the host's endianness.
#pragma once

#include <bit>
#include <cstddef>
#include <cstdint>
#include <cstring>

namespace headtrack::wire {

enum class ByteOrder { little, big };

inline void put_u8(uint8_t* p, uint8_t v) { p[0] = v; }

template <typename U>
inline void put_uint(uint8_t* p, U v, ByteOrder order = ByteOrder::little) {
  for (size_t i = 0; i < sizeof(U); ++i) {
    const size_t shift = 8 * (order == ByteOrder::little ? i : sizeof(U) - 1 - i);
    p[i] = static_cast<uint8_t>(v >> shift);
  }
}

template <typename U>
inline U get_uint(const uint8_t* p, ByteOrder order = ByteOrder::little) {
  U v = 0;
  for (size_t i = 0; i < sizeof(U); ++i) {
    const size_t shift = 8 * (order == ByteOrder::little ? i : sizeof(U) - 1 - i);
    v = static_cast<U>(v | (static_cast<U>(p[i]) << shift));
  }
  return v;
}

inline void put_u16(uint8_t* p, uint16_t v, ByteOrder o = ByteOrder::little) { put_uint(p, v, o); }
inline void put_u32(uint8_t* p, uint32_t v, ByteOrder o = ByteOrder::little) { put_uint(p, v, o); }
inline void put_u64(uint8_t* p, uint64_t v, ByteOrder o = ByteOrder::little) { put_uint(p, v, o); }
inline void put_i32(uint8_t* p, int32_t v, ByteOrder o = ByteOrder::little) {
  put_uint(p, static_cast<uint32_t>(v), o);
}
inline void put_i64(uint8_t* p, int64_t v, ByteOrder o = ByteOrder::little) {
  put_uint(p, static_cast<uint64_t>(v), o);
}
// IEEE 754 binary32/binary64 bit patterns, in the given byte order.
inline void put_f32(uint8_t* p, float v, ByteOrder o = ByteOrder::little) {
  put_uint(p, std::bit_cast<uint32_t>(v), o);
}
inline void put_f64(uint8_t* p, double v, ByteOrder o = ByteOrder::little) {
  put_uint(p, std::bit_cast<uint64_t>(v), o);
}

inline uint16_t get_u16(const uint8_t* p, ByteOrder o = ByteOrder::little) { return get_uint<uint16_t>(p, o); }
inline uint32_t get_u32(const uint8_t* p, ByteOrder o = ByteOrder::little) { return get_uint<uint32_t>(p, o); }
inline uint64_t get_u64(const uint8_t* p, ByteOrder o = ByteOrder::little) { return get_uint<uint64_t>(p, o); }
inline int32_t get_i32(const uint8_t* p, ByteOrder o = ByteOrder::little) {
  return static_cast<int32_t>(get_uint<uint32_t>(p, o));
}
inline int64_t get_i64(const uint8_t* p, ByteOrder o = ByteOrder::little) {
  return static_cast<int64_t>(get_uint<uint64_t>(p, o));
}
inline float get_f32(const uint8_t* p, ByteOrder o = ByteOrder::little) {
  return std::bit_cast<float>(get_uint<uint32_t>(p, o));
}
inline double get_f64(const uint8_t* p, ByteOrder o = ByteOrder::little) {
  return std::bit_cast<double>(get_uint<uint64_t>(p, o));
}

}  // namespace headtrack::wire
