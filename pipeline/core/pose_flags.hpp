// Quality flags of a pose. The bit positions are part of the output protocols
// (docs/protocol.md), so bits are only ever added, never renumbered.
#pragma once

#include <cstdint>
#include <string>
#include <utility>

namespace headtrack {

enum PoseFlag : uint32_t {
  kFlagInsufficientPoints = 1u << 0,
  kFlagIllConditioned = 1u << 1,
  kFlagHighVelocity = 1u << 2,
  kFlagNonRigidSuspected = 1u << 3,
  kFlagJumpRejected = 1u << 4,
  kFlagRelocalized = 1u << 5,
  kFlagReferenceSet = 1u << 6,  // this frame initialised the map and defined the reference
  kFlagHighResidual = 1u << 7,
  kFlagNoPrediction = 1u << 8,
  kFlagCameraMissing = 1u << 9,  // at least one camera's image was missing from the frame set
};

// "insufficient_points|high_velocity", empty when no flag is set.
inline std::string describe_flags(uint32_t flags) {
  static const std::pair<uint32_t, const char*> names[] = {
      {kFlagInsufficientPoints, "insufficient_points"}, {kFlagIllConditioned, "ill_conditioned"},
      {kFlagHighVelocity, "high_velocity"}, {kFlagNonRigidSuspected, "non_rigid_suspected"},
      {kFlagJumpRejected, "jump_rejected"}, {kFlagRelocalized, "relocalized"},
      {kFlagReferenceSet, "reference_set"}, {kFlagHighResidual, "high_residual"},
      {kFlagNoPrediction, "no_prediction"}, {kFlagCameraMissing, "camera_missing"}};
  std::string out;
  for (const auto& [bit, name] : names)
    if (flags & bit) out += (out.empty() ? "" : "|") + std::string(name);
  return out;
}

}  // namespace headtrack
