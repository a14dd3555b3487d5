#include "io/outputs/scanner_frame.hpp"

#include <yaml-cpp/yaml.h>

#include <Eigen/SVD>
#include <cmath>
#include <sstream>

namespace headtrack {

Result<Eigen::Isometry3d> rigid_from_matrix(const Eigen::Matrix4d& m, const std::string& what) {
  if (!m.allFinite()) return make_error(what + ": not finite");
  const Eigen::RowVector4d last = m.row(3);
  if ((last - Eigen::RowVector4d(0, 0, 0, 1)).cwiseAbs().maxCoeff() > 1e-12) {
    std::ostringstream s;
    s << what << ": last row is [" << last << "], expected [0 0 0 1]";
    return make_error(s.str());
  }
  const Eigen::Matrix3d R = m.topLeftCorner<3, 3>();
  const double ortho = (R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
  if (ortho > kRigidTolerance)
    return make_error(what + ": rotation is not orthonormal (max |R^T R - I| = " + std::to_string(ortho) +
                      "); is the translation in the wrong place or is it scaled?");
  const double det = R.determinant();
  if (std::abs(det - 1.0) > kRigidTolerance)
    return make_error(what + ": rotation determinant is " + std::to_string(det) +
                      ", expected +1 (a reflection: is one axis flipped?)");
  // Project onto SO(3): the file holds a few decimals, the conversion should not scale.
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(R, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = svd.matrixU() * svd.matrixV().transpose();
  T.translation() = m.topRightCorner<3, 1>();
  return T;
}

Result<ScannerCalibration> load_scanner_calibration(const std::filesystem::path& file) {
  const std::string name = file.string();
  YAML::Node root;
  try {
    root = YAML::LoadFile(name);
  } catch (const YAML::BadFile&) {
    return make_error(name + ": cannot read");
  } catch (const YAML::Exception& e) {
    return make_error(name + ": line " + std::to_string(e.mark.line + 1) + ": " + e.msg);
  }
  if (!root.IsMap()) return make_error(name + ": expected a map with key T_scanner_tracker");
  for (const auto& kv : root) {
    const std::string key = kv.first.as<std::string>("");
    if (key != "T_scanner_tracker" && key != "translation_unit")
      return make_error(name + ": unknown key '" + key + "' (allowed: T_scanner_tracker, translation_unit)");
  }
  const YAML::Node t = root["T_scanner_tracker"];
  if (!t) return make_error(name + ": missing key T_scanner_tracker");
  YAML::Node data = t;
  if (t.IsMap()) {
    const int rows = t["rows"].as<int>(-1), cols = t["cols"].as<int>(-1);
    if (rows != 4 || cols != 4)
      return make_error(name + ": T_scanner_tracker: rows/cols must be 4 and 4");
    data = t["data"];
  }
  if (!data.IsSequence() || data.size() != 16)
    return make_error(name + ": T_scanner_tracker: expected 16 numbers (row-major 4x4), got " +
                      (data.IsSequence() ? std::to_string(data.size()) : std::string("no list")));
  Eigen::Matrix4d m;
  for (int i = 0; i < 16; ++i) {
    try {
      m(i / 4, i % 4) = data[static_cast<size_t>(i)].as<double>();
    } catch (const YAML::Exception&) {
      return make_error(name + ": T_scanner_tracker: element " + std::to_string(i) + " is not a number");
    }
  }
  double scale = 1000.0;  // metres -> millimetres
  if (const YAML::Node u = root["translation_unit"]) {
    const std::string unit = u.as<std::string>("");
    if (unit == "mm") scale = 1.0;
    else if (unit != "m") return make_error(name + ": translation_unit: '" + unit + "': expected m or mm");
  }
  auto T = rigid_from_matrix(m, name + ": T_scanner_tracker");
  if (!T) return T.error();
  ScannerCalibration cal;
  cal.T_scanner_tracker_mm = *T;
  cal.T_scanner_tracker_mm.translation() *= scale;
  cal.file = file;
  return cal;
}

Eigen::Isometry3d motion_in_scanner_frame(const Eigen::Isometry3d& T_s_t, const Eigen::Isometry3d& M_t) {
  return T_s_t * M_t * T_s_t.inverse();
}

void to_scanner_frame(PublishedPose& pose, const ScannerCalibration& cal) {
  if (pose.frame == PoseFrame::scanner) return;
  Eigen::Isometry3d M = Eigen::Isometry3d::Identity();
  M.linear() = pose.q.normalized().toRotationMatrix();
  M.translation() = pose.t_mm;
  const Eigen::Isometry3d Ms = motion_in_scanner_frame(cal.T_scanner_tracker_mm, M);
  Eigen::Quaterniond q(Ms.rotation());
  if (q.w() < 0) q.coeffs() = -q.coeffs();  // same rotation; w >= 0 keeps receivers' plots smooth
  pose.q = q.normalized();
  pose.t_mm = Ms.translation();
  const Eigen::Matrix3d R2 = cal.T_scanner_tracker_mm.rotation().cwiseAbs2();
  Eigen::Vector3d rot(pose.covariance_diag[0], pose.covariance_diag[1], pose.covariance_diag[2]);
  Eigen::Vector3d tr(pose.covariance_diag[3], pose.covariance_diag[4], pose.covariance_diag[5]);
  rot = R2 * rot;
  tr = R2 * tr;
  for (int i = 0; i < 3; ++i) {
    pose.covariance_diag[static_cast<size_t>(i)] = static_cast<float>(rot[i]);
    pose.covariance_diag[static_cast<size_t>(3 + i)] = static_cast<float>(tr[i]);
  }
  pose.frame = PoseFrame::scanner;
}

}  // namespace headtrack
