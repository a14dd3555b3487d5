// Quality flags of a pose. The bit positions are part of the output protocols
// (docs/protocol.md), so bits are only ever added, never renumbered.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>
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
  kFlagSurfaceOnly = 1u << 10,   // registered by surface geometry alone (pose.surface_fallback)
};

inline constexpr std::pair<uint32_t, const char*> kPoseFlagNames[] = {
    {kFlagInsufficientPoints, "insufficient_points"}, {kFlagIllConditioned, "ill_conditioned"},
    {kFlagHighVelocity, "high_velocity"}, {kFlagNonRigidSuspected, "non_rigid_suspected"},
    {kFlagJumpRejected, "jump_rejected"}, {kFlagRelocalized, "relocalized"},
    {kFlagReferenceSet, "reference_set"}, {kFlagHighResidual, "high_residual"},
    {kFlagNoPrediction, "no_prediction"}, {kFlagCameraMissing, "camera_missing"},
    {kFlagSurfaceOnly, "surface_only"}};

// "insufficient_points|high_velocity", empty when no flag is set.
inline std::string describe_flags(uint32_t flags) {
  std::string out;
  for (const auto& [bit, name] : kPoseFlagNames)
    if (flags & bit) out += (out.empty() ? "" : "|") + std::string(name);
  return out;
}

// The inverse of describe_flags. Names it does not know (flags of a later version) are skipped:
// they are reported in *unknown when it is given.
inline uint32_t parse_flags(std::string_view text, std::string* unknown = nullptr) {
  uint32_t flags = 0;
  while (!text.empty()) {
    const size_t bar = text.find('|');
    std::string_view name = text.substr(0, bar);
    while (!name.empty() && name.front() == ' ') name.remove_prefix(1);
    while (!name.empty() && name.back() == ' ') name.remove_suffix(1);
    bool known = name.empty();
    for (const auto& [bit, n] : kPoseFlagNames)
      if (name == n) {
        flags |= bit;
        known = true;
      }
    if (!known && unknown) *unknown += (unknown->empty() ? "" : "|") + std::string(name);
    if (bar == std::string_view::npos) break;
    text.remove_prefix(bar + 1);
  }
  return flags;
}

}  // namespace headtrack
