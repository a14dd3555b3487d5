// Test-only reader built from docs/protocol.md section 3 (no io/shm includes).
#pragma once

#include <cstdint>
#include <string>

struct DocPose {
  uint64_t sequence = 0;
  int64_t frame_set = 0;
  int64_t t_mid_exposure_realtime_ns = 0, t_mid_exposure_monotonic_ns = 0;
  int64_t t_publish_realtime_ns = 0, t_publish_monotonic_ns = 0;
  double q_wxyz[4] = {};
  double t_mm[3] = {};
  float covariance_diag[6] = {};
  float rms_px = 0;
  uint32_t flags = 0, reference_id = 0;
  int32_t landmarks = 0, inliers = 0;
  uint8_t status = 0, frame = 0;
  int32_t writer_pid = 0;
  int64_t heartbeat_ns = 0;
};

// Empty string on success, otherwise what was wrong.
std::string doc_read_latest(const char* name, DocPose& out);
