// Test helper: a pose with every field set to a distinct, non-trivial value.
#pragma once

#include "io/outputs/published_pose.hpp"

namespace headtrack::test {

inline PublishedPose sample_pose(uint64_t sequence = 0x0102030405060708ull) {
  PublishedPose p;
  p.sequence = sequence;
  p.frame_set = -1234567890123ll;
  p.t_mid_exposure_realtime_ns = 1765000000123456789ll;
  p.t_mid_exposure_monotonic_ns = 987654321012ll;
  p.t_publish_realtime_ns = 1765000000143456789ll;
  p.t_publish_monotonic_ns = 987674321012ll;  // 20 ms later
  p.status = PoseStatus::suspect;
  p.flags = kFlagHighVelocity | kFlagCameraMissing;
  p.reference_id = 0xA1B2C3D4u;
  p.frame = PoseFrame::scanner;
  p.landmarks = 321;
  p.inliers = 287;
  p.rms_px = 0.4375f;
  p.covariance_diag = {1e-8f, 2e-8f, 3e-8f, 1e-4f, 2e-4f, 3e-4f};
  p.q = Eigen::Quaterniond(Eigen::AngleAxisd(0.05, Eigen::Vector3d(0.3, -0.5, 0.8).normalized()));
  p.t_mm = Eigen::Vector3d(1.25, -2.5, 3.125);
  return p;
}

}  // namespace headtrack::test
