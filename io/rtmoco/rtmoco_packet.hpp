// Stanford RTMOCO UDP packets (docs/protocol.md section 5; dhen2714/TrackerOV7251 scanner.py,
// tracker_client.py): tracker->scanner 60 bytes = 15 float32, scanner->tracker 40 bytes =
// 10 int32, both in the configured byte order.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>

#include "io/outputs/published_pose.hpp"
#include "io/udp/wire.hpp"
#include "pipeline/core/result.hpp"

namespace headtrack::rtmoco {

using wire::ByteOrder;

inline constexpr size_t kTrackerPacketSize = 60;
inline constexpr size_t kScannerPacketSize = 40;

// RTMOCO status bit numbering 0-12 (scanner.py); the packet carries the mask as a float.
enum StatusBit : uint32_t {
  kMarkerNotFound = 1u << 0,
  kMarkerTooClose = 1u << 1,
  kMarkerTooFar = 1u << 2,
  kPlanarPoseMode = 1u << 3,
  kHighVelocity = 1u << 4,
  kIllCond = 1u << 5,
  kInsufficientPoints = 1u << 6,
  kTooLeft = 1u << 7,
  kTooRight = 1u << 8,
  kTooSuperior = 1u << 9,
  kTooInferior = 1u << 10,
  kReferencePosNotSet = 1u << 11,
  kSystemUncalibrated = 1u << 12,
};

enum class SeqType : int { imaging = 0, mtrack = 1, pause = 2 };

// The map from our status and flags (docs/protocol.md section 5):
//   status lost -> MARKER_NOT_FOUND; kFlagHighVelocity -> HIGH_VELOCITY;
//   kFlagIllConditioned -> ILL_COND; kFlagInsufficientPoints -> INSUFFICIENT_POINTS;
//   reference_id == 0 (no reference yet) -> REFERENCE_POS_NOT_SET;
//   frame == tracker (no cross-calibration configured) -> SYSTEM_UNCALIBRATED.
uint32_t status_bits(const PublishedPose& pose);

struct TrackerPacket {
  int packet_type = 0;  // 0 OPTICAL, 1 PACE, 2 MTRACK, 3 DWIPHASECORR
  uint32_t status = 0;  // StatusBit mask
  int seq_type = 0;     // SeqType
  std::array<float, 9> R_row_major{};
  std::array<float, 3> t_mm{};
};

TrackerPacket make_tracker_packet(const PublishedPose& pose, int packet_type,
                                  SeqType seq_type = SeqType::imaging);
std::array<uint8_t, kTrackerPacketSize> encode_tracker_packet(const TrackerPacket& p, ByteOrder order);
// Used by tests and by fake scanners: size-checked, status must be an integral mask < 2^13.
Result<TrackerPacket> decode_tracker_packet(std::span<const uint8_t> bytes, ByteOrder order);

struct ScannerPacket {
  int32_t frame = 0;
  int32_t slice = 0;
  int32_t table_location = 0;    // scanner units as sent; recorded, cross-cal update is site work
  int32_t initial_position = 0;  // non-zero: "set initial position" (reference reset)
  std::array<int32_t, 6> reserved{};
};

std::array<uint8_t, kScannerPacketSize> encode_scanner_packet(const ScannerPacket& p, ByteOrder order);
Result<ScannerPacket> decode_scanner_packet(std::span<const uint8_t> bytes, ByteOrder order);

Result<ByteOrder> parse_byte_order(const std::string& text);  // "little" | "big"

}  // namespace headtrack::rtmoco
