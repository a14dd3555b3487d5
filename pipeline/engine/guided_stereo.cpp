// GuidedStereo (see guided_stereo.hpp): epipolar-segment correlation of unmatched keypoints.
#include "pipeline/engine/guided_stereo.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <array>
#include <cmath>
#include <span>

namespace headtrack {
namespace {

constexpr int kSearchStride = 2;
constexpr size_t kSampleEvery = 5;
// SIFT reports one blob at several orientations, as keypoints a fraction of a pixel apart: a
// keypoint this close to one matched or found already is the same point.
constexpr double kSamePointPx = 1.5;

// Samples a template-sized window of `gray` through the affine warp A around `centre` (template
// grid -> image pixels), every `stride`-th grid point, bilinear; false when it leaves the image.
bool sample_window(const cv::Mat& gray, const Eigen::Vector2d& centre, const Eigen::Matrix2d& A, int radius,
                   int stride, std::vector<float>& out) {
  const double reach_x = radius * (std::abs(A(0, 0)) + std::abs(A(0, 1))) + 1;
  const double reach_y = radius * (std::abs(A(1, 0)) + std::abs(A(1, 1))) + 1;
  if (centre.x() - reach_x < 0 || centre.y() - reach_y < 0 || centre.x() + reach_x > gray.cols - 2 ||
      centre.y() + reach_y > gray.rows - 2)
    return false;
  out.clear();
  for (int y = -radius; y <= radius; y += stride)
    for (int x = -radius; x <= radius; x += stride) {
      const Eigen::Vector2d p = centre + A * Eigen::Vector2d(x, y);
      const int x0 = static_cast<int>(std::floor(p.x())), y0 = static_cast<int>(std::floor(p.y()));
      const float fx = static_cast<float>(p.x() - x0), fy = static_cast<float>(p.y() - y0);
      const uint8_t* r0 = gray.ptr<uint8_t>(y0) + x0;
      const uint8_t* r1 = gray.ptr<uint8_t>(y0 + 1) + x0;
      out.push_back((1 - fy) * ((1 - fx) * r0[0] + fx * r0[1]) + fy * ((1 - fx) * r1[0] + fx * r1[1]));
    }
  return true;
}

// The same grid points of a template (T x T, row-major).
std::vector<float> strided(const std::vector<float>& templ, int radius, int stride) {
  const int T = 2 * radius + 1;
  std::vector<float> out;
  for (int y = 0; y < T; y += stride)
    for (int x = 0; x < T; x += stride) out.push_back(templ[size_t(y * T + x)]);
  return out;
}

double zncc(const std::vector<float>& a, std::vector<float>& b) {
  if (!normalise(b)) return -1;
  double dot = 0;
  for (size_t k = 0; k < a.size(); ++k) dot += double(a[k]) * b[k];
  return dot / double(a.size());
}

}  // namespace

GuidedStereo::GuidedStereo(const Rig& rig, const CrossViewConfig& config, std::vector<std::pair<int, int>> pairs)
    : models_(rig.cameras), config_(config), pairs_(std::move(pairs)), cameras_(estimation::make_pinhole_cameras(rig)) {
  tri_options_.max_reprojection_px = config.max_reprojection_px;
  tri_options_.min_angle_deg = config.min_angle_deg;
}

GuidedStereoStats GuidedStereo::densify(std::vector<FrameFeatures>& features, std::vector<Track>& tracks,
                                        const PatchGeometry& geometry,
                                        const std::function<bool(const Eigen::Vector3d&)>& counts) const {
  GuidedStereoStats stats;
  if (!enabled() || tracks.empty() || features.size() != models_.size()) return stats;
  for (const auto& f : features)
    if (f.skipped || f.image.empty() || f.patches.rows != static_cast<int>(f.size())) return stats;
  const size_t n = features.size();
  std::vector<std::vector<uint8_t>> used(n);
  for (size_t c = 0; c < n; ++c) used[c].assign(features[c].size(), 0);
  for (const auto& t : tracks)
    for (int v = 0; v < t.num_views; ++v) used[size_t(t.camera[size_t(v)])][size_t(t.feature[size_t(v)])] = 1;
  // The descriptor-matched tracks are the anchors: guided tracks do not guide each other, so a
  // wrong one cannot grow more.
  std::vector<std::vector<Anchor>> anchors(n);
  for (size_t c = 0; c < n; ++c)
    for (const auto& t : tracks) {
      const Eigen::Vector3d p = cameras_[c].to_cam(t.X_rig);
      if (p.z() > 1e-6) anchors[c].push_back({cameras_[c].project(p), t.X_rig, p.z()});
    }
  const size_t matched = tracks.size();
  std::vector<size_t> sizes(n);  // the keypoints detected: sources; those found after them are not
  for (size_t c = 0; c < n; ++c) sizes[c] = features[c].size();
  // Where descriptors matched most of what guided stereo can find (textured skin), its few
  // extra tracks are not worth a different map (cross_view.guided_min_gain): taken back.
  // Counted where the caller's map would take them (its working volume): background clutter
  // matches well by descriptor and is no measure of the skin's.
  const auto counted = [&](size_t from, size_t to) {
    int k = 0;
    for (size_t t = from; t < to; ++t) k += !counts || counts(tracks[t].X_rig) ? 1 : 0;
    return k;
  };
  const int matched_counted = counted(0, matched);
  const auto take_back = [&] {
    tracks.resize(matched);
    for (size_t c = 0; c < n; ++c) {
      FrameFeatures& f = features[c];
      const size_t extra = f.size() - sizes[c];
      if (extra == 0) continue;
      f.keypoints.resize(sizes[c]);
      f.ideal_px.resize(sizes[c]);
      f.descriptors.pop_back(extra);
      f.patches.pop_back(extra);
    }
    stats.kept = false;
  };
  // Every kSampleEvery-th keypoint first: where that sample's yield, scaled, falls short of the
  // gain by half, the rest is not searched (textured faces pay a fifth of the search).
  for (const int phase : {0, 1}) {
    for (const auto& [a, b] : pairs_) {
      search_direction(a, b, sizes[size_t(a)], phase, anchors[size_t(a)], features, used, tracks, geometry, stats);
      search_direction(b, a, sizes[size_t(b)], phase, anchors[size_t(b)], features, used, tracks, geometry, stats);
    }
    const double gain = double(counted(matched, tracks.size())) * (phase == 0 ? kSampleEvery : 1);
    if (gain < (phase == 0 ? 0.5 : 1.0) * config_.guided_min_gain * double(matched_counted)) {
      take_back();
      return stats;
    }
  }
  return stats;
}

void GuidedStereo::search_direction(int a, int b, size_t source_count, int phase, const std::vector<Anchor>& anchors,
                                    std::vector<FrameFeatures>& features, std::vector<std::vector<uint8_t>>& used,
                                    std::vector<Track>& tracks, const PatchGeometry& geometry,
                                    GuidedStereoStats& stats) const {
  FrameFeatures& fa = features[size_t(a)];
  FrameFeatures& fb = features[size_t(b)];
  const CameraModel& ma = models_[size_t(a)];
  const CameraModel& mb = models_[size_t(b)];
  const estimation::PinholeCamera& pa = cameras_[size_t(a)];
  const estimation::PinholeCamera& pb = cameras_[size_t(b)];
  const int K = config_.guided_neighbours;
  const double radius2 = config_.guided_radius_px * config_.guided_radius_px;
  const double margin_m = config_.guided_depth_margin_mm * 1e-3;
  const int r = geometry.template_radius;
  std::vector<std::pair<double, int>> near;
  std::vector<float> window;
  std::vector<uint8_t> patch(size_t(geometry.patch_size()) * size_t(geometry.patch_size()));
  // Where this view's matched and found keypoints are, for kSamePointPx.
  std::vector<Eigen::Vector2d> taken;
  for (size_t i = 0; i < fa.size(); ++i)
    if (used[size_t(a)][i]) taken.push_back(fa.ideal_px[i]);
  FeatureGrid taken_grid;
  const auto near_taken = [&](const Eigen::Vector2d& x) {
    bool hit = false;
    taken_grid.for_each_near(x, kSamePointPx, [&](int) { hit = true; });
    return hit;
  };
  taken_grid.build(taken, pa.width, pa.height, 8);
  size_t taken_indexed = taken.size();
  for (size_t i = 0; i < source_count; ++i) {
    if (used[size_t(a)][i] || (i % kSampleEvery == 0) != (phase == 0)) continue;
    const Eigen::Vector2d& xa = fa.ideal_px[i];
    if (taken.size() != taken_indexed) {  // found since the grid was built
      taken_grid.build(taken, pa.width, pa.height, 8);
      taken_indexed = taken.size();
    }
    if (near_taken(xa)) continue;
    // Its nearest triangulated neighbours bound the depth and give the surface plane.
    near.clear();
    for (size_t k = 0; k < anchors.size(); ++k) {
      const double d2 = (anchors[k].px - xa).squaredNorm();
      if (d2 <= radius2) near.emplace_back(d2, static_cast<int>(k));
    }
    if (static_cast<int>(near.size()) < 3) continue;
    const size_t keep = std::min(near.size(), size_t(std::max(3, K)));
    std::partial_sort(near.begin(), near.begin() + std::ptrdiff_t(keep), near.end());
    near.resize(keep);
    double z_min = 1e9, z_max = 0;
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    for (const auto& [d2, k] : near) {
      z_min = std::min(z_min, anchors[size_t(k)].depth);
      z_max = std::max(z_max, anchors[size_t(k)].depth);
      mean += anchors[size_t(k)].X_rig;
    }
    mean /= double(near.size());
    Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
    for (const auto& [d2, k] : near) {
      const Eigen::Vector3d e = anchors[size_t(k)].X_rig - mean;
      cov += e * e.transpose();
    }
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov);
    const Eigen::Vector3d ev = eig.eigenvalues();
    // Neighbours along a line (or one blob) span no plane: its normal would be a guess.
    if (!(ev(1) > 0) || ev(0) > 0.25 * ev(1)) continue;
    Eigen::Vector3d normal = eig.eigenvectors().col(0);
    const Eigen::Vector3d ray_dir =
        ma.T_rig_cam.linear() * Eigen::Vector3d(pa.normalize(xa).x(), pa.normalize(xa).y(), 1.0);  // z_a = 1
    if (normal.dot(ray_dir) > 0) normal = -normal;
    if (-normal.dot(ray_dir.normalized()) < 0.2) continue;  // the plane seen nearly edge-on
    ++stats.searched;
    const Eigen::Vector3d Ca = pa.center_rig;
    const double s_lo = std::max(1e-3, z_min - margin_m), s_hi = z_max + margin_m;

    // The warp from this keypoint's template to the partner view, through the plane at mid depth.
    const Eigen::Vector2d kpa(fa.keypoints[i].pt.x, fa.keypoints[i].pt.y);
    const Eigen::Vector3d X_mid = Ca + ray_dir * (0.5 * (s_lo + s_hi));
    auto to_b = [&](const Eigen::Vector2d& px_a, Eigen::Vector2d& px_b) {
      const Eigen::Vector2d xn = ma.pixel_to_normalized(px_a);
      const Eigen::Vector3d dir = ma.T_rig_cam.linear() * Eigen::Vector3d(xn.x(), xn.y(), 1.0);
      const double denom = normal.dot(dir);
      if (std::abs(denom) < 1e-9) return false;
      const Eigen::Vector3d X = Ca + dir * (normal.dot(X_mid - Ca) / denom);
      const Eigen::Vector3d p = pb.to_cam(X);
      if (p.z() <= 1e-6) return false;
      px_b = mb.ideal_pixel_to_pixel(pb.project(p));
      return true;
    };
    constexpr double h = 2.0;  // px: finite-difference step on the template grid
    Eigen::Vector2d w0, w1, w2;
    if (!to_b(kpa, w0) || !to_b(kpa + Eigen::Vector2d(h, 0), w1) || !to_b(kpa + Eigen::Vector2d(0, h), w2)) continue;
    Eigen::Matrix2d A;
    A.col(0) = (w1 - w0) / h;
    A.col(1) = (w2 - w0) / h;
    const double det = A.determinant();
    if (!A.allFinite() || det < 0.5 || det > 2.0) continue;

    // The epipolar segment, sampled about every pixel (uniform in inverse depth).
    auto at_depth = [&](double s, Eigen::Vector2d& px_b) {
      const Eigen::Vector3d p = pb.to_cam(Ca + ray_dir * s);
      if (p.z() <= 1e-6) return false;
      px_b = mb.ideal_pixel_to_pixel(pb.project(p));
      return true;
    };
    Eigen::Vector2d e_lo, e_hi;
    if (!at_depth(s_lo, e_lo) || !at_depth(s_hi, e_hi)) continue;
    const int samples = std::clamp(static_cast<int>(std::ceil((e_hi - e_lo).norm())) + 1, 3, 200);
    // The search correlates every other template pixel (a quarter of the cost, the template's
    // full extent for uniqueness); the alignment after it uses them all.
    const std::vector<float> raw = template_of(fa.patches.ptr(static_cast<int>(i)), geometry);
    std::vector<float> templ = strided(raw, r, kSearchStride);
    if (!normalise(templ)) continue;
    std::vector<double> score(size_t(samples), -1);
    std::vector<Eigen::Vector2d> centre(static_cast<size_t>(samples), Eigen::Vector2d::Zero());
    for (int k = 0; k < samples; ++k) {
      const double u = double(k) / double(samples - 1);
      const double s = 1.0 / ((1 - u) / s_lo + u / s_hi);
      if (!at_depth(s, centre[size_t(k)])) continue;
      if (!sample_window(fb.image, centre[size_t(k)], A, r, kSearchStride, window)) continue;
      score[size_t(k)] = zncc(templ, window);
    }
    const int best = static_cast<int>(std::max_element(score.begin(), score.end()) - score.begin());
    double second = -1;
    for (int k = 0; k < samples; ++k)
      if (std::abs(k - best) >= 3) second = std::max(second, score[size_t(k)]);
    // A peak at the segment's end may lie beyond it; two similar peaks are a repetition.
    if (score[size_t(best)] < config_.guided_min_zncc || best == 0 || best == samples - 1 ||
        score[size_t(best)] - second < config_.guided_peak_margin) {
      ++stats.no_peak;
      continue;
    }
    // To sub-pixel: the template aligned inside the warped patch around the peak.
    extract_warped_patch(fb.image, centre[size_t(best)], A, geometry, patch.data());
    const PatchAlignment al =
        align_template(raw.data(), patch.data(), geometry, config_.guided_min_zncc, config_.guided_max_sigma_px);
    if (!al.ok) {
      ++stats.not_aligned;
      continue;
    }
    const Eigen::Vector2d q = centre[size_t(best)] + A * al.offset;
    const Eigen::Vector2d q_ideal = mb.normalized_to_ideal_pixel(mb.pixel_to_normalized(q));
    const std::array<estimation::ViewObservation, 2> views{{{a, xa}, {b, q_ideal}}};
    const auto tri = estimation::triangulate(cameras_, std::span<const estimation::ViewObservation>(views), tri_options_);
    const double depth = tri.ok() ? pa.to_cam(tri.X_rig).z() : 0;
    if (!tri.ok() || depth < s_lo || depth > s_hi) {
      ++stats.not_aligned;
      continue;
    }
    // The partner view's new keypoint: the source's descriptor (the same surface point; SIFT at
    // this position would cost another scale space) and a patch cut where it was found.
    cv::KeyPoint kp = fa.keypoints[i];
    kp.pt = cv::Point2f(static_cast<float>(q.x()), static_cast<float>(q.y()));
    kp.size *= static_cast<float>(std::sqrt(det));
    const int j = static_cast<int>(fb.size());
    fb.keypoints.push_back(kp);
    fb.ideal_px.push_back(q_ideal);
    fb.descriptors.push_back(fa.descriptors.row(static_cast<int>(i)));
    cv::Mat row;
    extract_patches(fb.image, {kp.pt}, geometry, row);
    fb.patches.push_back(row);
    used[size_t(b)].push_back(1);
    used[size_t(a)][i] = 1;
    taken.push_back(xa);
    Track t;
    t.num_views = 2;
    t.camera[0] = a;
    t.feature[0] = static_cast<int>(i);
    t.camera[1] = b;
    t.feature[1] = j;
    t.X_rig = tri.X_rig;
    t.max_reprojection_px = tri.max_reprojection_px;
    tracks.push_back(t);
    ++stats.added;
  }
}

}  // namespace headtrack
