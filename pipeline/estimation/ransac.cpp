// P3P-RANSAC over all cameras and 3D-3D RANSAC with Horn 1987: re-initialisation after loss.
#include "pipeline/estimation/ransac.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <random>

#include <Eigen/Eigenvalues>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>

#include "pipeline/estimation/se3.hpp"

namespace headtrack::estimation {

const char* to_string(RansacStatus status) {
  switch (status) {
    case RansacStatus::ok: return "ok";
    case RansacStatus::invalid_input: return "invalid_input";
    case RansacStatus::too_few_correspondences: return "too_few_correspondences";
    case RansacStatus::no_hypothesis: return "no_hypothesis";
    case RansacStatus::too_few_inliers: return "too_few_inliers";
  }
  return "unknown";
}

int ransac_iterations_needed(double inlier_ratio, int sample_size, double confidence,
                             int max_iterations) {
  const double w = std::clamp(inlier_ratio, 0.0, 1.0);
  const double p_good = std::pow(w, sample_size);
  if (p_good >= 1.0) return 1;
  if (p_good <= 0.0) return max_iterations;
  const double needed = std::log(1.0 - confidence) / std::log(1.0 - p_good);
  if (!(needed < max_iterations)) return max_iterations;
  return std::max(1, static_cast<int>(std::ceil(needed)));
}

namespace {

// Uniform index in [0, n) from a 64-bit generator; modulo bias is ~n / 2^64, irrelevant here,
// and unlike std::uniform_int_distribution the sequence is the same with every standard library.
inline std::size_t pick(std::mt19937_64& rng, std::size_t n) {
  return static_cast<std::size_t>(rng() % n);
}

// Three distinct indices in [0, n), n >= 3.
inline void pick3(std::mt19937_64& rng, std::size_t n, std::size_t out[3]) {
  out[0] = pick(rng, n);
  do out[1] = pick(rng, n); while (out[1] == out[0]);
  do out[2] = pick(rng, n); while (out[2] == out[0] || out[2] == out[1]);
}

struct Score {
  int inliers = 0;
  double sum_sq = std::numeric_limits<double>::infinity();
  bool better_than(const Score& o) const {
    return inliers > o.inliers || (inliers == o.inliers && sum_sq < o.sum_sq);
  }
};

Score score_pnp(std::span<const PinholeCamera> cameras, std::span<const Correspondence> corr,
                const Eigen::Isometry3d& M, double threshold_px) {
  Score s;
  s.sum_sq = 0;
  const double thr2 = threshold_px * threshold_px;
  for (const auto& c : corr) {
    const PinholeCamera& cam = cameras[static_cast<std::size_t>(c.camera)];
    const Eigen::Vector3d P = cam.to_cam(M * c.X_ref_rig);
    if (P.z() <= 1e-9) continue;
    const double e2 = (cam.project(P) - c.ideal_px).squaredNorm();
    if (e2 < thr2) {
      ++s.inliers;
      s.sum_sq += e2;
    }
  }
  return s;
}

}  // namespace

Result<Eigen::Isometry3d> horn_align(std::span<const Eigen::Vector3d> src,
                                     std::span<const Eigen::Vector3d> dst,
                                     std::span<const double> weights) {
  const std::size_t n = src.size();
  if (dst.size() != n) return make_error("horn_align: src and dst differ in size");
  if (!weights.empty() && weights.size() != n)
    return make_error("horn_align: weights and points differ in size");
  if (n < 3) return make_error("horn_align: needs at least 3 point pairs");
  double wsum = 0;
  Eigen::Vector3d ms = Eigen::Vector3d::Zero(), md = Eigen::Vector3d::Zero();
  for (std::size_t i = 0; i < n; ++i) {
    const double w = weights.empty() ? 1.0 : weights[i];
    if (!(w >= 0) || !std::isfinite(w)) return make_error("horn_align: weights must be >= 0");
    wsum += w;
    ms += w * src[i];
    md += w * dst[i];
  }
  if (!(wsum > 0)) return make_error("horn_align: weights sum to zero");
  ms /= wsum;
  md /= wsum;
  // S_ab = sum w (src - ms)_a (dst - md)_b; scatter of src for the degeneracy test.
  Eigen::Matrix3d S = Eigen::Matrix3d::Zero(), scatter = Eigen::Matrix3d::Zero();
  for (std::size_t i = 0; i < n; ++i) {
    const double w = weights.empty() ? 1.0 : weights[i];
    const Eigen::Vector3d a = src[i] - ms, b = dst[i] - md;
    S.noalias() += w * a * b.transpose();
    scatter.noalias() += w * a * a.transpose();
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> spread(scatter, Eigen::EigenvaluesOnly);
  // Two significant principal directions needed: collinear points leave the rotation about
  // their line free.
  if (!(spread.eigenvalues()(1) > 1e-12 * spread.eigenvalues()(2)) ||
      !(spread.eigenvalues()(2) > 0))
    return make_error("horn_align: points are collinear or coincident");

  // Horn 1987 eq. (quaternion form): the unit quaternion maximising sum w (R a).b is the
  // eigenvector of N with the largest eigenvalue.
  const double Sxx = S(0, 0), Sxy = S(0, 1), Sxz = S(0, 2), Syx = S(1, 0), Syy = S(1, 1),
               Syz = S(1, 2), Szx = S(2, 0), Szy = S(2, 1), Szz = S(2, 2);
  Eigen::Matrix4d N;
  N << Sxx + Syy + Szz, Syz - Szy, Szx - Sxz, Sxy - Syx,  //
      Syz - Szy, Sxx - Syy - Szz, Sxy + Syx, Szx + Sxz,   //
      Szx - Sxz, Sxy + Syx, -Sxx + Syy - Szz, Syz + Szy,  //
      Sxy - Syx, Szx + Sxz, Syz + Szy, -Sxx - Syy + Szz;
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix4d> eig(N);
  if (eig.info() != Eigen::Success) return make_error("horn_align: eigen decomposition failed");
  const Eigen::Vector4d q = eig.eigenvectors().col(3);
  const Eigen::Quaterniond quat(q(0), q(1), q(2), q(3));
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = quat.normalized().toRotationMatrix();
  T.translation() = md - T.linear() * ms;
  if (!T.matrix().allFinite()) return make_error("horn_align: non-finite result");
  return T;
}

PnpRansacResult ransac_pnp(std::span<const PinholeCamera> cameras,
                           std::span<const Correspondence> corr, const PnpRansacOptions& options,
                           const std::optional<Eigen::Isometry3d>& hint) {
  PnpRansacResult out;
  const std::size_t n = corr.size();
  out.inliers.assign(n, 0);
  std::vector<std::vector<std::size_t>> by_camera(cameras.size());
  for (std::size_t i = 0; i < n; ++i) {
    const int c = corr[i].camera;
    if (c < 0 || static_cast<std::size_t>(c) >= cameras.size()) return out;
    by_camera[static_cast<std::size_t>(c)].push_back(i);
  }
  // Cameras are sampled in proportion to their correspondences with >= 3 of them.
  std::vector<std::size_t> usable, cumulative;
  std::size_t total = 0;
  for (std::size_t c = 0; c < by_camera.size(); ++c) {
    if (by_camera[c].size() < 3) continue;
    usable.push_back(c);
    total += by_camera[c].size();
    cumulative.push_back(total);
  }
  if (usable.empty()) {
    out.status = RansacStatus::too_few_correspondences;
    return out;
  }

  std::mt19937_64 rng(options.seed);
  Score best;
  Eigen::Isometry3d best_M = Eigen::Isometry3d::Identity();
  bool have_best = false;
  if (hint) {
    best = score_pnp(cameras, corr, *hint, options.threshold_px);
    best_M = *hint;
    have_best = true;
  }
  int needed = options.max_iterations;
  if (have_best)
    needed = ransac_iterations_needed(static_cast<double>(best.inliers) / n, 3,
                                      options.confidence, options.max_iterations);

  std::vector<cv::Point3d> object(3);
  std::vector<cv::Point2d> image(3);
  std::vector<cv::Mat> rvecs, tvecs;
  const cv::Mat K = cv::Mat::eye(3, 3, CV_64F);  // points go in normalised coordinates
  int it = 0;
  for (; it < std::min(needed, options.max_iterations); ++it) {
    const std::size_t u = pick(rng, total);
    const auto ci = static_cast<std::size_t>(
        std::upper_bound(cumulative.begin(), cumulative.end(), u) - cumulative.begin());
    const std::size_t cam_index = usable[ci];
    const auto& idx = by_camera[cam_index];
    const PinholeCamera& cam = cameras[cam_index];
    std::size_t s[3];
    pick3(rng, idx.size(), s);
    const Eigen::Vector3d& A = corr[idx[s[0]]].X_ref_rig;
    const Eigen::Vector3d& B = corr[idx[s[1]]].X_ref_rig;
    const Eigen::Vector3d& C = corr[idx[s[2]]].X_ref_rig;
    if ((B - A).cross(C - A).norm() < 1e-10) continue;  // collinear: P3P undefined
    for (int k = 0; k < 3; ++k) {
      const Correspondence& c = corr[idx[s[k]]];
      object[static_cast<std::size_t>(k)] = {c.X_ref_rig.x(), c.X_ref_rig.y(), c.X_ref_rig.z()};
      const Eigen::Vector2d xn = cam.normalize(c.ideal_px);
      image[static_cast<std::size_t>(k)] = {xn.x(), xn.y()};
    }
    rvecs.clear();
    tvecs.clear();
    const int solutions = cv::solveP3P(object, image, K, cv::noArray(), rvecs, tvecs,
                                       cv::SOLVEPNP_AP3P);
    for (int k = 0; k < solutions; ++k) {
      cv::Mat rv, tv;
      rvecs[static_cast<std::size_t>(k)].convertTo(rv, CV_64F);
      tvecs[static_cast<std::size_t>(k)].convertTo(tv, CV_64F);
      // P3P: X_cam = R X_ref + t. With X_now_rig = T_rig_cam X_cam: M = T_rig_cam * [R|t].
      Eigen::Isometry3d T_cam_ref = Eigen::Isometry3d::Identity();
      T_cam_ref.linear() = so3_exp(Eigen::Vector3d(rv.at<double>(0), rv.at<double>(1),
                                                   rv.at<double>(2)));
      T_cam_ref.translation() = Eigen::Vector3d(tv.at<double>(0), tv.at<double>(1),
                                                tv.at<double>(2));
      Eigen::Isometry3d T_rig_cam = Eigen::Isometry3d::Identity();
      T_rig_cam.linear() = cam.R_cam_rig.transpose();
      T_rig_cam.translation() = cam.center_rig;
      const Eigen::Isometry3d M = T_rig_cam * T_cam_ref;
      if (!M.matrix().allFinite()) continue;
      const Score sc = score_pnp(cameras, corr, M, options.threshold_px);
      if (!have_best || sc.better_than(best)) {
        best = sc;
        best_M = M;
        have_best = true;
        needed = ransac_iterations_needed(static_cast<double>(best.inliers) / n, 3,
                                          options.confidence, options.max_iterations);
      }
    }
  }
  out.iterations = it;
  if (!have_best) {
    out.status = RansacStatus::no_hypothesis;
    return out;
  }

  out.M = best_M;
  if (options.refine) {
    PoseSolverOptions gn;
    gn.max_iterations = options.refine_iterations;
    gn.absolute_from_iteration = 0;
    gn.absolute_threshold_px = options.threshold_px;
    gn.min_inliers = options.min_inliers;
    const PoseSolution sol = solve_pose(cameras, corr, best_M, gn);
    if (sol.ok() && sol.num_inliers >= best.inliers) {
      out.M = sol.M;
      out.refined = true;
    }
  }
  // Final inlier set and RMS at the returned motion.
  const double thr2 = options.threshold_px * options.threshold_px;
  double sum_sq = 0;
  out.num_inliers = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const Correspondence& c = corr[i];
    const PinholeCamera& cam = cameras[static_cast<std::size_t>(c.camera)];
    const Eigen::Vector3d P = cam.to_cam(out.M * c.X_ref_rig);
    if (P.z() <= 1e-9) continue;
    const double e2 = (cam.project(P) - c.ideal_px).squaredNorm();
    if (e2 < thr2) {
      out.inliers[i] = 1;
      ++out.num_inliers;
      sum_sq += e2;
    }
  }
  out.rms_px = out.num_inliers > 0 ? std::sqrt(sum_sq / out.num_inliers) : 0.0;
  out.status = out.num_inliers >= std::max(options.min_inliers, kMinPoseInliers)
                   ? RansacStatus::ok
                   : RansacStatus::too_few_inliers;
  return out;
}

RigidRansacResult ransac_rigid_3d(std::span<const Eigen::Vector3d> X_ref,
                                  std::span<const Eigen::Vector3d> X_now,
                                  const RigidRansacOptions& options) {
  RigidRansacResult out;
  const std::size_t n = X_ref.size();
  if (X_now.size() != n) return out;
  out.inliers.assign(n, 0);
  if (n < 3) {
    out.status = RansacStatus::too_few_correspondences;
    return out;
  }
  const double thr2 = options.threshold_m * options.threshold_m;
  const auto score = [&](const Eigen::Isometry3d& M) {
    Score s;
    s.sum_sq = 0;
    for (std::size_t i = 0; i < n; ++i) {
      const double e2 = (M * X_ref[i] - X_now[i]).squaredNorm();
      if (e2 < thr2) {
        ++s.inliers;
        s.sum_sq += e2;
      }
    }
    return s;
  };

  std::mt19937_64 rng(options.seed);
  Score best;
  Eigen::Isometry3d best_M = Eigen::Isometry3d::Identity();
  bool have_best = false;
  int needed = options.max_iterations;
  int it = 0;
  std::array<Eigen::Vector3d, 3> a, b;
  for (; it < std::min(needed, options.max_iterations); ++it) {
    std::size_t s[3];
    pick3(rng, n, s);
    for (int k = 0; k < 3; ++k) {
      a[static_cast<std::size_t>(k)] = X_ref[s[k]];
      b[static_cast<std::size_t>(k)] = X_now[s[k]];
    }
    if ((a[1] - a[0]).cross(a[2] - a[0]).norm() < options.min_sample_area_m2) continue;
    const Result<Eigen::Isometry3d> T = horn_align(a, b);
    if (!T) continue;
    const Score sc = score(*T);
    if (!have_best || sc.better_than(best)) {
      best = sc;
      best_M = *T;
      have_best = true;
      needed = ransac_iterations_needed(static_cast<double>(best.inliers) / n, 3,
                                        options.confidence, options.max_iterations);
    }
  }
  out.iterations = it;
  if (!have_best) {
    out.status = RansacStatus::no_hypothesis;
    return out;
  }

  // Least-squares refit on the inliers (the minimal sample's transform carries its noise).
  Eigen::Isometry3d M = best_M;
  std::vector<Eigen::Vector3d> src, dst;
  src.reserve(n);
  dst.reserve(n);
  for (int round = 0; round < options.refit_rounds; ++round) {
    src.clear();
    dst.clear();
    for (std::size_t i = 0; i < n; ++i) {
      if ((M * X_ref[i] - X_now[i]).squaredNorm() < thr2) {
        src.push_back(X_ref[i]);
        dst.push_back(X_now[i]);
      }
    }
    const Result<Eigen::Isometry3d> T = horn_align(src, dst);
    // Keep the refit unless it shrinks the consensus set.
    if (!T || score(*T).inliers < static_cast<int>(src.size())) break;
    M = *T;
  }
  out.M = M;
  double sum_sq = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const double e2 = (M * X_ref[i] - X_now[i]).squaredNorm();
    if (e2 < thr2) {
      out.inliers[i] = 1;
      ++out.num_inliers;
      sum_sq += e2;
    }
  }
  out.rms_m = out.num_inliers > 0 ? std::sqrt(sum_sq / out.num_inliers) : 0.0;
  out.status = out.num_inliers >= std::max(options.min_inliers, 3) ? RansacStatus::ok
                                                                   : RansacStatus::too_few_inliers;
  return out;
}

}  // namespace headtrack::estimation
