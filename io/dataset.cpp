// ASL/EuRoC dataset reader and writer (docs/datasets.md); sensor.yaml lives in sensor_yaml.cpp
// and image decoding in image.cpp.
#include "io/dataset.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <set>
#include <sstream>
#include <system_error>

#include "io/csv.hpp"
#include "io/png_check.hpp"
#include "pipeline/core/rigid.hpp"

namespace headtrack {
namespace fs = std::filesystem;

namespace {

Result<void> write_text_file(const fs::path& file, const std::string& text) {
  std::ofstream out(file, std::ios::binary | std::ios::trunc);
  if (!out) return make_error(file.string() + ": cannot open for writing");
  out << text;
  out.close();
  if (!out) return make_error(file.string() + ": write error");
  return {};
}

bool is_file(const fs::path& p) {
  std::error_code ec;
  return fs::is_regular_file(p, ec);
}

bool is_dir(const fs::path& p) {
  std::error_code ec;
  return fs::is_directory(p, ec);
}

Error column_count_error(const csv::Table& t, const csv::Row& row, const std::string& expected) {
  std::ostringstream os;
  os << t.file.string() << ':' << row.line << ": expected " << expected << " columns, found "
     << row.fields.size();
  return make_error(os.str());
}

// Pose rows "t, px, py, pz, qw, qx, qy, qz, [ignored...]" shared by the head and EuRoC formats.
Result<std::vector<PoseSample>> load_pose_rows(const fs::path& file, bool invert) {
  auto table = csv::read(file);
  if (!table) return table.error();
  static const char* kNames[8] = {"timestamp [ns]", "p_x [m]", "p_y [m]", "p_z [m]",
                                  "q_w []",         "q_x []",  "q_y []",  "q_z []"};
  std::vector<std::string> names;
  for (size_t i = 0; i < 8; ++i) names.push_back(csv::column_name(*table, i, kNames[i]));
  if (table->rows.empty()) return make_error(file.string() + ": no pose rows");

  std::vector<PoseSample> out;
  out.reserve(table->rows.size());
  for (const csv::Row& row : table->rows) {
    if (row.fields.size() < 8) return column_count_error(*table, row, "at least 8");
    auto t = csv::get_int64(file, row, 0, names[0]);
    if (!t) return t.error();
    if (!out.empty() && *t <= out.back().t_ns) {
      return csv::field_error(file, row.line, names[0],
                              std::to_string(*t) + " is not after the previous row's " +
                                  std::to_string(out.back().t_ns) + " (timestamps must increase)");
    }
    double v[7];
    for (size_t i = 0; i < 7; ++i) {
      auto d = csv::get_double(file, row, i + 1, names[i + 1]);
      if (!d) return d.error();
      v[i] = *d;
    }
    const Eigen::Quaterniond q(v[3], v[4], v[5], v[6]);
    if (!(q.norm() > 1e-6)) {
      return csv::field_error(file, row.line, names[4] + ".." + names[7],
                              "quaternion has zero norm");
    }
    PoseSample s;
    s.t_ns = *t;
    s.T_rig_head = make_isometry(q, Eigen::Vector3d(v[0], v[1], v[2]));  // normalises q
    if (invert) s.T_rig_head = s.T_rig_head.inverse();
    out.push_back(s);
  }
  return out;
}

Result<Eigen::Vector3d> parse_point(const csv::Table& t, const csv::Row& row, size_t first,
                                    const std::vector<std::string>& names) {
  Eigen::Vector3d p;
  for (size_t i = 0; i < 3; ++i) {
    auto d = csv::get_double(t.file, row, first + i, names[first + i]);
    if (!d) return d.error();
    p[static_cast<Eigen::Index>(i)] = *d;
  }
  return p;
}

// One camera folder: sensor.yaml and data.csv; rows whose PNG is absent are counted, not errors.
Result<CameraStream> load_camera(const fs::path& dir, const std::string& name,
                                 const DatasetOptions& options,
                                 std::vector<std::string>& warnings) {
  CameraStream cam;
  cam.dir = dir;
  auto model = load_sensor_yaml(dir / "sensor.yaml", name);
  if (!model) return model.error();
  cam.model = *model;

  const fs::path csv_file = dir / "data.csv";
  auto table = csv::read(csv_file);
  if (!table) return table.error();
  if (table->rows.empty()) return make_error(csv_file.string() + ": no image rows (empty)");
  const std::string t_name = csv::column_name(*table, 0, "timestamp [ns]");
  const std::string f_name = csv::column_name(*table, 1, "filename");

  int64_t previous = 0;
  const csv::Row* first_missing = nullptr;
  for (const csv::Row& row : table->rows) {
    if (row.fields.size() != 2) return column_count_error(*table, row, "2");
    auto t = csv::get_int64(csv_file, row, 0, t_name);
    if (!t) return t.error();
    if (&row != &table->rows.front() && *t <= previous) {
      return csv::field_error(csv_file, row.line, t_name,
                              std::to_string(*t) + " is not after the previous row's " +
                                  std::to_string(previous) + " (timestamps must increase)");
    }
    previous = *t;
    if (row.fields[1].empty()) return csv::field_error(csv_file, row.line, f_name, "empty");
    std::error_code ec;
    const fs::path image = fs::absolute(dir / "data" / row.fields[1], ec);
    if (!is_file(image)) {
      if (!first_missing) first_missing = &row;
      ++cam.skipped_missing;
      continue;
    }
    if (options.check_images) {
      if (auto r = check_png_file(image, cam.model.width, cam.model.height); !r) {
        return make_error(r.error().message + " (listed at " + csv_file.string() + ":" +
                          std::to_string(row.line) + ")");
      }
    }
    cam.images.push_back(ImageRecord{*t, image, row.line});
  }
  if (cam.images.empty()) {
    return make_error(csv_file.string() + ": none of the " + std::to_string(table->rows.size()) +
                      " listed images exists in " + (dir / "data").string());
  }
  if (cam.skipped_missing > 0) {
    warnings.push_back(csv_file.string() + ": skipped " + std::to_string(cam.skipped_missing) +
                       " of " + std::to_string(table->rows.size()) +
                       " rows whose image is missing from data/ (first at line " +
                       std::to_string(first_missing->line) + ": " + first_missing->fields[1] + ")");
  }
  return cam;
}

// Indices N of the "camN" folders in root.
Result<std::vector<int>> camera_folders(const fs::path& root) {
  std::vector<int> ids;
  std::error_code ec;
  for (fs::directory_iterator it(root, ec), end; !ec && it != end; it.increment(ec)) {
    const std::string n = it->path().filename().string();
    if (n.size() < 4 || n.compare(0, 3, "cam") != 0) continue;
    int64_t id = 0;
    if (!csv::parse_int64(std::string_view(n).substr(3), id) || id < 0 || id > 999) continue;
    if (is_dir(it->path())) ids.push_back(static_cast<int>(id));
  }
  if (ec) return make_error(root.string() + ": cannot list folder: " + ec.message());
  std::sort(ids.begin(), ids.end());
  return ids;
}

}  // namespace

Rig Dataset::rig() const {
  Rig rig;
  for (const CameraStream& c : cams) rig.cameras.push_back(c.model);
  return rig;
}

int64_t default_sync_tolerance_ns(const std::vector<CameraStream>& cams) {
  int64_t shortest = 0;
  for (const CameraStream& c : cams) {
    if (c.images.size() < 2) continue;
    std::vector<int64_t> d;
    for (size_t i = 1; i < c.images.size(); ++i)
      d.push_back(c.images[i].t_ns - c.images[i - 1].t_ns);
    // The median spacing is the frame period even with jitter and dropped frames.
    std::nth_element(d.begin(), d.begin() + static_cast<std::ptrdiff_t>(d.size() / 2), d.end());
    const int64_t period = d[d.size() / 2];
    if (shortest == 0 || period < shortest) shortest = period;
  }
  return shortest > 0 ? shortest / 2 : 1'000'000;
}

std::vector<FrameSet> group_frame_sets(const std::vector<CameraStream>& cams,
                                       int64_t tolerance_ns) {
  std::vector<FrameSet> sets;
  std::vector<size_t> next(cams.size(), 0);
  while (true) {
    bool any = false;
    int64_t anchor = 0;
    for (size_t c = 0; c < cams.size(); ++c) {
      if (next[c] >= cams[c].images.size()) continue;
      const int64_t t = cams[c].images[next[c]].t_ns;
      if (!any || t < anchor) anchor = t;
      any = true;
    }
    if (!any) break;
    FrameSet set;
    set.t_ns = anchor;
    set.image.assign(cams.size(), -1);
    for (size_t c = 0; c < cams.size(); ++c) {
      if (next[c] < cams[c].images.size() &&
          cams[c].images[next[c]].t_ns - anchor <= tolerance_ns) {
        set.image[c] = static_cast<int>(next[c]++);
      }
    }
    sets.push_back(std::move(set));
  }
  return sets;
}

Result<Dataset> load_dataset(const fs::path& dir, const DatasetOptions& options) {
  if (!is_dir(dir)) return make_error(dir.string() + ": dataset folder not found");
  if (options.sync_tolerance_ns && *options.sync_tolerance_ns < 0) {
    return make_error("load_dataset: sync_tolerance_ns must not be negative");
  }
  Dataset ds;
  ds.root = dir;
  auto ids = camera_folders(dir);
  if (!ids) return ids.error();
  if (ids->empty() && is_dir(dir / "mav0")) {
    ds.root = dir / "mav0";
    ids = camera_folders(ds.root);
    if (!ids) return ids.error();
  }
  if (ids->empty()) {
    return make_error(dir.string() + ": no camera folder cam0/ (nor in mav0/)");
  }
  for (size_t i = 0; i < ids->size(); ++i) {
    if ((*ids)[i] != static_cast<int>(i)) {
      return make_error((ds.root / ("cam" + std::to_string(i))).string() +
                        ": camera folder missing (cameras must be cam0, cam1, ... consecutive; "
                        "found cam" +
                        std::to_string((*ids)[i]) + ")");
    }
  }
  for (size_t i = 0; i < ids->size(); ++i) {
    const std::string name = "cam" + std::to_string(i);
    auto cam = load_camera(ds.root / name, name, options, ds.warnings);
    if (!cam) return cam.error();
    ds.cams.push_back(std::move(*cam));
  }

  ds.sync_tolerance_ns = options.sync_tolerance_ns.value_or(default_sync_tolerance_ns(ds.cams));
  ds.frame_sets = group_frame_sets(ds.cams, ds.sync_tolerance_ns);
  const auto incomplete = std::count_if(ds.frame_sets.begin(), ds.frame_sets.end(), [](auto& s) {
    return std::find(s.image.begin(), s.image.end(), -1) != s.image.end();
  });
  if (incomplete > 0) {
    ds.warnings.push_back(ds.root.string() + ": " + std::to_string(incomplete) + " of " +
                          std::to_string(ds.frame_sets.size()) +
                          " frame sets lack an image from some camera (tolerance " +
                          std::to_string(ds.sync_tolerance_ns) + " ns)");
  }

  const fs::path head_gt = ds.root / "head_groundtruth" / "data.csv";
  const fs::path body_gt = ds.root / "state_groundtruth_estimate0" / "data.csv";
  if (is_file(head_gt)) {
    auto gt = load_pose_groundtruth_csv(head_gt);
    if (!gt) return gt.error();
    ds.groundtruth = std::move(*gt);
    ds.groundtruth_source = head_gt.string();
  } else if (is_file(body_gt)) {
    auto gt = load_euroc_body_groundtruth_csv(body_gt);
    if (!gt) return gt.error();
    ds.groundtruth = std::move(*gt);
    ds.groundtruth_source = body_gt.string();
  }

  const fs::path brain = ds.root / "head_model" / "brain_points.csv";
  if (is_file(brain)) {
    auto pts = load_points_csv(brain);
    if (!pts) return pts.error();
    ds.brain_points_head = std::move(*pts);
  }
  const fs::path face = ds.root / "head_model" / "face_landmarks.csv";
  if (is_file(face)) {
    auto pts = load_named_points_csv(face);
    if (!pts) return pts.error();
    ds.face_landmarks_head = std::move(*pts);
  }
  return ds;
}

Result<std::vector<PoseSample>> load_pose_groundtruth_csv(const fs::path& file) {
  return load_pose_rows(file, false);
}

Result<std::vector<PoseSample>> load_euroc_body_groundtruth_csv(const fs::path& file) {
  return load_pose_rows(file, true);
}

Result<std::vector<PoseSample>> load_tum_body_groundtruth_txt(const fs::path& file) {
  std::ifstream in(file);
  if (!in) return make_error(file.string() + ": cannot open");
  std::vector<PoseSample> out;
  std::string line;
  for (int line_no = 1; std::getline(in, line); ++line_no) {
    const auto first = line.find_first_not_of(" \t\r");
    if (first == std::string::npos || line[first] == '#') continue;
    const std::string where = file.string() + ":" + std::to_string(line_no) + ": ";
    std::istringstream fields(line);
    double v[8];
    for (double& x : v) {
      if (!(fields >> x) || !std::isfinite(x))
        return make_error(where + "expected 8 numbers 'timestamp tx ty tz qx qy qz qw' (seconds, metres)");
    }
    std::string extra;
    if (fields >> extra) return make_error(where + "more than 8 fields ('" + extra + "')");
    // Seconds to integer nanoseconds: a double holds these to ~0.2 us, far below a frame.
    const int64_t t_ns = std::llround(v[0] * 1e9);
    if (!out.empty() && t_ns <= out.back().t_ns)
      return make_error(where + "timestamp " + std::to_string(v[0]) + " s is not after the previous row's");
    const Eigen::Quaterniond q(v[7], v[4], v[5], v[6]);  // qw is last in this layout
    if (!(q.norm() > 1e-6)) return make_error(where + "quaternion has zero norm");
    PoseSample s;
    s.t_ns = t_ns;
    s.T_rig_head = make_isometry(q, Eigen::Vector3d(v[1], v[2], v[3])).inverse();
    out.push_back(s);
  }
  if (out.empty()) return make_error(file.string() + ": no pose rows");
  return out;
}

Result<void> save_pose_groundtruth_csv(const fs::path& file, const std::vector<PoseSample>& poses) {
  std::string text = "#timestamp [ns],p_x [m],p_y [m],p_z [m],q_w [],q_x [],q_y [],q_z []\n";
  for (size_t i = 0; i < poses.size(); ++i) {
    const PoseSample& s = poses[i];
    if (i > 0 && s.t_ns <= poses[i - 1].t_ns) {
      return make_error(file.string() + ": pose " + std::to_string(i) + " timestamp " +
                        std::to_string(s.t_ns) + " is not after the previous one");
    }
    if (!s.T_rig_head.matrix().allFinite()) {
      return make_error(file.string() + ": pose " + std::to_string(i) + " is not finite");
    }
    Eigen::Quaterniond q(s.T_rig_head.linear());
    if (q.w() < 0) q.coeffs() = -q.coeffs();  // one canonical sign, w >= 0
    const Eigen::Vector3d p = s.T_rig_head.translation();
    text += std::to_string(s.t_ns) + "," + csv::format_double(p.x()) + "," +
            csv::format_double(p.y()) + "," + csv::format_double(p.z()) + "," +
            csv::format_double(q.w()) + "," + csv::format_double(q.x()) + "," +
            csv::format_double(q.y()) + "," + csv::format_double(q.z()) + "\n";
  }
  return write_text_file(file, text);
}

Result<std::vector<Eigen::Vector3d>> load_points_csv(const fs::path& file) {
  auto table = csv::read(file);
  if (!table) return table.error();
  if (table->rows.empty()) return make_error(file.string() + ": no point rows");
  std::vector<std::string> names;
  for (size_t i = 0; i < 3; ++i) {
    names.push_back(
        csv::column_name(*table, i, std::string(1, static_cast<char>('x' + i)) + " [m]"));
  }
  std::vector<Eigen::Vector3d> out;
  for (const csv::Row& row : table->rows) {
    if (row.fields.size() != 3) return column_count_error(*table, row, "3");
    auto p = parse_point(*table, row, 0, names);
    if (!p) return p.error();
    out.push_back(*p);
  }
  return out;
}

Result<void> save_points_csv(const fs::path& file, const std::vector<Eigen::Vector3d>& points) {
  std::string text = "#x [m],y [m],z [m]\n";
  for (const Eigen::Vector3d& p : points) {
    if (!p.allFinite()) return make_error(file.string() + ": point is not finite");
    text += csv::format_double(p.x()) + "," + csv::format_double(p.y()) + "," +
            csv::format_double(p.z()) + "\n";
  }
  return write_text_file(file, text);
}

Result<std::vector<NamedPoint>> load_named_points_csv(const fs::path& file) {
  auto table = csv::read(file);
  if (!table) return table.error();
  if (table->rows.empty()) return make_error(file.string() + ": no point rows");
  const std::vector<std::string> names = {
      csv::column_name(*table, 0, "name"), csv::column_name(*table, 1, "x [m]"),
      csv::column_name(*table, 2, "y [m]"), csv::column_name(*table, 3, "z [m]")};
  std::vector<NamedPoint> out;
  std::set<std::string> seen;
  for (const csv::Row& row : table->rows) {
    if (row.fields.size() != 4) return column_count_error(*table, row, "4");
    const std::string& name = row.fields[0];
    if (name.empty()) return csv::field_error(file, row.line, names[0], "empty");
    if (!seen.insert(name).second) {
      return csv::field_error(file, row.line, names[0], "duplicate name '" + name + "'");
    }
    auto p = parse_point(*table, row, 1, names);
    if (!p) return p.error();
    out.push_back(NamedPoint{name, *p});
  }
  return out;
}

Result<void> save_named_points_csv(const fs::path& file, const std::vector<NamedPoint>& points) {
  std::string text = "#name,x [m],y [m],z [m]\n";
  for (const NamedPoint& p : points) {
    if (p.name.empty() || p.name.find_first_of(",\n\r#") != std::string::npos ||
        p.name != std::string(csv::split(p.name).front())) {
      return make_error(file.string() + ": point name '" + p.name +
                        "' is empty or has a comma, newline, '#' or surrounding spaces");
    }
    if (!p.p_head.allFinite())
      return make_error(file.string() + ": point '" + p.name + "' is not finite");
    text += p.name + "," + csv::format_double(p.p_head.x()) + "," +
            csv::format_double(p.p_head.y()) + "," + csv::format_double(p.p_head.z()) + "\n";
  }
  return write_text_file(file, text);
}

// ---------------------------------------------------------------------------------------------
// DatasetWriter

Result<DatasetWriter> DatasetWriter::create(const fs::path& dir, const Rig& rig) {
  if (rig.cameras.empty()) return make_error(dir.string() + ": rig has no cameras");
  std::error_code ec;
  if (fs::exists(dir, ec)) {
    if (!is_dir(dir)) return make_error(dir.string() + ": exists and is not a folder");
    // Refusing a used folder keeps stale images or ground truth out of the new dataset.
    if (!fs::is_empty(dir, ec) || ec) {
      return make_error(dir.string() + ": folder is not empty (remove it first)");
    }
  }
  DatasetWriter w;
  w.dir_ = dir;
  w.rig_ = rig;
  w.mutex_ = std::make_unique<std::mutex>();
  w.stamps_.resize(rig.cameras.size());
  for (size_t i = 0; i < rig.cameras.size(); ++i) {
    CameraModel& cam = w.rig_.cameras[i];
    cam.name = "cam" + std::to_string(i);
    const fs::path cam_dir = dir / cam.name;
    fs::create_directories(cam_dir / "data", ec);
    if (ec) return make_error((cam_dir / "data").string() + ": cannot create: " + ec.message());
    if (auto r = save_sensor_yaml(cam_dir / "sensor.yaml", cam, "headtrack " + cam.name); !r) {
      return r.error();
    }
  }
  return w;
}

Result<void> DatasetWriter::add_image(int cam, int64_t t_ns, const cv::Mat& image,
                                      int png_compression) {
  if (cam < 0 || static_cast<size_t>(cam) >= rig_.cameras.size()) {
    return make_error(dir_.string() + ": add_image: no camera " + std::to_string(cam));
  }
  const CameraModel& model = rig_.cameras[static_cast<size_t>(cam)];
  const fs::path file = dir_ / model.name / "data" / (std::to_string(t_ns) + ".png");
  if (image.empty() || image.depth() != CV_8U || (image.channels() != 1 && image.channels() != 3)) {
    return make_error(file.string() + ": image must be non-empty 8-bit gray or BGR");
  }
  if (image.cols != model.width || image.rows != model.height) {
    return make_error(file.string() + ": image is " + std::to_string(image.cols) + "x" +
                      std::to_string(image.rows) + ", camera resolution is " +
                      std::to_string(model.width) + "x" + std::to_string(model.height));
  }
  if (png_compression < 0 || png_compression > 9) {
    return make_error(file.string() + ": PNG compression must be 0..9");
  }
  bool written = false;
  try {
    // Naming a compression level makes OpenCV drop its fast RLE strategy; ask for it back at low
    // levels (2-3x faster to write, files about as small for camera images).
    std::vector<int> params{cv::IMWRITE_PNG_COMPRESSION, png_compression};
    if (png_compression <= 3) params.insert(params.end(), {cv::IMWRITE_PNG_STRATEGY, cv::IMWRITE_PNG_STRATEGY_RLE});
    written = cv::imwrite(file.string(), image, params);
  } catch (const cv::Exception& e) {
    return make_error(file.string() + ": cannot write PNG: " + e.what());
  }
  if (!written) return make_error(file.string() + ": cannot write PNG");
  const std::lock_guard lock(*mutex_);
  stamps_[static_cast<size_t>(cam)].push_back(t_ns);
  return {};
}

Result<void> DatasetWriter::add_groundtruth(const PoseSample& sample) {
  if (!sample.T_rig_head.matrix().allFinite()) {
    return make_error(dir_.string() + ": ground-truth pose at " + std::to_string(sample.t_ns) +
                      " ns is not finite");
  }
  const std::lock_guard lock(*mutex_);
  groundtruth_.push_back(sample);
  return {};
}

void DatasetWriter::set_brain_points(std::vector<Eigen::Vector3d> points_head) {
  const std::lock_guard lock(*mutex_);
  brain_points_ = std::move(points_head);
}

void DatasetWriter::set_face_landmarks(std::vector<NamedPoint> landmarks_head) {
  const std::lock_guard lock(*mutex_);
  face_landmarks_ = std::move(landmarks_head);
}

Result<void> DatasetWriter::finish() {
  const std::lock_guard lock(*mutex_);
  for (size_t c = 0; c < rig_.cameras.size(); ++c) {
    const fs::path csv_file = dir_ / rig_.cameras[c].name / "data.csv";
    auto& stamps = stamps_[c];
    if (stamps.empty()) return make_error(csv_file.string() + ": no images were added");
    std::sort(stamps.begin(), stamps.end());
    const auto dup = std::adjacent_find(stamps.begin(), stamps.end());
    if (dup != stamps.end()) {
      return make_error(csv_file.string() + ": image timestamp " + std::to_string(*dup) +
                        " was added twice");
    }
    std::string text = "#timestamp [ns],filename\n";
    for (int64_t t : stamps) text += std::to_string(t) + "," + std::to_string(t) + ".png\n";
    if (auto r = write_text_file(csv_file, text); !r) return r;
  }
  std::error_code ec;
  if (!groundtruth_.empty()) {
    std::stable_sort(groundtruth_.begin(), groundtruth_.end(),
                     [](const PoseSample& a, const PoseSample& b) { return a.t_ns < b.t_ns; });
    const fs::path gt_dir = dir_ / "head_groundtruth";
    fs::create_directories(gt_dir, ec);
    if (ec) return make_error(gt_dir.string() + ": cannot create: " + ec.message());
    if (auto r = save_pose_groundtruth_csv(gt_dir / "data.csv", groundtruth_); !r) return r;
  }
  if (!brain_points_.empty() || !face_landmarks_.empty()) {
    const fs::path model_dir = dir_ / "head_model";
    fs::create_directories(model_dir, ec);
    if (ec) return make_error(model_dir.string() + ": cannot create: " + ec.message());
    if (!brain_points_.empty()) {
      if (auto r = save_points_csv(model_dir / "brain_points.csv", brain_points_); !r) return r;
    }
    if (!face_landmarks_.empty()) {
      if (auto r = save_named_points_csv(model_dir / "face_landmarks.csv", face_landmarks_); !r) {
        return r;
      }
    }
  }
  return {};
}

}  // namespace headtrack
