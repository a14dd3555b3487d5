// Pose CSV reading and writing (docs/pose-csv.md). Columns are found by header name, so readers
// keep working when later versions append columns.
#include "io/pose_csv.hpp"

#include <cmath>
#include <cstdio>
#include <map>

#include "io/csv.hpp"
#include "pipeline/core/pose_flags.hpp"
#include "pipeline/core/rigid.hpp"

namespace headtrack {
namespace {

enum Col { kFrame, kTime, kStatus, kQw, kQx, kQy, kQz, kTx, kTy, kTz, kLandmarks, kInliers, kRms };
constexpr const char* kColNames[] = {"frame",     "timestamp_ns", "status", "qw",    "qx",
                                     "qy",        "qz",           "tx_mm",  "ty_mm", "tz_mm",
                                     "landmarks", "inliers",      "rms_px"};
constexpr size_t kNumCols = sizeof(kColNames) / sizeof(kColNames[0]);
// Optional: files written before it was added have no flags column.
constexpr const char* kFlagsColName = "flags";

bool parse_status(const std::string& s, PoseStatus& out) {
  for (PoseStatus st : {PoseStatus::ok, PoseStatus::suspect, PoseStatus::lost}) {
    if (s == to_string(st)) {
      out = st;
      return true;
    }
  }
  return false;
}

Result<int> get_count(const std::filesystem::path& file, const csv::Row& row, size_t index,
                      const char* field) {
  auto v = csv::get_int64(file, row, index, field);
  if (!v) return v.error();
  if (*v < 0 || *v > 1'000'000'000) {
    return csv::field_error(file, row.line, field, std::to_string(*v) + " is out of range");
  }
  return static_cast<int>(*v);
}

}  // namespace

const char* to_string(PoseStatus s) {
  switch (s) {
    case PoseStatus::ok:
      return "ok";
    case PoseStatus::suspect:
      return "suspect";
    case PoseStatus::lost:
      return "lost";
  }
  return "lost";
}

Eigen::Isometry3d PoseRecord::motion_m() const { return make_isometry(q, t_mm * 1e-3); }

Result<std::vector<PoseRecord>> load_pose_csv(const std::filesystem::path& file) {
  auto table = csv::read(file);
  if (!table) return table.error();
  if (table->rows.empty()) return make_error(file.string() + ": missing header line");
  const csv::Row& header = table->rows.front();
  std::map<std::string, size_t> by_name;
  for (size_t i = 0; i < header.fields.size(); ++i) by_name.emplace(header.fields[i], i);
  size_t col[kNumCols];
  for (size_t c = 0; c < kNumCols; ++c) {
    const auto it = by_name.find(kColNames[c]);
    if (it == by_name.end()) {
      return csv::field_error(file, header.line, kColNames[c], "column missing from the header");
    }
    col[c] = it->second;
  }
  const auto flags_it = by_name.find(kFlagsColName);
  const bool has_flags = flags_it != by_name.end();

  std::vector<PoseRecord> out;
  for (size_t i = 1; i < table->rows.size(); ++i) {
    const csv::Row& row = table->rows[i];
    if (row.fields.size() != header.fields.size()) {
      return make_error(file.string() + ":" + std::to_string(row.line) + ": expected " +
                        std::to_string(header.fields.size()) + " columns (as the header), found " +
                        std::to_string(row.fields.size()));
    }
    PoseRecord r;
    auto frame = csv::get_int64(file, row, col[kFrame], kColNames[kFrame]);
    if (!frame) return frame.error();
    r.frame = *frame;
    auto t = csv::get_int64(file, row, col[kTime], kColNames[kTime]);
    if (!t) return t.error();
    r.t_ns = *t;
    if (!out.empty() && r.frame <= out.back().frame) {
      return csv::field_error(file, row.line, kColNames[kFrame],
                              std::to_string(r.frame) + " is not after the previous row's " +
                                  std::to_string(out.back().frame));
    }
    if (!out.empty() && r.t_ns <= out.back().t_ns) {
      return csv::field_error(file, row.line, kColNames[kTime],
                              std::to_string(r.t_ns) + " is not after the previous row's " +
                                  std::to_string(out.back().t_ns));
    }
    const std::string& status = row.fields[col[kStatus]];
    if (!parse_status(status, r.status)) {
      return csv::field_error(file, row.line, kColNames[kStatus],
                              "'" + status + "' is not ok, suspect or lost");
    }
    double v[7];
    for (size_t k = 0; k < 7; ++k) {
      auto d = csv::get_double(file, row, col[kQw + k], kColNames[kQw + k]);
      if (!d) return d.error();
      v[k] = *d;
    }
    const Eigen::Quaterniond q(v[0], v[1], v[2], v[3]);
    // Unit norm is part of the format; a far-off norm means mixed-up columns, not rounding.
    if (std::abs(q.norm() - 1.0) > 1e-4) {
      return csv::field_error(file, row.line, "qw..qz",
                              "quaternion norm " + std::to_string(q.norm()) + " is not 1");
    }
    r.q = q.normalized();
    r.t_mm = Eigen::Vector3d(v[4], v[5], v[6]);
    auto lm = get_count(file, row, col[kLandmarks], kColNames[kLandmarks]);
    if (!lm) return lm.error();
    r.landmarks = *lm;
    auto in = get_count(file, row, col[kInliers], kColNames[kInliers]);
    if (!in) return in.error();
    r.inliers = *in;
    auto rms = csv::get_double(file, row, col[kRms], kColNames[kRms]);
    if (!rms) return rms.error();
    if (*rms < 0) return csv::field_error(file, row.line, kColNames[kRms], "negative");
    r.rms_px = *rms;
    if (has_flags) r.flags = parse_flags(row.fields[flags_it->second]);
    out.push_back(r);
  }
  return out;
}

std::string format_pose_row(const PoseRecord& r) {
  // 12 decimals keep the quaternion within 1e-12; 6 decimals of a millimetre are a nanometre.
  char buf[320];
  std::snprintf(buf, sizeof buf, "%lld,%lld,%s,%.12f,%.12f,%.12f,%.12f,%.6f,%.6f,%.6f,%d,%d,%.4f,",
                static_cast<long long>(r.frame), static_cast<long long>(r.t_ns),
                to_string(r.status), r.q.w(), r.q.x(), r.q.y(), r.q.z(), r.t_mm.x(), r.t_mm.y(),
                r.t_mm.z(), r.landmarks, r.inliers, r.rms_px);
  return buf + describe_flags(r.flags);
}

Result<PoseCsvWriter> PoseCsvWriter::open(const std::filesystem::path& file) {
  PoseCsvWriter w;
  w.file_ = file;
  w.out_.open(file, std::ios::binary | std::ios::trunc);
  if (!w.out_) return make_error(file.string() + ": cannot open for writing");
  w.out_ << kPoseCsvHeader << '\n';
  if (!w.out_) return make_error(file.string() + ": write error");
  return w;
}

Result<void> PoseCsvWriter::write(const PoseRecord& r) {
  // Refuse what load_pose_csv would reject, so that every written file reads back.
  if (!r.q.coeffs().allFinite() || !r.t_mm.allFinite() || !std::isfinite(r.rms_px) ||
      r.rms_px < 0 || r.landmarks < 0 || r.inliers < 0 || std::abs(r.q.norm() - 1.0) > 1e-4) {
    return make_error(file_.string() + ": frame " + std::to_string(r.frame) +
                      ": pose record is not finite, has a non-unit quaternion or negative counts");
  }
  out_ << format_pose_row(r) << '\n';
  if (!out_) return make_error(file_.string() + ": write error");
  return {};
}

}  // namespace headtrack
