// Tracker: the per-frame method of Kyme 2018 §2.1.3–2.1.4 / Kyme 2020 §2.A with the options of
// Kyme 2018 §2.3 (masks, pruning, landmark updating, frame cap).
#include "pipeline/engine/tracker.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <Eigen/Eigenvalues>
#include <cmath>
#include <limits>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <thread>
#include <unordered_map>

#include "pipeline/core/rigid.hpp"
#include "pipeline/estimation/pose_gate.hpp"
#include "pipeline/estimation/ransac.hpp"
#include "pipeline/estimation/robust.hpp"
#include "pipeline/estimation/surface_icp.hpp"

namespace headtrack {
namespace {

using Clock = std::chrono::steady_clock;

// A template's measured residual scatter (Tracker::place_aligned): a running mean over up to
// kTemplateResidualFrames solved frames, used for its weight from kTemplateResidualMinFrames on.
constexpr int kTemplateResidualFrames = 30;
constexpr int kTemplateResidualMinFrames = 3;

// Warped templates (Tracker::template_warp): only where the template saw its surface no more
// obliquely than ~75 deg; normals fitted to at least kNormalMinSupport landmarks (itself
// included), and refitted as the map grows until kNormalStableSupport carry them.
constexpr double kWarpMinCosine = 0.26;
constexpr int kNormalMinSupport = 6;
constexpr int kNormalStableSupport = 12;

double ms_since(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

// The record's motion since the reference: q with w >= 0, translation in mm.
void set_motion(PoseRecord& r, const Eigen::Isometry3d& M) {
  r.q = Eigen::Quaterniond(M.linear()).normalized();
  if (r.q.w() < 0) r.q.coeffs() *= -1;
  r.t_mm = M.translation() * 1e3;
}

// Least-squares point closest to every optical axis; nullopt for (near-)parallel axes, where the
// views do not converge on a working volume (e.g. a forward-looking stereo rig such as EuRoC's).
std::optional<Eigen::Vector3d> convergence_point(const Rig& rig) {
  if (rig.cameras.size() < 2) return std::nullopt;
  Eigen::Matrix3d A = Eigen::Matrix3d::Zero();
  Eigen::Vector3d b = Eigen::Vector3d::Zero();
  for (const auto& cam : rig.cameras) {
    const Eigen::Vector3d d = cam.T_rig_cam.linear().col(2).normalized();
    const Eigen::Matrix3d P = Eigen::Matrix3d::Identity() - d * d.transpose();
    A += P;
    b += P * cam.center_rig();
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(A);
  // Smallest eigenvalue ~ sin^2 of the axes' spread: below ~5 deg the point is ill-defined.
  if (eig.eigenvalues()(0) < 0.01 * double(rig.cameras.size())) return std::nullopt;
  const Eigen::Vector3d x = A.ldlt().solve(b);
  for (const auto& cam : rig.cameras)
    if ((cam.T_rig_cam.inverse() * x).z() <= 0) return std::nullopt;
  return x;
}

}  // namespace

Tracker::Tracker(Rig rig, EngineConfig config)
    : rig_(std::move(rig)),
      config_(std::move(config)),
      cross_view_(rig_, config_.cross_view),
      guided_stereo_(rig_, config_.cross_view, cross_view_.pairs()),
      cameras_(estimation::make_pinhole_cameras(rig_)),
      refiner_({config_.database.bundle_adjustment, config_.database.bundle_window,
                config_.database.bundle_kept_sets, config_.database.bundle_iterations,
                config_.pose.detector_sigma_px, config_.database.bundle_hold_reference,
                config_.database.bundle_young_only}) {
  const size_t n = rig_.cameras.size();
  for (size_t c = 0; c < n; ++c) detectors_.push_back(make_detector(config_.detector));
  facial_masks_.resize(n);
  static_masks_ = build_static_masks(config_.masks.strip_px, config_.masks.image_dir);
  static_scene_ = StaticScene(config_.database.static_scene_radius_m, 0.5 * config_.database.static_gap_m);
  patch_geometry_.template_radius = config_.pose.patch_radius_px;
  patch_geometry_.search_px = config_.pose.patch_search_px;
  patch_geometry_.blur_sigma = config_.pose.patch_blur_sigma;
  patch_geometry_.illumination_ramp = config_.pose.patch_illumination_ramp;
  volume_radius_m_ = config_.masks.volume_radius_m;
  if (config_.masks.volume == "auto") {
    volume_center_rig_ = convergence_point(rig_);
    if (volume_center_rig_) {
      // Close-range rigs (mri2: ~90 mm) see the head coil a few cm in front of the face: the
      // volume shrinks with the working distance so such static structure stays outside.
      double d = 0;
      for (const auto& cam : rig_.cameras) d += (cam.center_rig() - *volume_center_rig_).norm();
      d /= double(rig_.cameras.size());
      volume_radius_m_ = std::min(volume_radius_m_, 0.5 * d);
      // The sphere alone still holds the coil's window rim there (33-45 mm from the point the
      // views converge on, radius 39 mm); a few coil points in the solve pull the forehead's weak
      // tilt mode (mri2 robot steps: 1 mm steps read as 2 mm).
      Eigen::Vector3d v = Eigen::Vector3d::Zero();
      for (const auto& cam : rig_.cameras) v += (*volume_center_rig_ - cam.center_rig()).normalized();
      volume_view_dir_ = v.normalized();
      if (config_.masks.volume_near_fraction > 0) volume_near_m_ = config_.masks.volume_near_fraction * d;
    }
  }
  if (config_.masks.volume == "sphere")
    volume_center_rig_ = Eigen::Vector3d(config_.masks.volume_center_m[0],
                                         config_.masks.volume_center_m[1],
                                         config_.masks.volume_center_m[2]);
}

std::vector<cv::Mat> Tracker::build_static_masks(const std::vector<double>& strip,
                                                const std::string& image_dir) const {
  const size_t n = rig_.cameras.size();
  std::vector<cv::Mat> masks(n);
  for (size_t c = 0; c < n; ++c) {
    const auto& cam = rig_.cameras[c];
    cv::Mat m(cam.height, cam.width, CV_8U, cv::Scalar(255));
    const size_t base = strip.size() >= 4 * n ? 4 * c : 0;
    if (strip.size() >= base + 4) {
      const int top = static_cast<int>(strip[base]), bottom = static_cast<int>(strip[base + 1]);
      const int left = static_cast<int>(strip[base + 2]), right = static_cast<int>(strip[base + 3]);
      if (top > 0) m.rowRange(0, std::min(top, cam.height)).setTo(0);
      if (bottom > 0) m.rowRange(std::max(0, cam.height - bottom), cam.height).setTo(0);
      if (left > 0) m.colRange(0, std::min(left, cam.width)).setTo(0);
      if (right > 0) m.colRange(std::max(0, cam.width - right), cam.width).setTo(0);
    }
    if (!image_dir.empty()) {
      const auto file = std::filesystem::path(image_dir) / (cam.name + ".png");
      cv::Mat img = cv::imread(file.string(), cv::IMREAD_GRAYSCALE);
      if (img.size() == m.size()) m &= (img > 0);
    }
    masks[c] = m;
  }
  return masks;
}

void Tracker::update_static_masks(const std::vector<double>& strip_px, const std::string& image_dir) {
  auto masks = build_static_masks(strip_px, image_dir);
  std::lock_guard lock(masks_mutex_);
  static_masks_ = std::move(masks);
}

void Tracker::set_face_landmarks(std::vector<FaceLandmark> landmarks) {
  face_landmarks_ = std::move(landmarks);
  if (config_.masks.facial) update_facial_masks(last_M_);
}

void Tracker::set_mask_image(int camera, cv::Mat mask) {
  std::lock_guard lock(masks_mutex_);
  if (camera < 0 || camera >= static_cast<int>(static_masks_.size())) return;
  if (mask.size() == static_masks_[size_t(camera)].size()) static_masks_[size_t(camera)] &= (mask > 0);
}

cv::Mat Tracker::mask_for(int camera) const {
  std::lock_guard lock(masks_mutex_);
  const cv::Mat& s = static_masks_[size_t(camera)];
  const cv::Mat& f = facial_masks_[size_t(camera)];
  if (f.empty()) return s;
  return s & f;
}

void Tracker::update_facial_masks(const Eigen::Isometry3d& M) {
  if (!config_.masks.facial || face_landmarks_.size() < 3) return;
  for (size_t c = 0; c < rig_.cameras.size(); ++c) {
    const auto& cam = rig_.cameras[c];
    std::vector<cv::Point> pts;
    for (const auto& l : face_landmarks_)
      if (auto px = cam.project_rig(M * l.X_ref)) pts.emplace_back(int(px->x()), int(px->y()));
    if (pts.size() < 3) {
      std::lock_guard lock(masks_mutex_);
      facial_masks_[c] = cv::Mat();  // face not in this view: do not restrict
      continue;
    }
    std::vector<cv::Point> hull;
    cv::convexHull(pts, hull);
    cv::Mat m(cam.height, cam.width, CV_8U, cv::Scalar(0));
    cv::fillConvexPoly(m, hull, cv::Scalar(255));
    const int r = static_cast<int>(config_.masks.facial_margin_px);
    if (r > 0)
      cv::dilate(m, m, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * r + 1, 2 * r + 1)));
    std::lock_guard lock(masks_mutex_);
    facial_masks_[c] = m;
  }
}

void Tracker::detect(int camera, const cv::Mat& image, FrameFeatures& out, bool keypoints) {
  out = FrameFeatures{};
  const bool can_skip = config_.pose.patch_refinement && config_.pose.template_tracking;
  if (!keypoints && can_skip) {
    out.skipped = true;
    if (!image.empty()) out.image = image.clone();
    return;
  }
  if (image.empty()) return;
  detect_with(*detectors_[size_t(camera)], camera, image, out);
}

void Tracker::detect_with(FeatureDetector& detector, int camera, const cv::Mat& image,
                          FrameFeatures& out) const {
  detector.detect(image, mask_for(camera), out);
  compute_ideal_pixels(rig_.cameras[size_t(camera)], out);
  if (config_.pose.patch_refinement) {
    std::vector<cv::Point2f> points(out.keypoints.size());
    for (size_t i = 0; i < points.size(); ++i) points[i] = out.keypoints[i].pt;
    extract_patches(image, points, patch_geometry_, out.patches);
    if (config_.pose.template_tracking) out.image = image.clone();
  }
}

bool Tracker::detection_due() {
  if (config_.detector.interval <= 1 || !config_.pose.patch_refinement || !config_.pose.template_tracking)
    return true;
  // Counted in sets decided, not frame numbers: the daemon drops sets that queue up behind a
  // detected one, and counting those would detect every set that follows one.
  const int skipped = skipped_since_detection_.load() + 1;  // if this one is skipped too
  const bool due = detection_needed_.load() || skipped >= config_.detector.interval;
  skipped_since_detection_ = due ? 0 : skipped;
  return due;
}

void Tracker::detect_cameras(const std::vector<cv::Mat>& images, std::vector<FrameFeatures>& features,
                             bool keypoints) {
  const size_t n = std::min(images.size(), features.size());
  const size_t workers = config_.threads > 0 ? size_t(config_.threads)
                                             : std::max<size_t>(1, std::thread::hardware_concurrency());
  std::vector<std::thread> pool;
  std::atomic<size_t> next{0};
  auto work = [&] {
    for (size_t c = next++; c < n; c = next++) detect(static_cast<int>(c), images[c], features[c], keypoints);
  };
  if (keypoints)  // keeping the images only is a copy each: not worth threads
    for (size_t w = 1; w < std::min(workers, n); ++w) pool.emplace_back(work);
  work();
  for (auto& t : pool) t.join();
}

void Tracker::detect_skipped(std::vector<FrameFeatures>& features, std::vector<Track>& tracks,
                             FrameResult& result) {
  const auto t0 = Clock::now();
  std::vector<cv::Mat> images;  // detect() starts by clearing the features it fills
  for (const auto& f : features) images.push_back(f.image);
  detect_cameras(images, features, true);
  result.times.detect_ms += ms_since(t0);
  tracks.clear();
  match_views(features, tracks, result);
}

void Tracker::add_template(Landmark& l, int camera, const FrameFeatures& f, int feature,
                           const Eigen::Isometry3d& M) const {
  if (!config_.pose.patch_refinement || feature < 0 || f.patches.rows <= feature || l.template_for(camera)) return;
  Landmark::Template t;
  t.camera = camera;
  t.q_M = Eigen::Quaterniond(M.linear()).normalized();
  t.t_M = M.translation();
  t.pixels = template_of(f.patches.ptr(feature), patch_geometry_);
  // The landmark was triangulated from noisy detections of all its views, so it projects a
  // little off this view's keypoint (up to the triangulation limit). Aligned observations are
  // shifted by that offset, so a head back where the template was taken gives zero residual
  // (pet4 clinical 20 frames: 0.037 -> 0.025 mm).
  const auto& pc = cameras_[size_t(camera)];
  const Eigen::Vector3d p = pc.to_cam(M * l.X_ref);
  if (p.z() > 1e-6) t.offset_px = pc.project(p) - f.ideal_px[size_t(feature)];
  l.templates.push_back(std::move(t));
}

void Tracker::average_template(Landmark& l, int camera, const FrameFeatures& f,
                               const Eigen::Vector2d& aligned_px, const Eigen::Isometry3d& M) const {
  const double max_angle = config_.pose.template_average_max_deg * M_PI / 180.0;
  Landmark::Template* t = l.template_for(camera);
  if (!t || f.image.empty() || patch_geometry_.blur_sigma > 0 || config_.pose.template_average_frames <= 1 ||
      t->q_M.angularDistance(Eigen::Quaterniond(M.linear())) > max_angle)
    return;
  const int T = patch_geometry_.template_size();
  if (t->pixels.size() != size_t(T) * size_t(T)) return;
  const double half = 0.5 * T + 1.0;
  if (aligned_px.x() < half || aligned_px.y() < half || aligned_px.x() > f.image.cols - half ||
      aligned_px.y() > f.image.rows - half)
    return;
  cv::Mat sample;
  cv::getRectSubPix(f.image, cv::Size(T, T),
                    cv::Point2f(static_cast<float>(aligned_px.x()), static_cast<float>(aligned_px.y())), sample, CV_32F);
  // A running mean over the first frames, then a slow one that keeps following lighting.
  const float w = 1.0f / static_cast<float>(std::min(t->frames + 1, config_.pose.template_average_frames));
  const float* s = sample.ptr<float>(0);
  for (size_t k = 0; k < t->pixels.size(); ++k) t->pixels[k] += w * (s[k] - t->pixels[k]);
  ++t->frames;
}

namespace {
// What a template alignment cannot see: perspective change within the template over a few
// degrees, calibration error. Caps an aligned observation's weight at 100x a detector position's.
constexpr double kTemplateSigmaFloorPx = 0.05;
// Template tracking continues tracks seen in the last this many frame sets decided.
constexpr size_t kTemplateTrackGapSets = 2;
// A region found moving against the head is forgotten this many frame sets after it last did
// (then tested afresh). In sets decided, not frame numbers: at camera pace the daemon drops ~15
// sets behind each detected one, and 30 frame numbers were 2 tests.
constexpr int64_t kRegionExpirySets = 30;
// The support-collapse gate judges a set's inliers against the recent sets' median only when
// that median is at least this: a thin map's counts swing too much to tell a collapse.
constexpr int kSupportMinTypical = 40;
// RANSAC hypotheses at most for the static-scene split (separate_static_scene).
constexpr int kStaticSplitHypotheses = 400;
}  // namespace

void Tracker::refine_observations(const std::vector<FrameFeatures>& features,
                                 const Eigen::Isometry3d& M,
                                 std::vector<estimation::Correspondence>& corr,
                                 const std::vector<std::array<int, 2>>& corr_feature) const {
  if (!config_.pose.patch_refinement) return;
  std::vector<uint8_t> warped(size_t(patch_geometry_.patch_size()) * size_t(patch_geometry_.patch_size()));
  for (size_t k = 0; k < corr.size(); ++k) {
    const auto [c, fi] = corr_feature[k];
    const FrameFeatures& f = features[size_t(c)];
    const Landmark& l = db_[size_t(corr[k].landmark_id)];
    const Landmark::Template* t = l.template_for(c);
    if (!t || fi < 0 || f.patches.rows <= fi) continue;
    const auto& kp = f.keypoints[size_t(fi)].pt;
    const Eigen::Vector2d start(kp.x, kp.y);
    const auto A = usable_warp(l, *t, c, f, M);
    if (!A) continue;
    const uint8_t* patch = f.patches.ptr(fi);
    if (!A->isIdentity()) {
      extract_warped_patch(f.image, start, *A, patch_geometry_, warped.data());
      patch = warped.data();
    }
    const PatchAlignment a = align_template(t->pixels.data(), patch, patch_geometry_,
                                            config_.pose.patch_min_zncc, config_.pose.patch_max_sigma_px);
    if (!a.ok) continue;
    place_aligned(c, start, *t, a, corr[k], *A);
  }
}

std::optional<Eigen::Matrix2d> Tracker::usable_warp(const Landmark& l, const Landmark::Template& t, int camera,
                                                    const FrameFeatures& f, const Eigen::Isometry3d& M) const {
  const double angle = t.q_M.angularDistance(Eigen::Quaterniond(M.linear())) * 180.0 / M_PI;
  if (config_.pose.patch_warp && warp_this_set_ && !f.image.empty() && patch_geometry_.blur_sigma == 0 &&
      angle <= config_.pose.patch_warp_max_rotation_deg)
    if (auto A = template_warp(l, t, camera, M)) return A;
  // Unwarped, beyond a few degrees the template's perspective no longer matches: translation-only
  // alignment would be biased, the detector is not.
  if (angle > config_.pose.patch_max_rotation_deg) return std::nullopt;
  return Eigen::Matrix2d::Identity();
}

std::optional<Eigen::Matrix2d> Tracker::template_warp(const Landmark& l, const Landmark::Template& t, int camera,
                                                      const Eigen::Isometry3d& M) const {
  if (l.normal_support == 0) return std::nullopt;
  const auto& cam = rig_.cameras[size_t(camera)];
  const auto& pc = cameras_[size_t(camera)];
  Eigen::Isometry3d M0 = Eigen::Isometry3d::Identity();
  M0.linear() = t.q_M.toRotationMatrix();
  M0.translation() = t.t_M;
  // The landmark's tangent plane where the template was taken (rig frame), facing the camera.
  const Eigen::Vector3d X0 = M0 * l.X_ref, C = pc.center_rig;
  Eigen::Vector3d n0 = M0.linear() * l.normal_ref;
  const Eigen::Vector3d to_cam = (C - X0).normalized();
  if (n0.dot(to_cam) < 0) n0 = -n0;
  if (n0.dot(to_cam) < kWarpMinCosine) return std::nullopt;  // seen edge-on then
  const Eigen::Vector3d p0 = pc.to_cam(X0);
  if (p0.z() <= 1e-6) return std::nullopt;
  // The template's centre: its keypoint, the landmark's projection less the template offset.
  const Eigen::Vector2d centre0 = cam.ideal_pixel_to_pixel(pc.project(p0) - t.offset_px);
  const Eigen::Isometry3d motion = M * M0.inverse();  // template time -> now, rig frame
  Eigen::Vector2d now[3];
  constexpr double h = 2.0;  // px: finite-difference step on the template's grid
  const Eigen::Vector2d step[3] = {{0, 0}, {h, 0}, {0, h}};
  for (int k = 0; k < 3; ++k) {
    const Eigen::Vector2d xn = cam.pixel_to_normalized(centre0 + step[k]);
    const Eigen::Vector3d dir = cam.T_rig_cam.linear() * Eigen::Vector3d(xn.x(), xn.y(), 1.0);
    const double denom = n0.dot(dir);
    if (std::abs(denom) < 1e-9) return std::nullopt;
    const Eigen::Vector3d X = C + dir * (n0.dot(X0 - C) / denom);
    const Eigen::Vector3d p = pc.to_cam(motion * X);  // the pinhole's precomputed pose, no inverse per point
    if (p.z() <= 1e-6) return std::nullopt;
    now[k] = cam.ideal_pixel_to_pixel(pc.project(p));
  }
  Eigen::Matrix2d A;
  A.col(0) = (now[1] - now[0]) / h;
  A.col(1) = (now[2] - now[0]) / h;
  // The surface turned far from the template's view of it (foreshortened, mirrored) or the
  // normal is off: the detector position is the safer observation.
  const double det = A.determinant();
  if (!A.allFinite() || det < 0.5 || det > 2.0) return std::nullopt;
  return A;
}

double Tracker::observation_weight(const Landmark& l, double w) const {
  const double k = config_.pose.placement_uncertainty;
  // Not while part of the map moves against the head: the landmarks added around it are then
  // the rigid support, whatever pose they were placed at.
  if (k > 0 && l.placement_var_px2 > 0 && warp_this_set_) {
    // Its own variance s_det^2 / w plus the placement's.
    const double s_det = config_.pose.detector_sigma_px;
    w /= 1.0 + w * k * l.placement_var_px2 / (s_det * s_det);
  }
  return w;
}

double Tracker::placement_variance_px2(const Track& t, const estimation::Matrix6d& covariance,
                                       const Eigen::Vector3d& pivot_rig) const {
  // The left perturbation [omega; v] about the pivot moves the point by omega x (X - pivot) + v.
  Eigen::Matrix<double, 3, 6> J3;
  J3.leftCols<3>() = -estimation::skew(t.X_rig - pivot_rig);
  J3.rightCols<3>().setIdentity();
  const Eigen::Matrix3d S = J3 * covariance * J3.transpose();
  double var = 0;
  for (int v = 0; v < t.num_views; ++v) {
    const auto& pc = cameras_[size_t(t.camera[size_t(v)])];
    const Eigen::Vector3d P = pc.to_cam(t.X_rig);
    if (P.z() <= 1e-6) continue;
    const Eigen::Matrix<double, 2, 3> J = pc.pixel_jacobian_rig(P);
    var += 0.5 * (J * S * J.transpose()).trace();
  }
  return t.num_views > 0 ? var / t.num_views : 0;
}

void Tracker::place_aligned(int camera, const Eigen::Vector2d& start_px, const Landmark::Template& t,
                            const PatchAlignment& a, estimation::Correspondence& c,
                            const Eigen::Matrix2d& A) const {
  const auto& cam = rig_.cameras[size_t(camera)];
  c.aligned_px = start_px + A * a.offset;
  c.ideal_px = cam.normalized_to_ideal_pixel(cam.pixel_to_normalized(c.aligned_px)) + A * t.offset_px;
  c.weight = 1.0;
  // Weighted against detector positions (weight 1) by the alignment's predicted variance, with
  // a floor for what it cannot see (perspective change within the template, calibration).
  if (config_.pose.weight_observations) {
    const double s_det = config_.pose.detector_sigma_px;
    const double sigma = a.sigma_px * (A.isIdentity() ? 1.0 : A.operatorNorm());  // template px -> image px
    double var = sigma * sigma + kTemplateSigmaFloorPx * kTemplateSigmaFloorPx;
    // Once its alignments have been seen in a few solved frames, a template is weighted no
    // more than their measured scatter allows: a quarter of the mean squared residual (half the
    // per-axis variance: the residual also holds the reference's and the pose's errors). Measured
    // on the mri2 bare forehead, z-steps / rotation steps: the full per-axis variance 0.113 /
    // 0.505 mm, a quarter 0.104 / 0.404, none 0.127 / 0.401.
    if (config_.pose.measured_template_precision && t.residuals >= kTemplateResidualMinFrames)
      var = std::max(var, 0.25 * t.residual_px2);
    c.weight *= s_det * s_det / var;
  }
  c.weight = observation_weight(db_[size_t(c.landmark_id)], c.weight);
}

int Tracker::track_templates(int64_t seen_since_frame, const std::vector<FrameFeatures>& features,
                             const Eigen::Isometry3d& M,
                             std::vector<estimation::Correspondence>& corr,
                             std::vector<std::array<int, 2>>& corr_feature) const {
  if (!config_.pose.patch_refinement || !config_.pose.template_tracking) return 0;
  const size_t n_cam = features.size();
  std::vector<uint8_t> observed(db_.size() * n_cam, 0);
  for (const auto& c : corr) observed[size_t(c.landmark_id) * n_cam + size_t(c.camera)] = 1;
  const double margin = 0.5 * patch_geometry_.patch_size() + 2.0;
  struct Candidate {
    int landmark;
    const Landmark::Template* t;
    Eigen::Matrix2d A;  // template -> image warp (identity: unwarped)
  };
  int added = 0;
  for (size_t c = 0; c < n_cam; ++c) {
    if (features[c].image.empty()) continue;
    const auto& pc = cameras_[c];
    const auto& cam = rig_.cameras[c];
    std::vector<cv::Point2f> points;
    std::vector<Candidate> cands;
    for (size_t li = 0; li < db_.size(); ++li) {
      const Landmark& l = db_[li];
      if (!l.alive || observed[li * n_cam + c]) continue;
      const Landmark::Template* t = l.template_for(static_cast<int>(c));
      if (!t || t->last_frame < seen_since_frame) continue;
      const auto A = usable_warp(l, *t, static_cast<int>(c), features[c], M);
      if (!A) continue;
      const Eigen::Vector3d p = pc.to_cam(M * l.X_ref);
      if (p.z() <= 1e-6) continue;
      // Where the keypoint the template was cut around should be now, in the image.
      const Eigen::Vector2d px = cam.ideal_pixel_to_pixel(pc.project(p) - *A * t->offset_px);
      if (!cam.in_image(px, margin)) continue;
      points.emplace_back(static_cast<float>(px.x()), static_cast<float>(px.y()));
      cands.push_back({static_cast<int>(li), t, *A});
    }
    if (points.empty()) continue;
    // Each candidate's patch sampled once: plainly, or through its warp.
    std::vector<cv::Point2f> plain_points;
    for (size_t k = 0; k < cands.size(); ++k)
      if (cands[k].A.isIdentity()) plain_points.push_back(points[k]);
    const int P = patch_geometry_.patch_size();
    cv::Mat plain, warped(static_cast<int>(cands.size() - plain_points.size()), P * P, CV_8U);
    extract_patches(features[c].image, plain_points, patch_geometry_, plain);
    std::vector<const uint8_t*> patch_of(cands.size());
    for (int k = 0, p = 0, w = 0; k < static_cast<int>(cands.size()); ++k) {
      if (cands[size_t(k)].A.isIdentity()) {
        patch_of[size_t(k)] = plain.ptr(p++);
        continue;
      }
      uint8_t* out = warped.ptr(w++);
      extract_warped_patch(features[c].image, Eigen::Vector2d(points[size_t(k)].x, points[size_t(k)].y),
                           cands[size_t(k)].A, patch_geometry_, out);
      patch_of[size_t(k)] = out;
    }
    for (size_t k = 0; k < cands.size(); ++k) {
      const PatchAlignment a = align_template(cands[k].t->pixels.data(), patch_of[k],
                                              patch_geometry_, config_.pose.template_tracking_min_zncc,
                                              config_.pose.patch_max_sigma_px);
      if (!a.ok) continue;
      estimation::Correspondence cr;
      cr.camera = static_cast<int>(c);
      cr.landmark_id = cands[k].landmark;
      cr.X_ref_rig = db_[size_t(cands[k].landmark)].X_ref;
      place_aligned(static_cast<int>(c), Eigen::Vector2d(points[k].x, points[k].y), *cands[k].t, a, cr, cands[k].A);
      corr.push_back(cr);
      corr_feature.push_back({static_cast<int>(c), -1});
      ++added;
    }
  }
  return added;
}

Result<void> Tracker::load_database(const std::filesystem::path& file) {
  auto db = LandmarkDatabase::load(file);
  if (!db) return db.error();
  // Descriptors of another length (another detector) cannot be matched against this one's.
  if (db->dims() != db_.dims())
    return make_error(file.string() + ": landmark descriptors have " + std::to_string(db->dims()) +
                      " values, this detector's " + std::to_string(db_.dims()));
  // Templates cut with another patch radius, or for a camera this rig does not have, are
  // dropped: those landmarks take new ones from their first matches, as in a version-1 map.
  const size_t template_pixels = size_t(patch_geometry_.template_size()) * size_t(patch_geometry_.template_size());
  for (size_t i = 0; i < db->size(); ++i)
    std::erase_if((*db)[i].templates, [&](const Landmark::Template& t) {
      return t.pixels.size() != template_pixels || size_t(t.camera) >= rig_.cameras.size();
    });
  std::lock_guard lock(db_mutex_);
  db_ = std::move(*db);
  refiner_.clear();
  map_origin_frame_ = -1;
  keyframe_poses_.clear();
  reference_sum_.clear();  // a loaded map is its own reference: no mean of this session's sets
  reference_count_ = 0;
  static_scene_.clear();
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  for (const auto& l : db_.landmarks()) sum += l.X_ref;
  if (db_.size() > 0) map_centroid_ref_ = sum / double(db_.size());
  normals_fitted_for_ = {0, 0};
  update_normals();
  reset_tracking_locked();
  ++reference_id_;
  return {};
}

void Tracker::reset_tracking() {
  std::lock_guard lock(db_mutex_);
  reset_tracking_locked();
}

void Tracker::reset_tracking_locked() {
  history_.clear();
  recent_inliers_.clear();
  last_good_set_ = -1;
  nonrigid_regions_.clear();
  relocalise_next_ = false;  // no last pose to track on from anyway
}

std::optional<Eigen::Isometry3d> Tracker::predict(int64_t t_ns) const {
  if (history_.empty()) return std::nullopt;
  const History& b = history_.back();
  // A velocity through a suspect pose is no velocity: after a wrong suspect pose (a fast
  // leave-pair transit, 10 mm off) the next ok one gave a prediction far away, and a few matches
  // near it agreed on a pose 9.8 mm off, flagged ok (pet4 laser 300 frames with events, seed 7).
  // The last pose then, with the wide window of an unknown velocity.
  if (!velocity_trusted()) return b.M;
  return extrapolate(double(t_ns) * 1e-9);
}

Eigen::Isometry3d Tracker::extrapolate(double t_s) const {
  const History& a = history_[history_.size() - 2];
  const History& b = history_.back();
  // Constant velocity on SE(3), measured at the map's centre (estimation::predict caps it).
  estimation::PredictorOptions o;
  o.pivot_rig = b.M * map_centroid_ref_;
  return estimation::predict(a.M, double(a.t_ns) * 1e-9, b.M, double(b.t_ns) * 1e-9, t_s, o);
}

void Tracker::remember_pose(int64_t t_ns, const Eigen::Isometry3d& M, bool ok) {
  last_M_ = M;
  last_good_set_ = decided_sets_;
  history_.push_back({t_ns, M, ok});
  if (history_.size() > 2) history_.erase(history_.begin());
}

namespace {
// A template-only solve (detector.interval) stands when it keeps this fraction of the inliers
// of the recent frames; with fewer, templates were lost (fast motion, a turn beyond
// pose.patch_max_rotation_deg, occlusion) and the frame is detected after all.
constexpr double kTemplateOnlyMinSupport = 0.6;
// ... and only this soon after the last solved set, for the constant-velocity prediction to
// hold. The daemon drops the sets that queue up behind a slow one (pipeline.latest_frame_wins):
// ~15 at 60 Hz behind a 250 ms detection on 2 cores; the support gate judges the rest.
constexpr int64_t kTemplateOnlyMaxGapNs = 1'000'000'000;
}  // namespace

bool Tracker::track_by_templates(int64_t seen_since_frame, int64_t t_ns, const std::vector<FrameFeatures>& features,
                                 std::vector<estimation::Correspondence>& corr,
                                 std::vector<std::array<int, 2>>& corr_feature, estimation::PoseSolution& sol) {
  // Only on a steady track: the last set solved recently, a velocity known, no region out of the
  // solve for non-rigid motion (that needs the keypoint matches' rematching).
  if (db_.alive_count() == 0 || !velocity_trusted() || t_ns - history_.back().t_ns > kTemplateOnlyMaxGapNs ||
      !nonrigid_regions_.empty() || recent_inliers_.size() < 3)
    return false;
  const auto start = predict(t_ns);
  if (!start) return false;
  corr.clear();
  corr_feature.clear();
  if (track_templates(seen_since_frame, features, *start, corr, corr_feature) < config_.pose.min_inliers)
    return false;
  estimation::PoseSolverOptions opts = solver_options();
  opts.weighted_huber_px = config_.pose.weighted_huber_px;  // as for tracked templates on full frames
  estimation::solve_pose(cameras_, corr, *start, opts, workspace_, sol);
  if (!sol.ok()) return false;
  const double typical = median_recent_inliers();
  const double outliers = 1.0 - double(sol.num_inliers) / double(std::max<size_t>(1, corr.size()));
  return sol.num_inliers >= config_.pose.min_inliers && sol.num_inliers >= kTemplateOnlyMinSupport * typical &&
         outliers < config_.pose.region_trigger_outlier_fraction && sol.rms_px <= config_.pose.max_rms_px &&
         !sol.ill_conditioned && !sol.insufficient_points;
}

int Tracker::median_recent_inliers() const {
  if (recent_inliers_.empty()) return 0;
  std::vector<int> recent(recent_inliers_.begin(), recent_inliers_.end());
  std::nth_element(recent.begin(), recent.begin() + long(recent.size() / 2), recent.end());
  return recent[recent.size() / 2];
}

int Tracker::typical_inliers() const { return recent_inliers_.size() < 5 ? 0 : median_recent_inliers(); }

estimation::PoseSolverOptions Tracker::solver_options() const {
  estimation::PoseSolverOptions o;
  o.max_iterations = config_.pose.iterations;
  o.absolute_from_iteration = config_.pose.absolute_from_iteration;
  o.z_threshold = config_.pose.zscore_threshold;
  o.absolute_threshold_px = config_.pose.absolute_threshold_px;
  o.min_inliers = config_.pose.min_inliers;
  o.max_condition_number = config_.pose.max_condition;
  return o;
}

void Tracker::guided_match(const std::vector<FrameFeatures>& features, const Eigen::Isometry3d& M,
                           double radius_px, std::vector<estimation::Correspondence>& corr,
                           std::vector<std::array<int, 2>>& corr_feature) const {
  corr.clear();
  corr_feature.clear();
  const float max_d2 = static_cast<float>(config_.database.max_descriptor_distance *
                                          config_.database.max_descriptor_distance);
  const float ratio2 = static_cast<float>(config_.database.ratio * config_.database.ratio);
  struct Claim {
    int landmark, feature;
  };
  for (size_t c = 0; c < features.size(); ++c) {
    const FrameFeatures& f = features[c];
    if (f.size() == 0) continue;
    FeatureGrid grid;
    const auto& pc = cameras_[c];
    grid.build(f.ideal_px, pc.width, pc.height, static_cast<int>(std::max(8.0, radius_px)));
    std::vector<Claim> claims;
    std::vector<int> claim_count(f.size(), 0);
    for (size_t li = 0; li < db_.size(); ++li) {
      const Landmark& l = db_[li];
      if (!l.alive) continue;
      const Eigen::Vector3d p_cam = pc.to_cam(M * l.X_ref);
      if (p_cam.z() <= 1e-6) continue;
      const Eigen::Vector2d px = pc.project(p_cam);
      if (px.x() < -radius_px || px.y() < -radius_px || px.x() > pc.width + radius_px ||
          px.y() > pc.height + radius_px)
        continue;
      float best = max_d2 * 4, second = max_d2 * 4;
      int arg = -1;
      grid.for_each_near(px, radius_px, [&](int idx) {
        const float d = db_.min_distance2(static_cast<int>(li), f.descriptors.ptr<float>(idx));
        if (d < best) {
          second = best;
          best = d;
          arg = idx;
        } else if (d < second) {
          second = d;
        }
      });
      if (arg < 0 || best > max_d2) continue;
      if (!(best < ratio2 * second)) continue;
      claims.push_back({static_cast<int>(li), arg});
      ++claim_count[size_t(arg)];
    }
    for (const auto& cl : claims) {
      // Multiple-match filter (Kyme 2020 §2.A a): an image feature claimed by several landmarks
      // is ambiguous; none of the claims is used.
      if (claim_count[size_t(cl.feature)] > 1) continue;
      corr.push_back({static_cast<int>(c), f.ideal_px[size_t(cl.feature)],
                      db_[size_t(cl.landmark)].X_ref, cl.landmark, observation_weight(db_[size_t(cl.landmark)], 1.0)});
      corr_feature.push_back({static_cast<int>(c), cl.feature});
    }
  }
}

std::optional<Eigen::Isometry3d> Tracker::relocalise(const std::vector<FrameFeatures>& features) {
  std::vector<estimation::Correspondence> corr;
  const float max_d2 = static_cast<float>(config_.database.max_descriptor_distance *
                                          config_.database.max_descriptor_distance);
  const float ratio2 = static_cast<float>(config_.database.ratio * config_.database.ratio);
  std::vector<std::array<LandmarkDatabase::Neighbour, 2>> nn;
  for (size_t c = 0; c < features.size(); ++c) {
    if (features[c].size() == 0) continue;
    db_.knn2(features[c].descriptors, nn);
    for (size_t i = 0; i < nn.size(); ++i) {
      const auto& n0 = nn[i][0];
      const auto& n1 = nn[i][1];
      if (n0.landmark < 0 || n0.distance2 > max_d2) continue;
      if (n1.landmark >= 0 && !(n0.distance2 < ratio2 * n1.distance2)) continue;
      corr.push_back({static_cast<int>(c), features[c].ideal_px[i], db_[size_t(n0.landmark)].X_ref,
                      n0.landmark});
    }
  }
  if (corr.size() < 6) return std::nullopt;
  estimation::PnpRansacOptions o;
  o.threshold_px = config_.pose.ransac_threshold_px;
  o.max_iterations = config_.pose.ransac_iterations;
  o.min_inliers = config_.pose.min_inliers;
  const auto r = estimation::ransac_pnp(cameras_, corr, o, history_.empty()
                                                                ? std::nullopt
                                                                : std::optional(last_M_));
  if (!r.ok()) return std::nullopt;
  return r.M;
}

namespace {
constexpr double kSurfaceMaxCondition = 1e4;  // of the scaled ICP normal equations
constexpr double kSurfaceMaxMoveMm = 6;  // from its start, at the map's centre
}  // namespace

std::optional<Tracker::SurfacePose> Tracker::register_surface(const std::vector<Track>& tracks, int64_t t_ns) const {
  if (history_.empty() || tracks.empty()) return std::nullopt;
  std::vector<Eigen::Vector3d> points, data;
  points.reserve(db_.alive_count());
  for (const auto& l : db_.landmarks())
    if (l.alive && l.X_ref.allFinite()) points.push_back(l.X_ref);
  data.reserve(tracks.size());
  for (const auto& t : tracks) data.push_back(t.X_rig);
  // Starts along the last velocity, scaled: the sets that need this are those of a fast turn
  // speeding up or slowing down, where a constant velocity misses by 5-15 mm (pet4 leave-pair).
  // The start whose registration puts the most points on the map's surface wins.
  std::vector<Eigen::Isometry3d> starts{history_.back().M};
  if (history_.size() >= 2) {
    const int64_t t_b = history_.back().t_ns;
    for (const double k : {0.5, 1.0, 1.5, 2.0})
      starts.push_back(extrapolate(double(t_b) * 1e-9 + k * double(t_ns - t_b) * 1e-9));
  }
  estimation::SurfaceModel model(points);  // one tree and one set of normals for every start
  std::optional<SurfacePose> best;
  for (const auto& start : starts) {
    const auto r = model.align(data, start);
    // Accepted only when many of the points near the map lie on it (a pose slid along the skin
    // or caught on background leaves most of them off the surface) and the surface's shape holds
    // all six directions (a symmetric patch can turn about its axis unseen; pet4 faces: 3-13).
    if (!r.converged || r.condition > kSurfaceMaxCondition || r.inliers < config_.pose.surface_min_inliers ||
        double(r.inliers) < config_.pose.surface_min_inlier_fraction * double(r.candidates))
      continue;
    // Far from where it started, the registration has slid along the skin more often than not:
    // the first set out of a hold (pet4 laser with events, seed 6, set 244), 10 mm from its
    // start, was 4.7 mm off on the brain, where those within a few mm of theirs are 1.6-2.1 mm.
    const PoseDifference moved = pose_difference(r.M, start);
    if (moved.shift_mm > kSurfaceMaxMoveMm) continue;
    if (!best || r.inliers > best->inliers) best = SurfacePose{r.M, moved, r.inliers, r.candidates};
  }
  return best;
}

bool Tracker::in_volume(const Eigen::Vector3d& X_rig, const Eigen::Isometry3d& M) const {
  const auto& mode = config_.masks.volume;
  if (mode == "none" || !volume_center_rig_) return true;
  const double r = volume_radius_m_;
  if (mode == "sphere" || db_.alive_count() == 0) return (X_rig - *volume_center_rig_).norm() <= r;
  // Auto, once the map exists: around the map's centre, and not far in front of it (the
  // first frame's share of this test is in initialise_map).
  const Eigen::Vector3d d = X_rig - M * map_centroid_ref_;
  return d.norm() <= r && d.dot(volume_view_dir_) >= -volume_near_m_;
}

std::function<bool(const Eigen::Vector3d&)> Tracker::in_reference_volume() const {
  return [this](const Eigen::Vector3d& X_rig) { return in_volume(X_rig, Eigen::Isometry3d::Identity()); };
}

namespace {
// Cell of the map a reference-frame point falls in (non-rigid regions), as one integer.
int64_t region_key(const Eigen::Vector3d& X, double cell) {
  const auto q = [&](double v) { return static_cast<int64_t>(std::floor(v / cell)) & 0x1fffff; };
  return (q(X.x()) << 42) | (q(X.y()) << 21) | q(X.z());
}

cv::Mat track_descriptors(const Track& t, const std::vector<FrameFeatures>& features) {
  cv::Mat rows;
  for (int v = 0; v < t.num_views; ++v)
    rows.push_back(features[size_t(t.camera[size_t(v)])].descriptors.row(t.feature[size_t(v)]));
  return rows;
}
}  // namespace

void Tracker::add_landmark(const Track& t, const Eigen::Vector3d& X_ref,
                           const std::vector<FrameFeatures>& features, const Eigen::Isometry3d& M,
                           int64_t frame, double placement_var_px2) {
  // Seen now at t.X_rig, its static-scene hypothesis; each view's patch becomes its template.
  const int li = db_.add(X_ref, track_descriptors(t, features), static_cast<int>(frame), t.X_rig);
  db_[size_t(li)].placement_var_px2 = placement_var_px2;
  refiner_.added(db_[size_t(li)].id);
  for (int v = 0; v < t.num_views; ++v) {
    const int c = t.camera[size_t(v)];
    add_template(db_[size_t(li)], c, features[size_t(c)], t.feature[size_t(v)], M);
    if (Landmark::Template* tp = db_[size_t(li)].template_for(c)) tp->last_frame = frame;
    // Where later observations place it: its projection here (a template's offset makes its
    // aligned observations agree with that, not with this keypoint), at a detector's weight.
    const Eigen::Vector3d p = cameras_[size_t(c)].to_cam(M * X_ref);
    if (p.z() > 1e-9) refiner_.observe(db_[size_t(li)].id, c, cameras_[size_t(c)].project(p), 1.0);
  }
}

void Tracker::initialise_map(int64_t frame, const std::vector<FrameFeatures>& features,
                             const std::vector<Track>& tracks, FrameResult& result) {
  std::vector<const Track*> keep;
  for (const auto& t : tracks)
    if (in_volume(t.X_rig, Eigen::Isometry3d::Identity())) keep.push_back(&t);
  // The near limit of the auto volume, taken from the median depth of what the views see: the
  // point they converge on may lie on the face (mri2) or deep inside the head (pet4, 7-9 cm
  // behind the face), while the coil is a minority a few cm in front of the skin.
  if (config_.masks.volume == "auto" && volume_center_rig_ && std::isfinite(volume_near_m_) &&
      !keep.empty()) {
    std::vector<double> depth;
    for (const Track* t : keep) depth.push_back((t->X_rig - *volume_center_rig_).dot(volume_view_dir_));
    const double limit = estimation::median(depth) - volume_near_m_;
    std::vector<const Track*> near_kept;
    for (size_t k = 0; k < keep.size(); ++k)
      if (depth[k] >= limit) near_kept.push_back(keep[k]);
    keep = std::move(near_kept);
  }
  if (static_cast<int>(keep.size()) < config_.pose.min_inliers) return;  // stays lost
  refiner_.begin_set(frame, Eigen::Isometry3d::Identity(), true);
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  for (const Track* t : keep) {
    add_landmark(*t, t->X_rig, features, Eigen::Isometry3d::Identity(), frame);
    sum += t->X_rig;
  }
  map_centroid_ref_ = sum / double(keep.size());
  update_normals();
  result.new_landmarks = static_cast<int>(keep.size());
  result.record.flags |= kFlagReferenceSet;
  result.record.status = PoseStatus::ok;
  result.record.landmarks = static_cast<int>(keep.size());
  result.record.inliers = static_cast<int>(keep.size());
}

void Tracker::average_reference(const std::vector<FrameFeatures>& features, const Eigen::Isometry3d& M,
                                bool ok, std::vector<cv::Mat>& rebuild, int& sets) {
  rebuild.clear();
  sets = 0;
  if (reference_count_ == 0) return;
  bool still = ok && features.size() == reference_sum_.size();
  for (size_t c = 0; still && c < features.size(); ++c) {
    const cv::Mat& image = features[c].image;
    still = !image.empty() && image.type() == CV_8U && image.size() == reference_sum_[c].size();
  }
  // Still: no landmark of the map moved more than reference_still_mm under this set's pose.
  for (size_t li = 0; still && li < db_.size(); ++li) {
    const Landmark& l = db_[li];
    if (l.alive && (M * l.X_ref - l.X_ref).norm() * 1e3 > config_.database.reference_still_mm) still = false;
  }
  if (still) {
    for (size_t c = 0; c < features.size(); ++c) cv::accumulate(features[c].image, reference_sum_[c]);
    if (++reference_count_ < config_.database.reference_frames) return;
  }
  // From one set alone the mean is that set's image: worth a rebuild only for guided stereo,
  // which the first set left to it (estimate_pose).
  if (reference_count_ >= 2 || (reference_count_ == 1 && guided_stereo_.enabled())) {
    sets = reference_count_;
    rebuild.resize(reference_sum_.size());
    for (size_t c = 0; c < reference_sum_.size(); ++c)
      reference_sum_[c].convertTo(rebuild[c], CV_8U, 1.0 / reference_count_);
  }
  reference_sum_.clear();
  reference_count_ = 0;
}

void Tracker::detect_reference(const std::vector<cv::Mat>& images, std::vector<FrameFeatures>& features,
                               std::vector<Track>& tracks) {
  const size_t n = rig_.cameras.size();
  features.assign(n, FrameFeatures{});
  tracks.clear();
  if (images.size() != n) return;
  while (reference_detectors_.size() < n) reference_detectors_.push_back(make_detector(config_.detector));
  for (size_t c = 0; c < n; ++c)
    if (!images[c].empty()) detect_with(*reference_detectors_[c], static_cast<int>(c), images[c], features[c]);
  CrossViewStats stats;
  cross_view_.match(features, tracks, stats);
  guided_stereo_.densify(features, tracks, patch_geometry_, in_reference_volume());  // a map is built from these
}

int Tracker::rebuild_reference(int64_t frame, const std::vector<FrameFeatures>& features,
                               const std::vector<Track>& tracks, int sets) {
  // The reference pose stays: the head held still over the mean, so the new map is the old one
  // with less noise in its positions and templates. Only a richer map replaces the old one: where
  // the mean image gives no more landmarks than frame 0 and the still sets since added (pet4:
  // textured faces among clutter, 38-63 landmarks against 74-116), a smaller map of the same views
  // would only have fewer to match (measured: pet4 laser 300 frames, seeds 6 / 7, 0.83 / 0.97 mm
  // against 0.42 / 0.63 mm); on the mri2 forehead it gives 82-110 against 48-66.
  LandmarkDatabase old = std::move(db_);
  MapRefiner old_refiner = refiner_;
  const Eigen::Vector3d old_centroid = map_centroid_ref_;
  const auto old_normals = normals_fitted_for_;
  db_ = LandmarkDatabase(old.dims());
  normals_fitted_for_ = {0, 0};
  FrameResult r;
  initialise_map(frame, features, tracks, r);
  if (r.record.status != PoseStatus::ok || db_.alive_count() <= old.alive_count()) {
    db_ = std::move(old);
    refiner_ = std::move(old_refiner);
    map_centroid_ref_ = old_centroid;
    normals_fitted_for_ = old_normals;
    return 0;
  }
  // Each template is the mean of that many sets' patches already: later patches average into it
  // with their due weight (average_template).
  const int frames = std::clamp(sets, 1, config_.pose.template_average_frames);
  // The daemon applies a rebuild a few sets after the one that asked for it (detecting in the
  // mean images takes longer than a set): its templates count as seen in the newest set decided,
  // so the next set continues them. Left at the asking set, they were too old to be tracked, and
  // the set after the rebuild matched ~1/3 of the map (mri2 clinical at camera pace, guided
  // stereo off / on: 146 -> 83, 371 -> 111 inliers, against 233 / 717 offline).
  const int64_t seen = decided_frames_.empty() ? frame : std::max(frame, decided_frames_.back());
  for (size_t li = 0; li < db_.size(); ++li)
    for (auto& t : db_[li].templates) {
      t.frames = frames;
      t.last_frame = std::max(t.last_frame, seen);
    }
  ++map_epoch_;
  keyframe_poses_ = {Eigen::Isometry3d::Identity()};
  return r.new_landmarks;
}

bool Tracker::is_keyframe(const Eigen::Isometry3d& M) const {
  // New landmarks only from views the map does not cover yet (keyframes, as PTAM and ORB-SLAM
  // map): each one is placed with its set's pose error, which its later observations then pull
  // every pose towards, so a map grown from every set drifts along the pose's weakest direction
  // (mri2: rotation about the forehead patch). At 2 deg / 2 mm, mri2 seeds 41-50 medians:
  // clinical 0.154 -> 0.140 mm, translation steps 0.253 -> 0.197, rotation steps 0.268 -> 0.246.
  // Off by default: pet4's laser run with events gets worse (seeds 6 / 7: 0.42 / 0.72 -> 0.70 /
  // 0.94 mm, most of it in the eyebrow raise), and so does a thin map (mri2 bare clinical seed
  // 1: 0.095 -> 0.134 mm), whose extra landmarks cut noise more than they add drift.
  const auto& dbc = config_.database;
  for (const Eigen::Isometry3d& K : keyframe_poses_) {
    const PoseDifference d = pose_difference(M, K);
    if ((dbc.keyframe_rotation_deg <= 0 || d.rotation_deg <= dbc.keyframe_rotation_deg) &&
        (dbc.keyframe_translation_mm <= 0 || d.shift_mm <= dbc.keyframe_translation_mm))
      return false;  // near this one
  }
  return true;
}

Tracker::PoseDifference Tracker::pose_difference(const Eigen::Isometry3d& A, const Eigen::Isometry3d& B) const {
  const Eigen::Isometry3d delta = A * B.inverse();
  return {rotation_angle(delta.linear()) * 180.0 / M_PI,
          ((A * map_centroid_ref_) - (B * map_centroid_ref_)).norm() * 1e3};
}

int Tracker::update_map(int64_t frame, const std::vector<FrameFeatures>& features,
                        const std::vector<Track>& tracks, const Eigen::Isometry3d& M,
                        const estimation::Matrix6d& covariance, const Eigen::Vector3d& pivot_rig,
                        const std::vector<estimation::Correspondence>& corr,
                        const std::vector<std::array<int, 2>>& corr_feature,
                        const std::vector<std::uint8_t>& inliers) {
  const auto& dbc = config_.database;
  int added = 0;
  const Eigen::Isometry3d M_inv = M.inverse();
  // Which track each (camera, feature) belongs to.
  std::vector<std::vector<int>> track_of(features.size());
  for (size_t c = 0; c < features.size(); ++c) track_of[c].assign(features[c].size(), -1);
  for (size_t t = 0; t < tracks.size(); ++t)
    for (int v = 0; v < tracks[t].num_views; ++v)
      track_of[size_t(tracks[t].camera[size_t(v)])][size_t(tracks[t].feature[size_t(v)])] =
          static_cast<int>(t);

  refiner_.begin_set(frame, M, false);
  std::vector<uint8_t> track_matched(tracks.size(), 0);
  std::vector<uint8_t> counted(db_.size(), 0);
  for (size_t k = 0; k < corr.size(); ++k) {
    const int li = corr[k].landmark_id;
    if (li < 0 || size_t(li) >= db_.size() || !db_[size_t(li)].alive) continue;  // gone meanwhile
    Landmark& l = db_[size_t(li)];
    const auto [c, f] = corr_feature[k];
    const int t = f >= 0 ? track_of[size_t(c)][size_t(f)] : -1;  // f < 0: template-tracked
    if (t >= 0) track_matched[size_t(t)] = 1;
    if (!counted[size_t(li)]) {
      counted[size_t(li)] = 1;
      ++l.matched;
      l.last_matched_frame = static_cast<int>(frame);
    }
    const auto& pc = cameras_[size_t(c)];
    const Eigen::Vector3d p_head = pc.to_cam(M * l.X_ref);  // where the head took it
    // Static-scene test: does the observation fit the landmark left where it was first seen
    // better than moved with the head? Decided only once the two predictions are well apart.
    if (!l.has_static_ref) {
      l.X_static_rig = M * l.X_ref;
      l.has_static_ref = true;
    } else {
      const Eigen::Vector3d p_static = pc.to_cam(l.X_static_rig);
      if (p_head.z() > 1e-6 && p_static.z() > 1e-6) {
        const Eigen::Vector2d u_head = pc.project(p_head), u_static = pc.project(p_static);
        if ((u_head - u_static).norm() > 1.5) {
          const double e_static = (corr[k].ideal_px - u_static).norm();
          const double e_head = (corr[k].ideal_px - u_head).norm();
          if (e_static < e_head) {
            ++l.static_votes;
            // Decisive: where it was, and well away from where the head took it.
            if (e_static < 1.0 && e_head > 3.0) l.static_votes = std::max(l.static_votes, l.moving_votes + 2);
          } else {
            ++l.moving_votes;
          }
        }
      }
    }
    if (!inliers[k]) continue;
    refiner_.observe(l.id, c, corr[k].ideal_px, corr[k].weight);
    add_template(l, c, features[size_t(c)], f, M);
    if (Landmark::Template* tp = l.template_for(c)) {
      tp->last_frame = frame;
      if (corr[k].aligned_px.allFinite()) {
        // Its measured scatter (place_aligned), then this patch into its mean.
        if (p_head.z() > 1e-6) {
          const double r2 = (pc.project(p_head) - corr[k].ideal_px).squaredNorm();
          tp->residual_px2 += (r2 - tp->residual_px2) / std::min(tp->residuals + 1, kTemplateResidualFrames);
          ++tp->residuals;
        }
        average_template(l, c, features[size_t(c)], corr[k].aligned_px, M);
      }
    }
    if (counted[size_t(li)] == 1) {
      counted[size_t(li)] = 2;
      ++l.inliers;
      // Auto-update (Kyme 2018 §2.3.3.2): refresh the position from this frame's
      // triangulation, as a running mean that keeps following slow changes.
      // Not for a landmark placed by its templates: their centres and its position come from
      // the same detections and agree, while a refresh would move it with this frame's pose
      // error (measured while developing it: pet4 clinical 20 frames 0.08 mm with the refresh,
      // 0.05 mm without; mri2 translation steps with a low detector threshold 1.6 / 0.6 mm).
      const bool pinned = config_.pose.patch_refinement && l.templates.size() >= 2;
      if (dbc.auto_update && t >= 0 && !pinned) {
        const Eigen::Vector3d X_new = M_inv * tracks[size_t(t)].X_rig;
        const double w = 1.0 / std::min(l.observations + 1, 30);
        l.X_ref += w * (X_new - l.X_ref);
        ++l.observations;
      }
    }
  }

  // Reliability pruning: landmarks that were outliers in most of their matches move
  // non-rigidly or are static background (Kyme 2018 §4.2 suggests pruning only features that
  // are unreliable over several frames).
  for (size_t li = 0; li < db_.size(); ++li) {
    Landmark& l = db_[li];
    if (!l.alive || !counted[li]) continue;
    if (l.static_votes >= 2 && l.static_votes > l.moving_votes) {
      remove_as_static(static_cast<int>(li));
      continue;
    }
    if (l.matched >= dbc.unreliable_min_matches &&
        double(l.matched - l.inliers) > dbc.unreliable_outlier_ratio * double(l.matched))
      db_.remove(static_cast<int>(li));
  }

  // New landmarks: this frame's triangulations not matched to the database, moved into the
  // reference frame with the inverse of the current pose (Kyme 2018 fig. 1).
  // Frame cap f_c (Kyme 2018 §2.3.4): counted from this map's first frame set, so a map begun
  // again (reset_reference) or loaded mid-stream grows for its own first f_c frames too.
  const bool capped = dbc.frame_cap > 0 && map_origin_frame_ >= 0 && frame - map_origin_frame_ > dbc.frame_cap;
  if (!capped) {
    // Projections of the existing map, to avoid adding a duplicate of a landmark whose
    // descriptor just failed to match.
    std::vector<std::vector<Eigen::Vector2d>> proj(features.size());
    std::vector<FeatureGrid> grids(features.size());
    if (dbc.new_landmark_min_separation_px > 0) {
      for (size_t c = 0; c < features.size(); ++c) {
        const auto& pc = cameras_[c];
        for (const auto& l : db_.landmarks()) {
          if (!l.alive) continue;
          const Eigen::Vector3d p = pc.to_cam(M * l.X_ref);
          if (p.z() > 1e-6) proj[c].push_back(pc.project(p));
        }
        grids[c].build(proj[c], pc.width, pc.height, 16);
      }
    }
    std::vector<size_t> fresh;  // tracks that would be new landmarks
    for (size_t t = 0; t < tracks.size(); ++t) {
      if (track_matched[t]) continue;
      const Track& tr = tracks[t];
      if (!in_volume(tr.X_rig, M)) continue;
      if (static_scene_.contains(tr.X_rig)) continue;
      bool near = false;
      for (int v = 0; v < tr.num_views && !near; ++v) {
        const size_t c = size_t(tr.camera[size_t(v)]);
        grids[c].for_each_near(features[c].ideal_px[size_t(tr.feature[size_t(v)])],
                               dbc.new_landmark_min_separation_px, [&](int) { near = true; });
      }
      if (!near) fresh.push_back(t);
    }
    // Keyframes (is_keyframe): a set near one adds landmarks only while the map is thin here,
    // or when much that it has not seen came into view (unmasked, uncovered skin).
    // Only a new view is remembered as a keyframe, so the list grows with the poses covered, not
    // with time.
    const bool gated = dbc.keyframe_rotation_deg > 0 || dbc.keyframe_translation_mm > 0;
    const size_t inlier_count = size_t(std::count(inliers.begin(), inliers.end(), std::uint8_t{1}));
    const bool new_view = !fresh.empty() && (!gated || is_keyframe(M));
    const bool adds = new_view || inlier_count < size_t(std::max(0, dbc.keyframe_min_inliers)) ||
                      double(fresh.size()) >= dbc.keyframe_new_fraction * double(inlier_count);
    if (gated && new_view) keyframe_poses_.push_back(M);
    if (!adds) fresh.clear();
    for (const size_t t : fresh) {
      const Track& tr = tracks[t];
      const double placement_var =
          config_.pose.placement_uncertainty > 0 ? placement_variance_px2(tr, covariance, pivot_rig) : 0.0;
      add_landmark(tr, M_inv * tr.X_rig, features, M, frame, placement_var);
      ++added;
    }
  }

  // Size limit: replace the least reliable landmarks.
  if (static_cast<int>(db_.alive_count()) > dbc.max_landmarks) {
    std::vector<std::pair<double, int>> score;
    for (size_t li = 0; li < db_.size(); ++li) {
      const Landmark& l = db_[li];
      if (!l.alive) continue;
      const double reliability = (l.inliers + 1.0) / (l.matched + 2.0);
      const double recency = l.last_matched_frame >= 0 ? double(l.last_matched_frame) : double(l.first_frame) - 1e6;
      score.emplace_back(reliability * 1e9 + recency, static_cast<int>(li));
    }
    const size_t excess = db_.alive_count() - static_cast<size_t>(dbc.max_landmarks);
    std::nth_element(score.begin(), score.begin() + static_cast<long>(excess), score.end());
    for (size_t k = 0; k < excess; ++k) db_.remove(score[k].second);
  }
  if (db_.size() > 64 && db_.alive_count() < db_.size() * 3 / 4) db_.compact();
  // Bundle adjustment of the recent sets with this one: its new landmarks and its pose error
  // leave the map together.
  refiner_.refine(cameras_, db_);
  update_normals();
  return added;
}

void Tracker::update_normals() {
  if (!config_.pose.patch_warp) return;
  // Only when the map changed since the last fit (a landmark added or gone; its size and the
  // next id tell), and some normal is still weakly supported.
  const auto& lms = db_.landmarks();
  const std::pair<size_t, int64_t> state{db_.alive_count(), lms.empty() ? 0 : lms.back().id};
  if (state == normals_fitted_for_) return;
  normals_fitted_for_ = state;
  if (std::none_of(lms.begin(), lms.end(),
                   [](const Landmark& l) { return l.alive && l.normal_support < kNormalStableSupport; }))
    return;
  const double r = config_.pose.patch_warp_normal_radius_m;
  const auto cell_of = [&](const Eigen::Vector3d& X) -> Eigen::Vector3i {
    return (X / r).array().floor().cast<int>();
  };
  const auto key_of = [](const Eigen::Vector3i& k) {
    return (int64_t(k.x() & 0x1fffff)) | (int64_t(k.y() & 0x1fffff) << 21) | (int64_t(k.z() & 0x1fffff) << 42);
  };
  std::unordered_map<int64_t, std::vector<int>> grid;
  for (size_t i = 0; i < lms.size(); ++i)
    if (lms[i].alive) grid[key_of(cell_of(lms[i].X_ref))].push_back(static_cast<int>(i));
  std::vector<Eigen::Vector3d> near;
  for (size_t i = 0; i < db_.size(); ++i) {
    Landmark& l = db_[i];
    if (!l.alive || l.normal_support >= kNormalStableSupport) continue;
    near.clear();
    const Eigen::Vector3i c = cell_of(l.X_ref);
    for (int dz = -1; dz <= 1; ++dz)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) {
          const auto it = grid.find(key_of(c + Eigen::Vector3i(dx, dy, dz)));
          if (it == grid.end()) continue;
          for (const int j : it->second)
            if ((lms[size_t(j)].X_ref - l.X_ref).squaredNorm() <= r * r) near.push_back(lms[size_t(j)].X_ref);
        }
    if (static_cast<int>(near.size()) < kNormalMinSupport || static_cast<int>(near.size()) <= l.normal_support)
      continue;
    // A neighbourhood that is not a surface patch (a line of points, a blob) has no normal.
    const auto normal = estimation::plane_normal(near);
    if (!normal) continue;
    l.normal_ref = *normal;
    l.normal_support = static_cast<int>(near.size());
  }
}

void Tracker::remove_as_static(int index, bool wide) {
  static_scene_.add(db_[size_t(index)].X_static_rig, wide);
  db_.remove(index);
}

double Tracker::static_residual_px(const estimation::Correspondence& c) const {
  const Landmark& l = db_[size_t(c.landmark_id)];
  if (!l.has_static_ref) return -1;
  const auto& pc = cameras_[size_t(c.camera)];
  const Eigen::Vector3d p = pc.to_cam(l.X_static_rig);
  if (p.z() <= 1e-6) return -1;
  return (pc.project(p) - c.ideal_px).norm();
}

int Tracker::static_inliers(const std::vector<estimation::Correspondence>& corr,
                            const std::vector<std::uint8_t>& inliers) const {
  int n = 0;
  for (size_t k = 0; k < corr.size() && k < inliers.size(); ++k) {
    if (!inliers[k]) continue;
    const double r = static_residual_px(corr[k]);
    if (r >= 0 && r < 1.0) ++n;
  }
  return n;
}

double Tracker::reject_deforming_regions(const std::vector<FrameFeatures>& features,
                                       std::vector<estimation::Correspondence>& corr,
                                       std::vector<std::array<int, 2>>& corr_feature,
                                       estimation::PoseSolution& sol) {
  // Kyme 2018 §2.3.3 / Kyme 2020 §4 (v): expressions move whole patches of skin. When such a
  // patch is a large part of the map, per-point rejection follows it part of the way: its points
  // stay within the 2 px threshold of a pose pulled towards them, and the frame's rigid points
  // are the ones rejected. A patch is told apart by coherence instead: under the current pose
  // its observations agree on one 3D displacement of the region (δ = H^-1 Σ Jᵀe), noise does not.
  const auto& pc_cfg = config_.pose;
  const double cell = pc_cfg.region_size_m;
  const auto opts = solver_options();
  const int min_support = std::max(3 * pc_cfg.min_inliers, sol.num_inliers * 3 / 10);
  std::vector<int64_t> removed;
  auto is_removed = [&](int64_t key) { return std::find(removed.begin(), removed.end(), key) != removed.end(); };
  Eigen::Isometry3d M = sol.M;
  const double cap_px = 8.0 * pc_cfg.absolute_threshold_px;  // gross mismatches do not vote
  struct Shift {
    double mm = 0, chi2 = 0;
  };
  // Per region: the 3D displacement its observations agree on under pose M, and its chi^2
  // against per-coordinate noise from the median residual (1.18 sigma for 2D Gaussian errors,
  // robust to the patch that inflates the RMS).
  auto region_shifts = [&](const std::vector<estimation::Correspondence>& cs, bool removed_ones) {
    struct Acc {
      Eigen::Matrix3d H = Eigen::Matrix3d::Zero();
      Eigen::Vector3d b = Eigen::Vector3d::Zero();
      int n = 0;
    };
    std::unordered_map<int64_t, Acc> acc;
    std::vector<double> norms;
    for (const auto& c : cs) {
      const int64_t key = region_key(c.X_ref_rig, cell);
      if (is_removed(key) != removed_ones) continue;
      const auto& pc = cameras_[size_t(c.camera)];
      const Eigen::Vector3d p = pc.to_cam(M * c.X_ref_rig);
      if (p.z() <= 1e-6) continue;
      const Eigen::Vector2d e = c.ideal_px - pc.project(p);
      if (e.norm() > cap_px) continue;
      const Eigen::Matrix<double, 2, 3> Jr = pc.pixel_jacobian_rig(p);  // d pixel / d rig displacement
      Acc& a = acc[key];
      a.H += Jr.transpose() * Jr;
      a.b += Jr.transpose() * e;
      ++a.n;
      norms.push_back(e.norm());
    }
    double sigma = 1.0;
    if (!norms.empty()) {
      std::nth_element(norms.begin(), norms.begin() + long(norms.size() / 2), norms.end());
      sigma = norms[norms.size() / 2] / 1.1774;
    }
    const double sigma2 = std::max(0.09, sigma * sigma);
    std::unordered_map<int64_t, Shift> out;
    for (const auto& [key, a] : acc) {
      if (a.n < 6) continue;
      const Eigen::Vector3d d = a.H.ldlt().solve(a.b);
      out[key] = {d.norm() * 1e3, d.dot(a.H * d) / sigma2};
    }
    return out;
  };
  auto solve_without_removed = [&](const std::vector<estimation::Correspondence>& cs) {
    std::vector<estimation::Correspondence> rest;
    for (const auto& c : cs)
      if (!is_removed(region_key(c.X_ref_rig, cell))) rest.push_back(c);
    estimation::PoseSolution s;
    if (rest.size() >= 3) estimation::solve_pose(cameras_, rest, M, opts, workspace_, s);
    return s;
  };
  // Regions still moving in recent frames start out removed, so this frame's solve is not
  // pulled first and the search starts from the rigid rest.
  for (auto it = nonrigid_regions_.begin(); it != nonrigid_regions_.end();) {
    if (decided_sets_ - it->second > kRegionExpirySets) {
      it = nonrigid_regions_.erase(it);
    } else {
      removed.push_back(it->first);
      ++it;
    }
  }
  if (!removed.empty()) {
    const auto s = solve_without_removed(corr);
    if (s.ok() && s.num_inliers >= min_support) {
      M = s.M;
    } else {
      removed.clear();
      nonrigid_regions_.clear();
    }
  }
  for (int round = 0; round < 8; ++round) {
    // Every significant region within 70 % of the largest shift goes at once: a patch spans
    // several cells, and the pose pulled towards it makes the rigid cells look moved too, by less.
    const auto shifts = region_shifts(corr, false);
    const auto moving = [&](const Shift& sh) { return sh.chi2 > 30 && sh.mm > pc_cfg.region_min_shift_mm; };
    double worst_shift = 0;
    for (const auto& [key, sh] : shifts)
      if (moving(sh)) worst_shift = std::max(worst_shift, sh.mm);
    if (worst_shift == 0) break;
    const size_t before = removed.size();
    for (const auto& [key, sh] : shifts)
      if (moving(sh) && sh.mm >= 0.7 * worst_shift) removed.push_back(key);
    const auto s = solve_without_removed(corr);
    if (!s.ok() || s.num_inliers < min_support) {
      removed.resize(before);
      break;
    }
    M = s.M;
  }
  // Removed regions back in place under the rigid pose return to the solve from the next frame.
  // Back in place means a small shift: one still moved by more than region_min_shift_mm stays
  // out even when its few points make the shift insignificant. Letting such a region back in
  // flipped the solve onto the sliding skin for a frame (pet4 laser, eyebrow raise in a 17 deg
  // turn, frames 40-75: 1.38 mm with spikes of 2.6-4.7 mm, against 0.88 mm). Keeping also the
  // regions with too few points to tell (until they expire) gave 0.82 mm, but twice as many
  // suspect frames after the raise. Nor does a region return after 10 sets in a row of an
  // insignificant shift (chi^2 < 10): pet4 laser 300 frames with events, seed 8 0.27 -> 0.51 mm,
  // seeds 6 / 7 unchanged. (Seed 7 keeps regions out, so its sets suspect and its map frozen,
  // from the raise at frame 44 to the leave-pair transit at 222: each event starts within 30
  // sets of the last, and regions in between keep reading significant 1-2 mm shifts.)
  {
    const auto back = region_shifts(corr, true);
    std::vector<std::pair<int64_t, int64_t>> still;
    for (const int64_t key : removed) {
      const auto it = back.find(key);
      const bool in_place = it == back.end() || it->second.mm < 0.5 * pc_cfg.region_min_shift_mm ||
                            (it->second.chi2 < 10 && it->second.mm < pc_cfg.region_min_shift_mm);
      if (!in_place) still.push_back({key, decided_sets_});
    }
    nonrigid_regions_ = std::move(still);
  }
  if (removed.empty()) return 0;
  warp_this_set_ = false;  // see estimate_pose()
  // Match again around the corrected pose (the tight window around the pulled pose lost rigid
  // matches), without the dropped regions.
  std::vector<estimation::Correspondence> corr2;
  std::vector<std::array<int, 2>> corr_feature2;
  guided_match(features, M, 2.0 * pc_cfg.absolute_threshold_px, corr2, corr_feature2);
  const size_t matched = corr2.size();
  size_t w = 0;
  for (size_t k = 0; k < corr2.size(); ++k) {
    if (is_removed(region_key(corr2[k].X_ref_rig, cell))) continue;
    corr2[w] = corr2[k];
    corr_feature2[w] = corr_feature2[k];
    ++w;
  }
  corr2.resize(w);
  corr_feature2.resize(w);
  const double dropped = 1.0 - double(w) / double(std::max<size_t>(1, matched));
  refine_observations(features, M, corr2, corr_feature2);
  estimation::PoseSolution s;
  if (corr2.size() >= 3) estimation::solve_pose(cameras_, corr2, M, opts, workspace_, s);
  if (!s.ok() || s.num_inliers < min_support) return 0;
  sol = std::move(s);
  corr = std::move(corr2);
  corr_feature = std::move(corr_feature2);
  return std::max(dropped, 1e-9);
}

void Tracker::separate_static_scene(std::vector<estimation::Correspondence>& corr,
                                    std::vector<std::array<int, 2>>& corr_feature,
                                    estimation::PoseSolution& sol) {
  // Two rigid motions in one frame: the head, and the static scene (coil, headrest, bed) that
  // stays where it was first seen because the rig is fixed to the scanner. While the head has
  // not moved the two are indistinguishable and both enter the map. Once it moves, the solve
  // either locks onto the larger static part, or (a coil a few cm in front of the forehead)
  // finds a pose that fits both: a small rotation about an axis through the coil moves the
  // forehead by about its step while the coil stays put (mri2 robot steps: 1 mm steps read as
  // 3 mm and 1.3 deg). The observations tell the groups apart whatever the solve did: some are
  // exactly where their landmark was first seen, others have moved well away. The moved group's
  // own rigid motion is the head's when it is a separate object, not a patch of the same skin
  // moving against the rest (a brow raise on a still head looks the same for one frame).
  const size_t n = corr.size();
  const int min_group = std::max(config_.pose.min_inliers, 8);
  if (n < size_t(2 * min_group)) return;
  std::vector<double> r_static(n, -1.0);
  // Where its landmark was first seen; a landmark already seen to follow the head
  // (moving_votes) is never static scene.
  const auto is_still = [&](size_t k) {
    return r_static[k] >= 0 && r_static[k] < 1.0 && db_[size_t(corr[k].landmark_id)].moving_votes < 2;
  };
  std::vector<estimation::Correspondence> moved;
  int still = 0;
  for (size_t k = 0; k < n; ++k) {
    r_static[k] = static_residual_px(corr[k]);
    if (r_static[k] > 3.0) moved.push_back(corr[k]);
    else if (is_still(k)) ++still;
  }
  if (still < min_group || static_cast<int>(moved.size()) < min_group) return;
  estimation::PnpRansacOptions o;
  // Tight: with the usual 2 px, a tilted pose that also fits a few coil points that moved (by
  // mismatch) can beat the head's own motion on the inlier count.
  o.threshold_px = 0.5 * config_.pose.absolute_threshold_px;
  // Its own budget, not the relocalisation's (pose.ransac_iterations): this runs in tracked sets,
  // on the moved group that the last pose mostly explains.
  o.max_iterations = kStaticSplitHypotheses;
  o.min_inliers = min_group;
  // The previous pose as the first hypothesis, not this frame's solve, which may be the pose
  // fitting both groups.
  const auto head = estimation::ransac_pnp(cameras_, moved, o, last_M_);
  if (!head.ok() || head.num_inliers < std::max<int>(min_group, int(moved.size()) / 2)) return;
  // The still correspondences the head's motion cannot explain: static scene, or skin that
  // stayed while the rest moved.
  std::vector<size_t> statics;
  for (size_t k = 0; k < n; ++k)
    if (is_still(k) &&
        estimation::reprojection_error_px(cameras_[size_t(corr[k].camera)], corr[k], head.M) > 3.0)
      statics.push_back(k);
  if (static_cast<int>(statics.size()) < min_group) return;
  // Separate objects: the head's points lie well apart from the still ones (the coil is 3-5 cm
  // in front of the forehead), while a deforming patch borders skin that stayed (a few mm).
  std::vector<double> gaps;
  for (size_t m = 0; m < moved.size(); ++m) {
    if (!head.inliers[m]) continue;
    const Eigen::Vector3d& X = db_[size_t(moved[m].landmark_id)].X_static_rig;
    double best = std::numeric_limits<double>::infinity();
    for (const size_t k : statics)
      best = std::min(best, (db_[size_t(corr[k].landmark_id)].X_static_rig - X).squaredNorm());
    gaps.push_back(std::sqrt(best));
  }
  std::nth_element(gaps.begin(), gaps.begin() + long(gaps.size() / 2), gaps.end());
  if (gaps[gaps.size() / 2] < config_.database.static_gap_m) return;
  std::vector<estimation::Correspondence> corr2;
  std::vector<std::array<int, 2>> corr_feature2;
  for (size_t k = 0, s = 0; k < n; ++k) {
    if (s < statics.size() && statics[s] == k) {
      ++s;
      continue;
    }
    corr2.push_back(corr[k]);
    corr_feature2.push_back(corr_feature[k]);
  }
  estimation::PoseSolution sol2;
  estimation::solve_pose(cameras_, corr2, head.M, solver_options(), workspace_, sol2);
  if (!sol2.ok() || sol2.num_inliers < head.num_inliers) return;
  // The still part leaves the map at once (this stage holds the database lock), so the second
  // pass does not match it again, and its place is registered: no new landmark there.
  for (const size_t k : statics)
    if (db_[size_t(corr[k].landmark_id)].alive) remove_as_static(corr[k].landmark_id, true);
  sol = std::move(sol2);
  corr = std::move(corr2);
  corr_feature = std::move(corr_feature2);
}

FrameResult Tracker::track(int64_t frame, int64_t t_ns, std::vector<FrameFeatures>& features) {
  FrameResult result;
  std::vector<Track> tracks;
  match_views(features, tracks, result);
  MapUpdateJob job;
  estimate_pose(frame, t_ns, features, tracks, result, job);
  if (job.pending) {
    const auto t0 = Clock::now();
    result.new_landmarks += apply_map_update(job);
    result.times.map_ms += ms_since(t0);
    result.database_size = static_cast<int>(database_size());
  }
  return result;
}

void Tracker::match_views(const std::vector<FrameFeatures>& features, std::vector<Track>& tracks,
                          FrameResult& result) const {
  const auto t0 = Clock::now();
  CrossViewStats cv_stats;
  cross_view_.match(features, tracks, cv_stats);
  // Guided stereo only where a map is built (detect_reference, estimate_pose's first set): in
  // every set it cost ~250 ms on mri2 and added ~180 landmarks per set, each with its set's pose
  // error, until matches crowded out (first version, translation steps seed 41: 0.177 mm and 8
  // sets suspect, against 0.151 mm and none).
  result.tracks = static_cast<int>(tracks.size());
  result.times.cross_view_ms = ms_since(t0);
}

int Tracker::apply_map_update(MapUpdateJob& job) {
  if (!job.pending) return 0;
  job.pending = false;
  int added = 0;
  // A reference rebuild detects in its mean images first, without holding up the pose stage.
  std::vector<FrameFeatures> reference_features;
  std::vector<Track> reference_tracks;
  if (!job.reference_images.empty()) detect_reference(job.reference_images, reference_features, reference_tracks);
  {
    std::lock_guard lock(db_mutex_);
    last_applied_job_frame_ = std::max(last_applied_job_frame_, job.frame);
    if (job.reference_id == reference_id_.load() && !reset_requested_.load()) {
      if (job.db_generation != db_.generation()) {
        std::vector<int> indices;
        db_.remap(job.corr_ids, indices);
        for (size_t k = 0; k < job.corr.size() && k < indices.size(); ++k) job.corr[k].landmark_id = indices[k];
      }
      if (!job.reference_images.empty())
        added = rebuild_reference(job.frame, reference_features, reference_tracks, job.reference_sets);
      // This set's own update, unless the rebuild replaced the map it was made against (or an
      // earlier rebuild did).
      if (job.updates_map && added == 0 && job.map_epoch == map_epoch_)
        added = update_map(job.frame, job.features, job.tracks, job.M, job.covariance, job.pivot_rig, job.corr,
                           job.corr_feature, job.inliers);
    }
  }
  map_applied_.notify_all();
  return added;
}

size_t Tracker::database_size() const {
  std::lock_guard lock(db_mutex_);
  return db_.alive_count();
}

Result<void> Tracker::save_database(const std::filesystem::path& file) const {
  std::lock_guard lock(db_mutex_);
  return db_.save(file);
}

void Tracker::reset_reference() { reset_requested_ = true; }

void Tracker::estimate_pose(int64_t frame, int64_t t_ns, std::vector<FrameFeatures>& features,
                            std::vector<Track>& tracks, FrameResult& result, MapUpdateJob& job) {
  job.pending = job.updates_map = false;
  job.reference_images.clear();
  job.reference_sets = 0;
  uint32_t& flags = result.record.flags;  // why a frame is lost or suspect (pose_flags.hpp)
  result.record.frame = frame;
  result.record.t_ns = t_ns;
  result.record.status = PoseStatus::lost;
  result.features = 0;
  std::unique_lock lock(db_mutex_);
  // The map of every earlier frame set first. The daemon applies map updates on a thread of
  // their own; waiting for the last set's (its new landmarks, moved positions, averaged
  // templates) makes the staged pipeline track exactly as the offline one, whose figures are the
  // ones measured. Each map update one set late instead (mri2 bare clinical, 160 frames, seeds
  // 1 / 2 / 3): 0.241 / 0.292 / 0.156 mm against 0.120 / 0.215 / 0.197 mm in order. An update
  // takes well under 1 ms; one that never comes (a dropped job) holds a set up kMapUpdateWait.
  map_applied_.wait_for(lock, kMapUpdateWait, [&] { return last_applied_job_frame_ >= last_job_frame_; });
  if (reset_requested_.exchange(false)) {
    db_ = LandmarkDatabase(db_.dims());
    refiner_.clear();
    map_origin_frame_ = -1;
    keyframe_poses_.clear();
    normals_fitted_for_ = {0, 0};
    static_scene_.clear();
    reset_tracking_locked();
    last_M_ = Eigen::Isometry3d::Identity();
  }
  // Whatever way this returns, the next frame set is detected unless the last few tracked well.
  struct NextDetection {
    Tracker& tracker;
    const FrameResult& result;
    ~NextDetection() {
      int& steady = tracker.steady_frames_;
      steady = result.record.status == PoseStatus::ok ? steady + 1 : 0;
      tracker.detection_needed_ = steady < kSteadyFramesBeforeSkipping;
    }
  } next_detection{*this, result};
  // Templates seen in the last few frame sets decided here are continued. Counted in sets, not
  // frame numbers: the daemon drops the sets that queue up behind a slow one, which jumps the
  // frame numbers. And while a map update is still on its way (kMapUpdateWait passed), the
  // templates of the last update applied are fresh too.
  int64_t seen_since = decided_frames_.empty() ? frame - static_cast<int64_t>(kTemplateTrackGapSets)
                                              : decided_frames_.front();
  if (last_applied_job_frame_ < last_job_frame_) seen_since = std::min(seen_since, last_applied_job_frame_);
  decided_frames_.push_back(frame);
  if (decided_frames_.size() > kTemplateTrackGapSets) decided_frames_.pop_front();
  ++decided_sets_;

  std::vector<estimation::Correspondence> corr;
  std::vector<std::array<int, 2>> corr_feature;
  estimation::PoseSolution sol;
  // Warped templates only while no region moves against the head: a template on skin that
  // slides (brow raise) still aligns once warped, precisely, and pulls the pose where unwarped
  // it would fail or be a detector position of weight 1 (pet4 laser, eyebrow raise during a
  // 17 deg turn, frames 40-74: 2.1 mm warped against 0.9 mm unwarped).
  warp_this_set_ = nonrigid_regions_.empty();
  // A frame set that skipped detection (detector.interval) is tracked by its templates, or
  // detected now when that is weak.
  bool template_only = false;
  if (!features.empty() && std::all_of(features.begin(), features.end(),
                                       [](const FrameFeatures& f) { return f.skipped; })) {
    const auto t_templates = Clock::now();
    template_only = track_by_templates(seen_since, t_ns, features, corr, corr_feature, sol);
    result.times.pose_ms += ms_since(t_templates);
    if (!template_only) {
      corr.clear();
      corr_feature.clear();
      sol = estimation::PoseSolution{};
      lock.unlock();  // the map update may run meanwhile
      detect_skipped(features, tracks, result);
      lock.lock();
    }
  }
  result.template_only = template_only;
  if (!template_only) skipped_since_detection_ = 0;  // a skipped set detected here counts as detected
  for (const auto& f : features) result.features += static_cast<int>(f.size());

  auto t0 = Clock::now();
  if (db_.alive_count() == 0) {
    // The map's first landmarks define the head frame: as many as the views allow. Where the
    // reference mean follows (it ends in a rebuild with guided stereo, even from this set alone:
    // average_reference), guided stereo waits for it, off the pose stage: this set's ~0.2 s
    // (0.5-0.6 s in the daemon beside detection on 2 cores) delayed the first pose, and the
    // poses gain nothing from it here (mri2 seeds 41-50 medians without it 0.091 / 0.126 /
    // 0.120 mm clinical / translation / rotation steps, with it 0.091 / 0.131 / 0.127).
    const bool mean_follows =
        config_.database.reference_frames > 1 &&
        std::all_of(features.begin(), features.end(),
                    [](const FrameFeatures& f) { return f.image.type() == CV_8U && !f.image.empty(); });
    if (!mean_follows) guided_stereo_.densify(features, tracks, patch_geometry_, in_reference_volume());
    result.times.cross_view_ms += ms_since(t0);
    result.tracks = static_cast<int>(tracks.size());
    t0 = Clock::now();
    initialise_map(frame, features, tracks, result);
    result.times.map_ms = ms_since(t0);
    if (result.record.status == PoseStatus::ok) {
      map_origin_frame_ = frame;
      keyframe_poses_ = {Eigen::Isometry3d::Identity()};
      ++reference_id_;
      last_M_ = Eigen::Isometry3d::Identity();
      history_ = {{t_ns, last_M_}};
      last_good_set_ = decided_sets_;
      update_facial_masks(last_M_);
      // The reference mean starts with this set (average_reference).
      reference_sum_.clear();
      reference_count_ = 0;
      if (mean_follows) {
        for (const auto& f : features) {
          reference_sum_.emplace_back();
          f.image.convertTo(reference_sum_.back(), CV_32F);
        }
        reference_count_ = 1;
      }
    }
    result.database_size = static_cast<int>(db_.alive_count());
    return;
  }
  // This set in the reference mean (a still one at pose M when `still`; any other ends it). A
  // complete mean, or one ended with two sets or more (one, with guided stereo), rebuilds the
  // map first in this set's job.
  const auto feed_reference_mean = [&](const Eigen::Isometry3d& M, bool still) {
    std::vector<cv::Mat> images;
    int sets = 0;
    average_reference(features, M, still, images, sets);
    if (images.empty()) return;
    job.pending = true;
    job.reference_id = reference_id_.load();
    job.frame = frame;
    job.reference_images = std::move(images);
    job.reference_sets = sets;
    last_job_frame_ = frame;
  };

  if (map_origin_frame_ < 0) map_origin_frame_ = frame;  // the first set tracked against a loaded map
  // Frame <-> database matching, guided by the predicted pose.
  t0 = Clock::now();
  const auto opts = solver_options();
  // Frame sets since the last good one (1 = it was the previous set decided), for the prediction
  // and the jump gate. In sets, not frame numbers: the daemon drops sets behind a slow one, and
  // a prediction across them is as good as across one (the velocity spans as long).
  const int gap = last_good_set_ >= 0 ? static_cast<int>(decided_sets_ - last_good_set_) : 1 << 30;
  std::optional<Eigen::Isometry3d> start;
  if (gap <= 5 && !template_only && !relocalise_next_) start = predict(t_ns);  // else relocalised
  relocalise_next_ = false;
  bool solved = template_only;
  if (template_only) {
    // Solved already, on templates only.
  } else if (start) {
    // A wider window when only one previous pose is known (no velocity yet) or frames were lost.
    const double radius = config_.database.search_radius_px * (!velocity_trusted() || gap > 1 ? 3 : 1);
    guided_match(features, *start, radius, corr, corr_feature);
    result.times.db_match_ms = ms_since(t0);
    t0 = Clock::now();
    if (corr.size() >= 3) {
      estimation::solve_pose(cameras_, corr, *start, opts, workspace_, sol);
      solved = sol.ok() && sol.num_inliers >= config_.pose.min_inliers;
    }
    result.times.pose_ms += ms_since(t0);
  } else {
    flags |= kFlagNoPrediction;
  }
  if (!solved) {
    // Relocalisation against the whole database (tracking lost, or the prediction failed).
    t0 = Clock::now();
    if (auto M0 = relocalise(features)) {
      guided_match(features, *M0, config_.database.search_radius_px, corr, corr_feature);
      if (corr.size() >= 3) {
        estimation::solve_pose(cameras_, corr, *M0, opts, workspace_, sol);
        solved = sol.ok() && sol.num_inliers >= config_.pose.min_inliers;
        if (solved) flags |= kFlagRelocalized;
      }
    }
    result.times.db_match_ms += ms_since(t0);
  }
  // On the first pass's matches: they were taken around the prediction, so static scene was
  // matched where it is, while the second pass would look for it where a wrong pose put it.
  if (solved && !template_only && config_.database.separate_static_motion) separate_static_scene(corr, corr_feature, sol);
  // The recent sets' median inlier count (0 while fewer than 5): the template-tracking trigger
  // and the support-collapse gate below judge this set against it.
  const int typical = typical_inliers();
  const auto outlier_fraction_of = [&] {
    return 1.0 - double(sol.num_inliers) / double(std::max<size_t>(1, corr.size()));
  };
  if (solved && !template_only) {
    // Second pass with a tight window around the solved pose: recovers matches the wider,
    // prediction-centred window rejected as ambiguous.
    t0 = Clock::now();
    std::vector<estimation::Correspondence> corr2;
    std::vector<std::array<int, 2>> corr_feature2;
    guided_match(features, sol.M, 2.0 * config_.pose.absolute_threshold_px, corr2, corr_feature2);
    // Placed by template alignment where it can be (patch_refine.hpp).
    refine_observations(features, sol.M, corr2, corr_feature2);
    estimation::PoseSolution sol2;
    if (corr2.size() >= 3) {
      estimation::solve_pose(cameras_, corr2, sol.M, opts, workspace_, sol2);
      if (sol2.ok() && sol2.num_inliers >= sol.num_inliers * 0.9) {
        sol = std::move(sol2);
        corr = std::move(corr2);
        corr_feature = std::move(corr_feature2);
      }
    }
    // Template tracking where keypoint matches are sparse (faint bare skin): the landmarks no
    // keypoint matched, found by aligning their templates around the solved pose. On mri2 only
    // ~half of the map's landmarks are re-detected in a frame at the low contrast threshold.
    // Also where the keypoints give fewer than half the recent sets' inliers: a track the
    // templates carry stays carried. With guided stereo's larger mri2 map the keypoint matches
    // reach 200 in some sets, which then solved on ~200 inliers instead of ~800, were taken for a
    // collapse of support and lost (clinical seed 49: frames 31, 48, 53; 95 % tracked).
    const bool looks_rigid =
        nonrigid_regions_.empty() && outlier_fraction_of() < config_.pose.region_trigger_outlier_fraction;
    const bool sparse = corr.size() < size_t(config_.pose.template_tracking_below) || 2 * corr.size() < size_t(typical);
    if (sparse && looks_rigid) {
      std::vector<estimation::Correspondence> corr3 = corr;
      std::vector<std::array<int, 2>> corr_feature3 = corr_feature;
      estimation::PoseSolution sol3;
      if (track_templates(seen_since, features, sol.M, corr3, corr_feature3) > 0) {
        // Tracked templates are weighted as precise, and some are not (relief, the coil rim):
        // optionally Huber on the weighted residual in this solve (pose.weighted_huber_px, off).
        estimation::PoseSolverOptions opts3 = opts;
        opts3.weighted_huber_px = config_.pose.weighted_huber_px;
        estimation::solve_pose(cameras_, corr3, sol.M, opts3, workspace_, sol3);
        if (sol3.ok() && sol3.num_inliers >= sol.num_inliers) {
          sol = std::move(sol3);
          corr = std::move(corr3);
          corr_feature = std::move(corr_feature3);
        }
      }
    }
    result.times.pose_ms += ms_since(t0);
  }
  double regions_dropped = 0;  // fraction of this frame's matches in regions moving against the head
  if (solved && !template_only && config_.pose.region_rejection &&
      (!nonrigid_regions_.empty() || outlier_fraction_of() >= config_.pose.region_trigger_outlier_fraction))
    regions_dropped = reject_deforming_regions(features, corr, corr_feature, sol);

  result.correspondences = static_cast<int>(corr.size());
  result.database_size = static_cast<int>(db_.alive_count());
  if (!solved) {
    // Neither the prediction nor a relocalisation found enough consistent matches: a lost frame
    // always says why (it said nothing when the prediction's window held enough matches that
    // did not agree, in fast turns).
    flags |= kFlagInsufficientPoints;
    feed_reference_mean(Eigen::Isometry3d::Identity(), false);
    // Last resort: the surface this set triangulated, registered to the map's (surface_icp.hpp).
    // Suspect, and gated like any pose; it gives the next set its prediction, never the map.
    if (config_.pose.surface_fallback && !template_only && gap <= 5) {
      t0 = Clock::now();
      const auto surface = register_surface(tracks, t_ns);
      result.times.pose_ms += ms_since(t0);
      if (surface) {
        // The jump gate on its distance from the prediction, not from the last pose: it is only
        // tried when the head moves faster than the descriptors follow (the transit of a
        // leave-pair: 19 mm per set at the map's centre, where the per-set limit is 20).
        const PoseDifference& d = surface->moved;
        if (d.rotation_deg > config_.pose.jump_max_deg || d.shift_mm > config_.pose.jump_max_mm) {
          flags |= kFlagJumpRejected;
          return;
        }
        flags |= kFlagSurfaceOnly;  // with insufficient_points (set above): too few matches to solve
        PoseRecord& r = result.record;
        r.status = PoseStatus::suspect;
        set_motion(r, surface->M);
        r.landmarks = surface->candidates;
        r.inliers = surface->inliers;
        r.rms_px = 0;  // no reprojection solve
        remember_pose(t_ns, surface->M, false);
        lock.unlock();
        update_facial_masks(surface->M);
      }
    }
    return;
  }

  // Support-collapse gate: a pose carried by a small fraction of the inliers of the frames
  // before is most likely held by what stayed behind (background added while the head moved
  // slowly) when the head itself jumped away; it is reported lost, not as a wrong pose. Only
  // when most of that support is still where it was first seen, though: a relocalised head in a
  // new view (leave-pair: 50 deg turned, one camera left) is small support that moved, and is
  // right. The history takes every solved frame, so a lasting change of view is accepted within
  // ~8 frames in any case.
  bool weak_support = false;
  {
    recent_inliers_.push_back(sol.num_inliers);
    if (recent_inliers_.size() > 15) recent_inliers_.pop_front();
    if (typical > 0) {
      weak_support = typical >= kSupportMinTypical && sol.num_inliers < config_.pose.min_support_fraction * typical;
      if (weak_support && 2 * static_inliers(corr, sol.inliers) >= sol.num_inliers) {
        flags |= kFlagInsufficientPoints;
        feed_reference_mean(Eigen::Isometry3d::Identity(), false);
        return;
      }
    }
  }
  // Weak support that moved with the head (a new view, the transit of a leave-pair) stands, but
  // is suspect, so it does not seed the map, and the next set is found again against the whole
  // map instead of tracked on from it: tracked on, a few matches around a slightly wrong pose
  // agreed on a worse one from set to set, and landmarks added there held it (pet4 laser 300
  // frames with events, seed 6: 23 inliers of the usual 230, 4 mm off, flagged ok, frames
  // 232-242; the transit, frames 220-255, 2.30 mm against 0.61 mm).
  relocalise_next_ = weak_support;
  if (weak_support) flags |= kFlagInsufficientPoints;

  // Pose-jump gate (ancestor: 10 deg / 20 mm per frame), on the displacement of the map's centre
  // so the limit does not depend on where the rig origin is. A relocalised pose is exempt when
  // its support is broad: the head may be back from a turn the frames between did not follow
  // (pet4 leave-pair: 150 mm and 50 deg in 4 frames, 103 inliers). With few inliers it is gated
  // too: a few blurred matches in a fast turn can agree on a wrong pose (14 inliers, 26 mm off).
  // A relocalisation on few inliers is held to a fraction of those limits
  // (pose.weak_relocalisation_jump_fraction): a head seen on a few landmarks in a new view
  // (leave-pair, held 53 deg turned) is relocalised set after set, and with enough RANSAC
  // hypotheses some sets find a consensus of 18-20 near-misses 3-6 deg off the sets around them
  // while the head barely moves (pet4 laser 300 frames, seed 7, pose.ransac_iterations 4000:
  // frames 230 and 234, 11.0 and 5.2 mm off, now lost; frame 235, 6.3 mm, two sets after the last
  // solved one, still passes the doubled limit).
  const bool broad_relocalisation =
      (flags & kFlagRelocalized) && sol.num_inliers >= 3 * config_.pose.min_inliers;
  const double jump_scale =
      (flags & kFlagRelocalized) && !broad_relocalisation ? config_.pose.weak_relocalisation_jump_fraction : 1.0;
  if (gap <= 5 && !broad_relocalisation) {  // gap > 5 when there is no good frame yet
    const PoseDifference d = pose_difference(sol.M, last_M_);
    if (d.rotation_deg > jump_scale * config_.pose.jump_max_deg * gap ||
        d.shift_mm > jump_scale * config_.pose.jump_max_mm * gap) {
      flags |= kFlagJumpRejected;
      feed_reference_mean(Eigen::Isometry3d::Identity(), false);
      return;  // lost: a stale pose is never repeated as valid
    }
    if (d.rotation_deg > 0.5 * config_.pose.jump_max_deg * gap ||
        d.shift_mm > 0.5 * config_.pose.jump_max_mm * gap)
      flags |= kFlagHighVelocity;
  }

  const double outlier_fraction = outlier_fraction_of();
  if (sol.ill_conditioned) flags |= kFlagIllConditioned;
  if (sol.insufficient_points) flags |= kFlagInsufficientPoints;
  // A pose found again on few landmarks (no prediction to confirm it) is suspect: pet4
  // leave-pair, 300-frame laser run: 20 inliers, 4.8 mm off.
  if ((flags & kFlagRelocalized) && !broad_relocalisation) flags |= kFlagInsufficientPoints;
  if (sol.rms_px > config_.pose.max_rms_px) flags |= kFlagHighResidual;
  // A frame with a region out of the solve is suspect, so it does not update the map either: new
  // landmarks there would be taken where the skin is only for now.
  if (outlier_fraction > config_.pose.suspect_outlier_fraction || regions_dropped > 0)
    flags |= kFlagNonRigidSuspected;
  const bool suspect =
      flags & (kFlagIllConditioned | kFlagInsufficientPoints | kFlagHighResidual | kFlagNonRigidSuspected);

  PoseRecord& r = result.record;
  r.status = suspect ? PoseStatus::suspect : PoseStatus::ok;
  set_motion(r, sol.M);
  r.landmarks = static_cast<int>(corr.size());
  r.inliers = sol.num_inliers;
  r.rms_px = sol.rms_px;
  result.covariance = sol.covariance;

  remember_pose(t_ns, sol.M, !suspect);

  // Map update: only from frames whose pose is trusted, so suspect (possibly non-rigid) frames
  // and frames with many outliers neither add nor move landmarks. Nor do relocalised ones: a
  // pose found again on a few landmarks in a new view can be millimetres off, and landmarks
  // added at it hold every later frame there (pet4 leave-pair, 300-frame laser run: a
  // 20-inlier relocalisation 4.8 mm off, then frames 230-243 all ~5 mm off). The next frame
  // tracked from it adds them. Runs later, in apply_map_update().
  result.database_size = static_cast<int>(db_.alive_count());
  bool updates_map = !suspect && !(flags & kFlagRelocalized) &&
                     outlier_fraction <= config_.database.max_update_outlier_fraction;
  feed_reference_mean(sol.M, updates_map);
  if (updates_map) {
    // Ids as well as indices: the map update of an earlier frame may compact the database
    // before this job runs.
    job.db_generation = db_.generation();
    job.map_epoch = map_epoch_;
    last_job_frame_ = frame;
    job.corr_ids.resize(corr.size());
    for (size_t k = 0; k < corr.size(); ++k) job.corr_ids[k] = db_[size_t(corr[k].landmark_id)].id;
  }
  lock.unlock();
  if (updates_map) {
    job.pending = true;
    job.updates_map = true;
    job.reference_id = reference_id_.load();
    job.frame = frame;
    job.M = sol.M;
    job.covariance = sol.covariance;
    job.pivot_rig = sol.pivot_rig;
    job.features = std::move(features);
    job.tracks = std::move(tracks);
    job.corr = std::move(corr);
    job.corr_feature = std::move(corr_feature);
    job.inliers = std::move(sol.inliers);
  }
  update_facial_masks(sol.M);
}

FrameResult Tracker::process(int64_t frame, int64_t t_ns, const std::vector<cv::Mat>& images) {
  std::vector<FrameFeatures> features(rig_.cameras.size());
  const auto t0 = Clock::now();
  detect_cameras(images, features, detection_due());
  const double detect_ms = ms_since(t0);
  FrameResult r = track(frame, t_ns, features);
  r.times.detect_ms += detect_ms;  // plus a skipped set's late detection
  return r;
}

}  // namespace headtrack
