// Scanner-frame poses (docs/protocol.md section 6): the cross-calibration T_scanner_tracker and
// the conversion of a head motion from the tracker frame into the scanner frame.
#pragma once

#include <Eigen/Geometry>
#include <filesystem>
#include <string>

#include "io/outputs/published_pose.hpp"
#include "pipeline/core/result.hpp"

namespace headtrack {

// Largest accepted |R^T R - I| entry and |det R - 1| of a calibration file's rotation; the
// rotation is then projected onto SO(3) so that the conversion is exactly rigid.
inline constexpr double kRigidTolerance = 1e-5;

struct ScannerCalibration {
  // p_scanner = T_scanner_tracker_mm * p_tracker, translation in millimetres.
  Eigen::Isometry3d T_scanner_tracker_mm = Eigen::Isometry3d::Identity();
  std::filesystem::path file;
};

// YAML file with T_scanner_tracker ({rows: 4, cols: 4, data: [16 numbers row-major]} or a list
// of 16 numbers) and optional translation_unit (m, the default as in EuRoC's T_BS, or mm).
Result<ScannerCalibration> load_scanner_calibration(const std::filesystem::path& file);

// Checks a 4x4 row-major matrix is rigid (finite, orthonormal rotation, det +1, last row
// 0 0 0 1); `what` prefixes the error ("file.yaml: T_scanner_tracker").
Result<Eigen::Isometry3d> rigid_from_matrix(const Eigen::Matrix4d& m, const std::string& what);

// The head motion M_tracker (p_now = M p_ref in tracker coordinates) seen from the scanner:
// M_scanner = T_s_t * M_tracker * T_s_t^-1. Both in millimetres.
Eigen::Isometry3d motion_in_scanner_frame(const Eigen::Isometry3d& T_scanner_tracker_mm,
                                          const Eigen::Isometry3d& M_tracker_mm);

// Converts q, t_mm and the covariance diagonal in place and sets frame = scanner. A pose already
// in the scanner frame is left as it is. The covariance diagonal is rotated into the scanner axes
// as if its components were independent (the full covariance is not published); the lever-arm
// coupling of rotation into translation is not added.
void to_scanner_frame(PublishedPose& pose, const ScannerCalibration& calibration);

}  // namespace headtrack
