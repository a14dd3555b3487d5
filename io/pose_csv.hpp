// Pose CSV (docs/pose-csv.md): the tracker's output, one row per frame set.
#pragma once

#include <Eigen/Geometry>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "pipeline/core/result.hpp"

namespace headtrack {

enum class PoseStatus { ok, suspect, lost };
const char* to_string(PoseStatus s);

// Motion of the head since the reference frame, in the rig frame: p_rig_now = R*p_rig_ref + t.
struct PoseRecord {
  int64_t frame = 0;
  int64_t t_ns = 0;
  PoseStatus status = PoseStatus::lost;
  Eigen::Quaterniond q = Eigen::Quaterniond::Identity();  // w first in the file
  Eigen::Vector3d t_mm = Eigen::Vector3d::Zero();
  int landmarks = 0;
  int inliers = 0;
  double rms_px = 0;
  uint32_t flags = 0;  // PoseFlag bits (pipeline/core/pose_flags.hpp): why a pose is suspect or lost

  Eigen::Isometry3d motion_m() const;  // translation converted to metres
};

inline constexpr const char* kPoseCsvHeader =
    "frame,timestamp_ns,status,qw,qx,qy,qz,tx_mm,ty_mm,tz_mm,landmarks,inliers,rms_px,flags";

Result<std::vector<PoseRecord>> load_pose_csv(const std::filesystem::path& file);
std::string format_pose_row(const PoseRecord& r);

class PoseCsvWriter {
 public:
  static Result<PoseCsvWriter> open(const std::filesystem::path& file);
  Result<void> write(const PoseRecord& r);
  void flush() { out_.flush(); }

 private:
  std::filesystem::path file_;
  std::ofstream out_;
};

}  // namespace headtrack
