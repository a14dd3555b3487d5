// OpenIGTLink v2 wire helpers (docs/protocol.md section 4): our own bounded parser for incoming
// messages and the pose -> matrix/timestamp conversions. Incoming bytes never reach
// libopenigtlink's Unpack() unchecked: Debian's 1.11 STATUS UnpackBody reads past a short body
// (REFERENCE.md section 3.1), so every size is checked here first.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <string>

namespace headtrack::igtl_wire {

inline constexpr size_t kHeaderSize = 58;
inline constexpr uint64_t kMaxSkippedBody = 1 << 20;  // unknown types larger than this: drop peer
inline constexpr size_t kSttTdataBody = 36;            // int32 resolution + char coord[32]
inline constexpr size_t kTransformBody = 48;
inline constexpr size_t kStatusMinBody = 30;            // code, subcode, error name (+ text)
inline constexpr size_t kStatusMaxBody = 30 + 1024;    // text we accept (longer: bad input)
inline constexpr size_t kMaxBufferedBody = kStatusMaxBody;

struct Header {
  uint16_t version = 0;
  std::array<char, 13> type{};    // NUL-terminated
  std::array<char, 21> device{};  // NUL-terminated
  uint64_t timestamp = 0;         // 32.32 fixed point, Unix seconds (UTC)
  uint64_t body_size = 0;
  uint64_t crc = 0;
};

// Decodes a 58-byte header; false for garbage (unknown version, non-printable type or name,
// empty type). A garbage header desynchronises the TCP stream, so the peer must be dropped.
bool parse_header(const uint8_t* bytes, Header& out);

enum class Kind {
  start_tdata,  // STT_TDATA: resolution_ms (>= 0) and coordinate name
  stop_tdata,   // STP_TDATA
  transform,    // TRANSFORM: matrix (for clients of a server)
  status,       // STATUS: status_code, status_text
  other,        // valid framing, type we do not act on (body skipped)
  bad,          // valid framing, wrong size or CRC for its type (body skipped, count it)
};

struct Message {
  Kind kind = Kind::other;
  Header header;
  int32_t resolution_ms = 0;
  uint16_t status_code = 0;
  int64_t status_subcode = 0;
  std::string status_text;          // STATUS only (<= 1024 bytes)
  std::array<float, 12> matrix{};   // TRANSFORM: R11 R21 R31 R12 R22 R32 R13 R23 R33 TX TY TZ
  std::string problem;              // kind == bad: why
};

// Incremental, allocation-bounded reader of a byte stream of messages. Feed it whatever recv()
// returned; next() yields one complete message at a time.
class Reader {
 public:
  enum class Step { need_more, message, fatal };
  // Consumes from [*p, end) and advances *p. On `fatal` the stream cannot be resynchronised
  // (garbage header or an oversized body) and `problem()` says why.
  Step next(const uint8_t*& p, const uint8_t* end, Message& out);
  const std::string& problem() const { return problem_; }

 private:
  enum class State { header, body_buffered, body_skipped };
  State state_ = State::header;
  std::array<uint8_t, kHeaderSize> header_bytes_{};
  size_t header_fill_ = 0;
  Header header_;
  std::array<uint8_t, kMaxBufferedBody> body_{};
  size_t body_fill_ = 0;
  uint64_t skip_left_ = 0;
  bool skip_is_bad_ = false;
  std::string skip_problem_;
  std::string problem_;
};

// OpenIGTLink timestamp (32.32, Unix seconds) <-> CLOCK_REALTIME nanoseconds.
uint64_t realtime_ns_to_igtl(int64_t t_ns);
int64_t igtl_to_realtime_ns(uint64_t stamp);

}  // namespace headtrack::igtl_wire
