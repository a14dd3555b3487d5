// Bounded incoming-message parser for OpenIGTLink v2 (see igtl_wire.hpp for why it exists).
#include "io/igtl/igtl_wire.hpp"

#include <igtl_util.h>

#include <algorithm>
#include <cstring>

namespace headtrack::igtl_wire {
namespace {

uint64_t be64(const uint8_t* p) {
  uint64_t v = 0;
  for (int i = 0; i < 8; ++i) v = (v << 8) | p[i];
  return v;
}
uint32_t be32(const uint8_t* p) {
  return (uint32_t{p[0]} << 24) | (uint32_t{p[1]} << 16) | (uint32_t{p[2]} << 8) | p[3];
}
uint16_t be16(const uint8_t* p) { return static_cast<uint16_t>((p[0] << 8) | p[1]); }

// Copies a fixed-width, NUL-padded name field; false if it holds non-printable bytes or has
// printable bytes after the first NUL.
template <size_t N>
bool copy_name(const uint8_t* src, size_t width, std::array<char, N>& dst) {
  dst.fill('\0');
  bool ended = false;
  for (size_t i = 0; i < width; ++i) {
    const uint8_t c = src[i];
    if (c == 0) {
      ended = true;
      continue;
    }
    if (ended || c < 0x20 || c > 0x7e) return false;
    dst[i] = static_cast<char>(c);
  }
  return true;
}

bool type_is(const Header& h, const char* name) { return std::strcmp(h.type.data(), name) == 0; }

bool crc_ok(const Header& h, const uint8_t* body, size_t size) {
  // crc64() takes a non-const pointer but only reads.
  return crc64(const_cast<uint8_t*>(body), size, 0) == h.crc;
}

}  // namespace

bool parse_header(const uint8_t* b, Header& out) {
  out.version = be16(b);
  if (out.version != 1 && out.version != 2) return false;
  if (!copy_name(b + 2, 12, out.type) || out.type[0] == '\0') return false;
  if (!copy_name(b + 14, 20, out.device)) return false;
  out.timestamp = be64(b + 34);
  out.body_size = be64(b + 42);
  out.crc = be64(b + 50);
  return true;
}

Reader::Step Reader::next(const uint8_t*& p, const uint8_t* end, Message& out) {
  while (p < end) {
    switch (state_) {
      case State::header: {
        const size_t n = std::min(static_cast<size_t>(end - p), kHeaderSize - header_fill_);
        std::memcpy(header_bytes_.data() + header_fill_, p, n);
        header_fill_ += n;
        p += n;
        if (header_fill_ < kHeaderSize) return Step::need_more;
        header_fill_ = 0;
        if (!parse_header(header_bytes_.data(), header_)) {
          problem_ = "garbage OpenIGTLink header (version or name fields invalid)";
          return Step::fatal;
        }
        const Header& h = header_;
        uint64_t want_min = 0;
        uint64_t want_max = 0;
        bool act = true;
        if (type_is(h, "STT_TDATA")) {
          want_min = want_max = kSttTdataBody;
        } else if (type_is(h, "STP_TDATA")) {
          want_min = want_max = 0;
        } else if (type_is(h, "TRANSFORM")) {
          want_min = want_max = kTransformBody;
        } else if (type_is(h, "STATUS")) {
          want_min = kStatusMinBody;
          want_max = kStatusMaxBody;
        } else {
          act = false;
        }
        if (h.body_size > kMaxSkippedBody) {
          problem_ = std::string("OpenIGTLink ") + h.type.data() + " body of " + std::to_string(h.body_size) +
                     " bytes exceeds the " + std::to_string(kMaxSkippedBody) + "-byte limit";
          return Step::fatal;
        }
        if (!act || h.body_size < want_min || h.body_size > want_max) {
          skip_is_bad_ = act;
          skip_problem_ = act ? std::string("OpenIGTLink ") + h.type.data() + " with BODY_SIZE " +
                                    std::to_string(h.body_size) + " (expected " + std::to_string(want_min) +
                                    (want_max != want_min ? ".." + std::to_string(want_max) : std::string()) + ")"
                              : std::string();
          skip_left_ = h.body_size;
          state_ = State::body_skipped;
        } else {
          body_fill_ = 0;
          state_ = State::body_buffered;
        }
        break;
      }
      case State::body_skipped: {
        const uint64_t n = std::min<uint64_t>(static_cast<uint64_t>(end - p), skip_left_);
        p += n;
        skip_left_ -= n;
        break;
      }
      case State::body_buffered: {
        const size_t n = std::min(static_cast<size_t>(end - p), static_cast<size_t>(header_.body_size) - body_fill_);
        std::memcpy(body_.data() + body_fill_, p, n);
        body_fill_ += n;
        p += n;
        break;
      }
    }
    // A zero-length body completes right after its header, so check completion here.
    if (state_ == State::body_skipped && skip_left_ == 0) {
      state_ = State::header;
      out = Message{};
      out.header = header_;
      out.kind = skip_is_bad_ ? Kind::bad : Kind::other;
      out.problem = skip_problem_;
      return Step::message;
    }
    if (state_ == State::body_buffered && body_fill_ == header_.body_size) {
      state_ = State::header;
      out = Message{};
      out.header = header_;
      const uint8_t* b = body_.data();
      const size_t size = body_fill_;
      if (!crc_ok(header_, b, size)) {
        out.kind = Kind::bad;
        out.problem = std::string("OpenIGTLink ") + header_.type.data() + " CRC mismatch";
        return Step::message;
      }
      if (type_is(header_, "STT_TDATA")) {
        out.kind = Kind::start_tdata;
        out.resolution_ms = static_cast<int32_t>(be32(b));
        if (out.resolution_ms < 0) out.resolution_ms = 0;
      } else if (type_is(header_, "STP_TDATA")) {
        out.kind = Kind::stop_tdata;
      } else if (type_is(header_, "TRANSFORM")) {
        out.kind = Kind::transform;
        for (size_t i = 0; i < 12; ++i) {
          const uint32_t bits = be32(b + 4 * i);
          std::memcpy(&out.matrix[i], &bits, sizeof(float));
        }
      } else {  // STATUS
        out.kind = Kind::status;
        out.status_code = be16(b);
        out.status_subcode = static_cast<int64_t>(be64(b + 2));
        const char* text = reinterpret_cast<const char*>(b + kStatusMinBody);
        const size_t text_len = size - kStatusMinBody;
        out.status_text.assign(text, strnlen(text, text_len));
      }
      return Step::message;
    }
  }
  // p == end: a zero-body message whose header just completed was handled above.
  return Step::need_more;
}

uint64_t realtime_ns_to_igtl(int64_t t_ns) {
  if (t_ns <= 0) return 0;
  const uint64_t sec = static_cast<uint64_t>(t_ns) / 1'000'000'000u;
  const uint64_t nsec = static_cast<uint64_t>(t_ns) % 1'000'000'000u;
  // Round to the nearest 2^-32 s (0.23 ns) so a round trip is exact to 1 ns.
  const uint64_t frac = ((nsec << 32) + 500'000'000u) / 1'000'000'000u;
  return (sec << 32) + frac;  // frac == 2^32 carries into the seconds correctly
}

int64_t igtl_to_realtime_ns(uint64_t stamp) {
  const uint64_t sec = stamp >> 32;
  const uint64_t frac = stamp & 0xffffffffu;
  const uint64_t nsec = (frac * 1'000'000'000u + (uint64_t{1} << 31)) >> 32;
  return static_cast<int64_t>(sec * 1'000'000'000u + nsec);
}

}  // namespace headtrack::igtl_wire
