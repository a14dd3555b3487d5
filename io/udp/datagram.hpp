// The native UDP datagrams (docs/protocol.md sections 1 and 2): one pose or one event per
// datagram, fixed size, little-endian, CRC-32 protected. Encoding is explicit byte by byte.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>

#include "io/outputs/published_pose.hpp"
#include "pipeline/core/result.hpp"

namespace headtrack::udp {

inline constexpr uint16_t kProtocolVersion = 1;
// Magic numbers: the ASCII bytes "HTPS" (pose) and "HTEV" (event) in datagram order.
inline constexpr std::array<uint8_t, 4> kPoseMagic{'H', 'T', 'P', 'S'};
inline constexpr std::array<uint8_t, 4> kEventMagic{'H', 'T', 'E', 'V'};
inline constexpr size_t kPoseDatagramSize = 172;
inline constexpr size_t kEventDatagramSize = 116;
inline constexpr size_t kEventTextSize = 64;
// Largest accepted deviation of |q| from 1: the sender normalises in double precision.
inline constexpr double kQuaternionNormTolerance = 1e-6;

using PoseDatagram = std::array<uint8_t, kPoseDatagramSize>;
using EventDatagram = std::array<uint8_t, kEventDatagramSize>;

enum class DatagramKind { pose, event, unknown };
// By magic only (no validation): lets a receiver route a datagram to the right decoder.
DatagramKind classify(std::span<const uint8_t> bytes);

// Encodes the pose as given (a lost pose keeps its status and identity pose); the latency field
// is t_publish_monotonic_ns - t_mid_exposure_monotonic_ns.
PoseDatagram encode_pose(const PublishedPose& pose);
// Validates size, magic, version, length, CRC, status and frame range, finite values and the
// quaternion norm; the error says which check failed and at which byte offset.
Result<PublishedPose> decode_pose(std::span<const uint8_t> bytes);

// Text longer than kEventTextSize bytes is truncated (at a byte boundary).
EventDatagram encode_event(const TrackerEvent& event);
Result<TrackerEvent> decode_event(std::span<const uint8_t> bytes);

}  // namespace headtrack::udp
