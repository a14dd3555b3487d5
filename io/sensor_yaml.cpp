// EuRoC camera sensor.yaml reading and writing. yaml-cpp exceptions are caught here and turned
// into Errors that name the file, the line and the key.
#include <yaml-cpp/yaml.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "io/csv.hpp"
#include "io/dataset.hpp"

namespace headtrack {
namespace {

// Context for messages: "<file>:<line>: key '<key>': <what>".
struct YamlDoc {
  std::filesystem::path file;

  Error at(const YAML::Node& node, const std::string& key, const std::string& what) const {
    std::ostringstream os;
    os << file.string();
    const YAML::Mark mark = node.Mark();
    if (!mark.is_null()) os << ':' << mark.line + 1;  // yaml-cpp lines are 0-based
    os << ": key '" << key << "': " << what;
    return make_error(os.str());
  }
  Error missing(const std::string& key) const {
    return make_error(file.string() + ": missing key '" + key + "'");
  }
};

std::string scalar_text(const YAML::Node& node) {
  return node.IsScalar() ? "'" + node.Scalar() + "'" : "a non-scalar value";
}

Result<double> get_double(const YamlDoc& doc, const YAML::Node& node, const std::string& key) {
  double v = 0;
  try {
    if (!node.IsScalar()) return doc.at(node, key, "expected a number, found a non-scalar value");
    v = node.as<double>();
  } catch (const YAML::Exception&) {
    return doc.at(node, key, scalar_text(node) + " is not a number");
  }
  if (!std::isfinite(v)) return doc.at(node, key, scalar_text(node) + " is not finite");
  return v;
}

Result<int> get_int(const YamlDoc& doc, const YAML::Node& node, const std::string& key) {
  try {
    if (!node.IsScalar()) return doc.at(node, key, "expected an integer, found a non-scalar value");
    return node.as<int>();
  } catch (const YAML::Exception&) {
    return doc.at(node, key, scalar_text(node) + " is not an integer");
  }
}

Result<std::string> get_string(const YamlDoc& doc, const YAML::Node& node, const std::string& key) {
  if (!node.IsScalar()) return doc.at(node, key, "expected a string");
  return node.Scalar();
}

Result<std::vector<double>> get_doubles(const YamlDoc& doc, const YAML::Node& node,
                                        const std::string& key, size_t count) {
  if (!node.IsSequence()) return doc.at(node, key, "expected a list of numbers");
  if (node.size() != count) {
    return doc.at(
        node, key,
        "expected " + std::to_string(count) + " numbers, found " + std::to_string(node.size()));
  }
  std::vector<double> out;
  for (size_t i = 0; i < count; ++i) {
    auto v = get_double(doc, node[i], key + "[" + std::to_string(i) + "]");
    if (!v) return v.error();
    out.push_back(*v);
  }
  return out;
}

// OpenCV writes "%YAML:1.0", which is not valid YAML; turning it into a comment keeps the line
// numbers of every later error right.
std::string strip_opencv_directive(std::string text) {
  size_t pos = 0;
  if (text.compare(0, 3, "\xEF\xBB\xBF") == 0) pos = 3;
  if (text.compare(pos, 6, "%YAML:") == 0) text[pos] = '#';
  return text;
}

Result<Eigen::Isometry3d> parse_T_BS(const YamlDoc& doc, const YAML::Node& root) {
  const YAML::Node node = root["T_BS"];
  if (!node) return doc.missing("T_BS");
  if (!node.IsMap()) return doc.at(node, "T_BS", "expected a map with cols, rows and data");
  for (const char* dim : {"rows", "cols"}) {
    const std::string key = std::string("T_BS.") + dim;
    if (!node[dim]) return doc.missing(key);
    auto n = get_int(doc, node[dim], key);
    if (!n) return n.error();
    if (*n != 4) return doc.at(node[dim], key, "must be 4, found " + std::to_string(*n));
  }
  if (!node["data"]) return doc.missing("T_BS.data");
  auto data = get_doubles(doc, node["data"], "T_BS.data", 16);
  if (!data) return data.error();
  Eigen::Matrix4d M;
  for (int r = 0; r < 4; ++r) {
    for (int c = 0; c < 4; ++c) M(r, c) = (*data)[static_cast<size_t>(4 * r + c)];  // row-major
  }
  if ((M.row(3) - Eigen::RowVector4d(0, 0, 0, 1)).cwiseAbs().maxCoeff() > 1e-9) {
    return doc.at(node["data"], "T_BS.data", "last row must be 0 0 0 1");
  }
  const Eigen::Matrix3d R = M.topLeftCorner<3, 3>();
  const double ortho = (R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
  if (ortho > 1e-6 || R.determinant() < 0) {
    char buf[96];
    std::snprintf(buf, sizeof buf, "rotation is not orthonormal (max |R^T R - I| = %.3g, det %.6g)",
                  ortho, R.determinant());
    return doc.at(node["data"], "T_BS.data", buf);
  }
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = R;  // kept as written so that values compare equal to the file's
  T.translation() = M.topRightCorner<3, 1>();
  return T;
}

Result<CameraModel> parse_sensor(const YamlDoc& doc, const YAML::Node& root,
                                 const std::string& name) {
  if (!root.IsMap()) return make_error(doc.file.string() + ": expected a YAML map at top level");
  CameraModel cam;
  cam.name = name;

  if (const YAML::Node type = root["sensor_type"]) {
    auto s = get_string(doc, type, "sensor_type");
    if (!s) return s.error();
    if (*s != "camera") return doc.at(type, "sensor_type", "'" + *s + "' is not 'camera'");
  }

  auto T = parse_T_BS(doc, root);
  if (!T) return T.error();
  cam.T_rig_cam = *T;

  if (const YAML::Node rate = root["rate_hz"]) {  // optional: 0 means unknown
    auto r = get_double(doc, rate, "rate_hz");
    if (!r) return r.error();
    if (*r < 0) return doc.at(rate, "rate_hz", "must not be negative");
    cam.rate_hz = *r;
  }

  const YAML::Node res = root["resolution"];
  if (!res) return doc.missing("resolution");
  if (!res.IsSequence() || res.size() != 2) {
    return doc.at(res, "resolution", "expected [width, height]");
  }
  auto w = get_int(doc, res[0], "resolution[0]");
  if (!w) return w.error();
  auto h = get_int(doc, res[1], "resolution[1]");
  if (!h) return h.error();
  if (*w <= 0 || *h <= 0) {
    return doc.at(
        res, "resolution",
        "must be positive, found [" + std::to_string(*w) + ", " + std::to_string(*h) + "]");
  }
  cam.width = *w;
  cam.height = *h;

  const YAML::Node model = root["camera_model"];
  if (!model) return doc.missing("camera_model");
  auto model_name = get_string(doc, model, "camera_model");
  if (!model_name) return model_name.error();
  if (*model_name != "pinhole") {
    return doc.at(model, "camera_model", "unsupported '" + *model_name + "' (only 'pinhole')");
  }

  const YAML::Node intr = root["intrinsics"];
  if (!intr) return doc.missing("intrinsics");
  auto k = get_doubles(doc, intr, "intrinsics", 4);
  if (!k) return k.error();
  cam.fu = (*k)[0];
  cam.fv = (*k)[1];
  cam.cu = (*k)[2];
  cam.cv = (*k)[3];
  if (cam.fu <= 0 || cam.fv <= 0) {
    return doc.at(intr, "intrinsics", "focal lengths fu, fv must be positive");
  }

  const YAML::Node dmodel = root["distortion_model"];
  if (!dmodel) return doc.missing("distortion_model");
  auto dname = get_string(doc, dmodel, "distortion_model");
  if (!dname) return dname.error();
  if (*dname != "radial-tangential" && *dname != "radtan") {
    return doc.at(dmodel, "distortion_model",
                  "unsupported '" + *dname + "' (only 'radial-tangential', alias 'radtan')");
  }
  const YAML::Node dist = root["distortion_coefficients"];
  if (!dist) return doc.missing("distortion_coefficients");
  auto d = get_doubles(doc, dist, "distortion_coefficients", 4);
  if (!d) return d.error();
  for (size_t i = 0; i < 4; ++i) cam.distortion[i] = (*d)[i];
  return cam;
}

}  // namespace

Result<CameraModel> load_sensor_yaml(const std::filesystem::path& file, const std::string& name) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(file, ec)) {
    return make_error(file.string() + ": file not found");
  }
  std::ifstream in(file, std::ios::binary);
  if (!in) return make_error(file.string() + ": cannot open for reading");
  std::ostringstream text;
  text << in.rdbuf();
  const YamlDoc doc{file};
  try {
    const YAML::Node root = YAML::Load(strip_opencv_directive(text.str()));
    return parse_sensor(doc, root, name);
  } catch (const YAML::Exception& e) {
    // e.what() already carries "yaml-cpp: error at line L, column C: ..." (1-based there).
    std::string where;
    if (!e.mark.is_null()) where = ":" + std::to_string(e.mark.line + 1);
    return make_error(file.string() + where + ": YAML error: " + e.msg);
  } catch (const std::exception& e) {
    return make_error(file.string() + ": " + e.what());
  }
}

Result<void> save_sensor_yaml(const std::filesystem::path& file, const CameraModel& cam,
                              const std::string& comment) {
  // Refuse what load_sensor_yaml would reject, so that every written dataset loads back.
  const std::string who = file.string() + ": camera '" + cam.name + "': ";
  if (cam.width <= 0 || cam.height <= 0) return make_error(who + "resolution must be positive");
  if (!(cam.fu > 0) || !(cam.fv > 0) || !std::isfinite(cam.fu) || !std::isfinite(cam.fv) ||
      !std::isfinite(cam.cu) || !std::isfinite(cam.cv)) {
    return make_error(who + "intrinsics must be finite with positive focal lengths");
  }
  for (double k : cam.distortion) {
    if (!std::isfinite(k)) return make_error(who + "distortion coefficients must be finite");
  }
  if (!cam.T_rig_cam.matrix().allFinite()) return make_error(who + "T_rig_cam must be finite");
  if (!std::isfinite(cam.rate_hz) || cam.rate_hz < 0) {
    return make_error(who + "rate_hz must be finite and not negative");
  }

  std::ostringstream os;
  os << "# Camera sensor description, EuRoC sensor.yaml layout (docs/datasets.md).\n";
  os << "# Written by headtrack; T_BS maps camera to rig: p_rig = T_BS * p_cam, metres.\n";
  os << "sensor_type: camera\n";
  YAML::Emitter quoted;
  quoted << YAML::DoubleQuoted << (comment.empty() ? cam.name : comment);
  os << "comment: " << quoted.c_str() << "\n\n";
  os << "T_BS:\n  cols: 4\n  rows: 4\n  data: [";
  const Eigen::Matrix4d M = cam.T_rig_cam.matrix();
  for (int r = 0; r < 4; ++r) {
    for (int c = 0; c < 4; ++c) {
      os << csv::format_double(M(r, c))
         << (r == 3 && c == 3 ? "]\n" : (c == 3 ? ",\n         " : ", "));
    }
  }
  os << "\nrate_hz: " << csv::format_double(cam.rate_hz) << "\n";
  os << "resolution: [" << cam.width << ", " << cam.height << "]\n";
  os << "camera_model: pinhole\n";
  os << "intrinsics: [" << csv::format_double(cam.fu) << ", " << csv::format_double(cam.fv) << ", "
     << csv::format_double(cam.cu) << ", " << csv::format_double(cam.cv)
     << "]  # fu, fv, cu, cv [px]\n";
  os << "distortion_model: radial-tangential\n";
  os << "distortion_coefficients: [" << csv::format_double(cam.distortion[0]) << ", "
     << csv::format_double(cam.distortion[1]) << ", " << csv::format_double(cam.distortion[2])
     << ", " << csv::format_double(cam.distortion[3]) << "]  # k1, k2, p1, p2\n";

  std::ofstream out(file, std::ios::binary | std::ios::trunc);
  if (!out) return make_error(file.string() + ": cannot open for writing");
  out << os.str();
  out.close();
  if (!out) return make_error(file.string() + ": write error");
  return {};
}

}  // namespace headtrack
