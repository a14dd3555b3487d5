// LandmarkDatabase: storage, compaction, FLANN index and a versioned binary file format.
#include "pipeline/engine/landmark_db.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>

#include "pipeline/engine/features.hpp"

namespace headtrack {

int LandmarkDatabase::add(const Eigen::Vector3d& X_ref, const cv::Mat& descriptor_rows,
                          int frame) {
  Landmark l;
  l.X_ref = X_ref;
  l.id = next_id_++;
  l.first_frame = frame;
  l.observations = 1;
  l.desc_begin = descriptors_.rows;
  l.desc_count = descriptor_rows.rows;
  descriptors_.push_back(descriptor_rows);
  const int index = static_cast<int>(landmarks_.size());
  for (int r = 0; r < descriptor_rows.rows; ++r) desc_owner_.push_back(index);
  landmarks_.push_back(l);
  ++alive_;
  return index;
}

int LandmarkDatabase::add(const Eigen::Vector3d& X_ref, const cv::Mat& descriptor_rows, int frame,
                          const Eigen::Vector3d& X_rig) {
  const int index = add(X_ref, descriptor_rows, frame);
  landmarks_[size_t(index)].X_static_rig = X_rig;
  landmarks_[size_t(index)].has_static_ref = true;
  return index;
}

void LandmarkDatabase::remove(int index) {
  if (landmarks_[index].alive) {
    landmarks_[index].alive = false;
    --alive_;
  }
}

void LandmarkDatabase::compact() {
  std::vector<Landmark> kept;
  cv::Mat desc;
  std::vector<int> owner;
  kept.reserve(alive_);
  for (const auto& l : landmarks_) {
    if (!l.alive) continue;
    Landmark n = l;
    n.desc_begin = desc.rows;
    desc.push_back(descriptors_.rowRange(l.desc_begin, l.desc_begin + l.desc_count));
    for (int r = 0; r < l.desc_count; ++r) owner.push_back(static_cast<int>(kept.size()));
    kept.push_back(n);
  }
  landmarks_ = std::move(kept);
  descriptors_ = desc;
  desc_owner_ = std::move(owner);
  index_.reset();  // indices changed
  indexed_rows_ = 0;
  ++generation_;
}

void LandmarkDatabase::remap(const std::vector<int64_t>& ids, std::vector<int>& indices) const {
  // Ids grow with the index and compaction keeps the order, so a binary search finds them.
  indices.resize(ids.size());
  for (size_t k = 0; k < ids.size(); ++k) {
    const auto it = std::lower_bound(landmarks_.begin(), landmarks_.end(), ids[k],
                                     [](const Landmark& l, int64_t id) { return l.id < id; });
    indices[k] = it != landmarks_.end() && it->id == ids[k] && it->alive
                     ? static_cast<int>(it - landmarks_.begin())
                     : -1;
  }
}

float LandmarkDatabase::min_distance2(int index, const float* descriptor) const {
  const Landmark& l = landmarks_[index];
  float best = std::numeric_limits<float>::max();
  for (int r = 0; r < l.desc_count; ++r)
    best = std::min(best, descriptor_distance2(descriptors_.ptr<float>(l.desc_begin + r),
                                               descriptor, dims_));
  return best;
}

void LandmarkDatabase::rebuild_index() {
  indexed_descriptors_ = descriptors_.clone();
  indexed_owner_ = desc_owner_;
  indexed_rows_ = static_cast<size_t>(descriptors_.rows);
  index_ = std::make_unique<cv::flann::Index>(indexed_descriptors_,
                                              cv::flann::KDTreeIndexParams(4));
}

void LandmarkDatabase::knn2(const cv::Mat& queries, std::vector<std::array<Neighbour, 2>>& out) {
  out.assign(static_cast<size_t>(queries.rows), {});
  if (descriptors_.rows < 2 || queries.rows == 0) return;
  const size_t rows = static_cast<size_t>(descriptors_.rows);
  if (!index_ || rows > indexed_rows_ + indexed_rows_ / 10 || rows < indexed_rows_)
    rebuild_index();
  // Several neighbours per query, since several rows can belong to one landmark.
  const int k = std::min<int>(8, static_cast<int>(indexed_rows_));
  cv::Mat idx, dist;
  index_->knnSearch(queries, idx, dist, k, cv::flann::SearchParams(64));
  for (int q = 0; q < queries.rows; ++q) {
    auto& o = out[static_cast<size_t>(q)];
    for (int j = 0; j < k; ++j) {
      const int row = idx.at<int>(q, j);
      if (row < 0 || row >= static_cast<int>(indexed_owner_.size())) continue;
      const int lm = indexed_owner_[static_cast<size_t>(row)];
      if (lm >= static_cast<int>(landmarks_.size()) || !landmarks_[lm].alive) continue;
      const float d = dist.at<float>(q, j);
      if (o[0].landmark < 0) {
        o[0] = {lm, d};
      } else if (lm != o[0].landmark && o[1].landmark < 0) {
        o[1] = {lm, d};
        break;
      }
    }
  }
}

namespace {
constexpr char kMagic[8] = {'H', 'T', 'L', 'M', 'D', 'B', '\0', '\0'};
// 1: landmarks and descriptors; 2: and each landmark's image templates; 3: and the head
// translation each template was taken at.
constexpr uint32_t kVersion = 3;
constexpr size_t kMaxTemplatePixels = 41 * 41;  // patch_radius_px <= 20

template <typename T>
void put(std::ofstream& out, const T& v) {
  out.write(reinterpret_cast<const char*>(&v), sizeof(T));
}
template <typename T>
bool get(std::ifstream& in, T& v) {
  return static_cast<bool>(in.read(reinterpret_cast<char*>(&v), sizeof(T)));
}
}  // namespace

Result<void> LandmarkDatabase::save(const std::filesystem::path& file) const {
  const auto tmp = file.string() + ".tmp";
  std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
  if (!out) return make_error(file.string() + ": cannot write landmark database");
  out.write(kMagic, sizeof kMagic);
  put(out, kVersion);
  put(out, static_cast<uint32_t>(dims_));
  put(out, static_cast<uint64_t>(alive_));
  put(out, next_id_);
  for (const auto& l : landmarks_) {
    if (!l.alive) continue;
    put(out, l.id);
    for (int k = 0; k < 3; ++k) put(out, l.X_ref[k]);
    for (int v : {l.first_frame, l.last_matched_frame, l.observations, l.matched, l.inliers,
                  l.multi_matches, l.desc_count})
      put(out, static_cast<int32_t>(v));
    for (int r = 0; r < l.desc_count; ++r)
      out.write(reinterpret_cast<const char*>(descriptors_.ptr<float>(l.desc_begin + r)),
                static_cast<std::streamsize>(sizeof(float) * size_t(dims_)));
    put(out, static_cast<uint8_t>(std::min<size_t>(l.templates.size(), 255)));
    for (size_t t = 0; t < l.templates.size() && t < 255; ++t) {
      const auto& tp = l.templates[t];
      put(out, static_cast<int32_t>(tp.camera));
      for (double q : {tp.q_M.w(), tp.q_M.x(), tp.q_M.y(), tp.q_M.z(), tp.offset_px.x(), tp.offset_px.y(),
                       tp.t_M.x(), tp.t_M.y(), tp.t_M.z()})
        put(out, q);
      put(out, static_cast<uint32_t>(tp.pixels.size()));
      std::vector<uint8_t> bytes(tp.pixels.size());
      for (size_t k = 0; k < bytes.size(); ++k)
        bytes[k] = static_cast<uint8_t>(std::clamp(std::lround(tp.pixels[k]), 0L, 255L));
      out.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
    }
  }
  out.close();
  if (!out) return make_error(file.string() + ": write failed (disk full?)");
  std::error_code ec;
  std::filesystem::rename(tmp, file, ec);
  if (ec) return make_error(file.string() + ": cannot rename temporary file: " + ec.message());
  return {};
}

Result<LandmarkDatabase> LandmarkDatabase::load(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) return make_error(file.string() + ": cannot open landmark database");
  char magic[8];
  if (!in.read(magic, sizeof magic) || std::memcmp(magic, kMagic, sizeof magic) != 0)
    return make_error(file.string() + ": not a headtrack landmark database (bad magic)");
  uint32_t version = 0, dims = 0;
  uint64_t count = 0;
  int64_t next_id = 0;
  if (!get(in, version) || !get(in, dims) || !get(in, count) || !get(in, next_id))
    return make_error(file.string() + ": truncated header");
  if (version < 1 || version > kVersion)
    return make_error(file.string() + ": unsupported database version " + std::to_string(version));
  if (dims == 0 || dims > 1024) return make_error(file.string() + ": bad descriptor size");
  if (count > 100000000) return make_error(file.string() + ": implausible landmark count");
  LandmarkDatabase db(static_cast<int>(dims));
  for (uint64_t i = 0; i < count; ++i) {
    int64_t id = 0;
    Eigen::Vector3d X;
    std::array<int32_t, 7> v{};
    bool ok = get(in, id) && get(in, X[0]) && get(in, X[1]) && get(in, X[2]);
    for (auto& x : v) ok = ok && get(in, x);
    const int desc_count = v[6];
    if (!ok) return make_error(file.string() + ": truncated at landmark " + std::to_string(i));
    if (desc_count <= 0 || desc_count > 64 || !X.allFinite())
      return make_error(file.string() + ": corrupt landmark " + std::to_string(i));
    cv::Mat rows(desc_count, static_cast<int>(dims), CV_32F);
    if (!in.read(reinterpret_cast<char*>(rows.data),
                 static_cast<std::streamsize>(sizeof(float) * dims * size_t(desc_count))))
      return make_error(file.string() + ": truncated descriptors of landmark " + std::to_string(i));
    const int idx = db.add(X, rows, v[0]);
    Landmark& l = db.landmarks_[static_cast<size_t>(idx)];
    l.id = id;
    l.last_matched_frame = v[1];
    l.observations = v[2];
    l.matched = v[3];
    l.inliers = v[4];
    l.multi_matches = v[5];
    if (version < 2) continue;
    uint8_t n_templates = 0;
    if (!get(in, n_templates))
      return make_error(file.string() + ": truncated templates of landmark " + std::to_string(i));
    for (int t = 0; t < n_templates; ++t) {
      Landmark::Template tp;
      int32_t camera = -1;
      double q[9] = {0, 0, 0, 0, 0, 0, 0, 0, 0};
      uint32_t n_pixels = 0;
      bool tok = get(in, camera);
      for (int k = 0; k < (version >= 3 ? 9 : 6); ++k) tok = tok && get(in, q[k]);
      tok = tok && get(in, n_pixels);
      if (!tok) return make_error(file.string() + ": truncated templates of landmark " + std::to_string(i));
      const Eigen::Quaterniond qm(q[0], q[1], q[2], q[3]);
      if (camera < 0 || camera > 255 || n_pixels == 0 || n_pixels > kMaxTemplatePixels ||
          !qm.coeffs().allFinite() || std::abs(qm.norm() - 1) > 1e-6 ||
          !std::all_of(q + 4, q + 9, [](double x) { return std::isfinite(x) && std::abs(x) < 1e3; }))
        return make_error(file.string() + ": corrupt template of landmark " + std::to_string(i));
      tp.camera = camera;
      tp.q_M = qm;
      tp.offset_px = Eigen::Vector2d(q[4], q[5]);
      tp.t_M = Eigen::Vector3d(q[6], q[7], q[8]);
      std::vector<uint8_t> bytes(n_pixels);
      if (!in.read(reinterpret_cast<char*>(bytes.data()), n_pixels))
        return make_error(file.string() + ": truncated templates of landmark " + std::to_string(i));
      tp.pixels.assign(bytes.begin(), bytes.end());
      l.templates.push_back(std::move(tp));
    }
  }
  db.next_id_ = next_id;
  return db;
}

}  // namespace headtrack
