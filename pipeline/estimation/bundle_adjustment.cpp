#include "pipeline/estimation/bundle_adjustment.hpp"

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>

#include "pipeline/estimation/robust.hpp"
#include "pipeline/estimation/se3.hpp"

namespace headtrack::estimation {
namespace {

using Matrix63 = Eigen::Matrix<double, 6, 3>;

double huber_cost(double r, double k) { return r <= k ? 0.5 * r * r : k * (r - 0.5 * k); }

struct State {
  std::vector<Eigen::Isometry3d> poses;
  std::vector<Eigen::Vector3d> points;
};

class Adjuster {
 public:
  Adjuster(const std::vector<PinholeCamera>& cameras, const BundleProblem& problem, const BundleOptions& options)
      : cameras_(cameras), problem_(problem), options_(options) {}

  // Which points and poses take part; false when nothing holds the gauge.
  bool prepare() {
    const size_t P = problem_.poses.size(), N = problem_.points.size();
    if (problem_.fixed.size() != P) return false;
    obs_of_.assign(N, {});
    for (size_t k = 0; k < problem_.observations.size(); ++k) {
      const BundleObservation& o = problem_.observations[k];
      if (o.pose < 0 || size_t(o.pose) >= P || o.point < 0 || size_t(o.point) >= N || o.camera < 0 ||
          size_t(o.camera) >= cameras_.size() || !(o.weight > 0) || !o.ideal_px.allFinite())
        continue;
      obs_of_[size_t(o.point)].push_back(static_cast<int>(k));
    }
    // A point seen by two cameras is located; one seen by a single camera at several poses only
    // through the head's motion, a parallax of a few degrees that leaves its depth to the noise.
    active_.assign(N, 0);
    bool gauge = false;
    for (size_t j = 0; j < N; ++j) {
      auto& list = obs_of_[j];
      std::sort(list.begin(), list.end(), [&](int a, int b) {
        const auto &oa = problem_.observations[size_t(a)], &ob = problem_.observations[size_t(b)];
        return oa.pose != ob.pose ? oa.pose < ob.pose : oa.camera < ob.camera;
      });
      if (is_fixed_point(j)) {  // located already: any observation of it places its pose
        if (list.empty()) continue;
        active_[j] = 1;
        gauge = true;
        continue;
      }
      bool two_cameras = false;
      for (size_t m = 1; m < list.size() && !two_cameras; ++m)
        two_cameras = problem_.observations[size_t(list[m])].camera != problem_.observations[size_t(list[0])].camera;
      if (!two_cameras || !problem_.points[j].allFinite()) continue;
      active_[j] = 1;
      for (const int k : list) gauge = gauge || problem_.fixed[size_t(problem_.observations[size_t(k)].pose)];
    }
    free_index_.assign(P, -1);
    free_count_ = 0;
    for (size_t i = 0; i < P; ++i)
      if (!problem_.fixed[i]) free_index_[i] = free_count_++;
    return gauge;
  }

  bool is_fixed_point(size_t j) const { return j < problem_.fixed_points.size() && problem_.fixed_points[j]; }

  // Robust cost and the plain weighted sum of squares (for the RMS) at a state.
  std::pair<double, double> cost(const State& s, int& counted) const {
    double robust = 0, squares = 0;
    counted = 0;
    const double k = options_.huber_sigmas;
    for (size_t j = 0; j < s.points.size(); ++j) {
      if (!active_[j]) continue;
      for (const int idx : obs_of_[j]) {
        const BundleObservation& o = problem_.observations[size_t(idx)];
        const PinholeCamera& cam = cameras_[size_t(o.camera)];
        const Eigen::Vector3d p_cam = cam.to_cam(s.poses[size_t(o.pose)] * s.points[j]);
        if (p_cam.z() <= 1e-9) {
          robust += huber_cost(10 * k, k);  // behind the camera: as a gross outlier
          continue;
        }
        const double r2 = o.weight * (cam.project(p_cam) - o.ideal_px).squaredNorm() /
                          (options_.sigma_px * options_.sigma_px);
        robust += huber_cost(std::sqrt(r2), k);
        squares += r2;
        ++counted;
      }
    }
    return {robust, squares};
  }

  BundleSummary run(BundleProblem& problem) {
    BundleSummary summary;
    if (!prepare()) return summary;
    State state{problem.poses, problem.points};
    int counted = 0;
    auto [current, squares] = cost(state, counted);
    if (counted == 0) return summary;
    summary.initial_rms_px = options_.sigma_px * std::sqrt(squares / counted);
    summary.final_rms_px = summary.initial_rms_px;
    summary.ok = true;
    double lambda = 1e-4;
    const int F = free_count_;
    const double k = options_.huber_sigmas;
    const double inv_s2 = 1.0 / (options_.sigma_px * options_.sigma_px);
    const size_t N = state.points.size();
    std::vector<Matrix6d> U(static_cast<size_t>(F));
    std::vector<Vector6d> gp(static_cast<size_t>(F));
    std::vector<Eigen::Matrix3d> V(N);
    std::vector<Eigen::Vector3d> gx(N);
    std::vector<std::vector<std::pair<int, Matrix63>>> W(N);
    for (int it = 0; it < options_.max_iterations; ++it) {
      // Normal equations at the current state (Gauss-Newton with IRLS Huber weights).
      std::fill(U.begin(), U.end(), Matrix6d::Zero());
      std::fill(gp.begin(), gp.end(), Vector6d::Zero());
      for (size_t j = 0; j < N; ++j) {
        V[j].setZero();
        gx[j].setZero();
        W[j].clear();
        if (!active_[j]) continue;
        const bool fixed_point = is_fixed_point(j);
        const Eigen::Vector3d& X = state.points[j];
        for (const int idx : obs_of_[j]) {
          const BundleObservation& o = problem_.observations[size_t(idx)];
          const PinholeCamera& cam = cameras_[size_t(o.camera)];
          const Eigen::Isometry3d& M = state.poses[size_t(o.pose)];
          const Eigen::Vector3d p_rig = M * X;
          const Eigen::Vector3d p_cam = cam.to_cam(p_rig);
          if (p_cam.z() <= 1e-9) continue;
          const Eigen::Vector2d e = cam.project(p_cam) - o.ideal_px;
          const double s2 = o.weight * inv_s2;
          const double a = s2 * huber_weight(std::sqrt(s2 * e.squaredNorm()), k);
          const Eigen::Matrix<double, 2, 3> Jc = cam.pixel_jacobian_rig(p_cam);
          const Eigen::Matrix<double, 2, 3> Jx = Jc * M.linear();
          if (!fixed_point) {
            V[j].noalias() += a * Jx.transpose() * Jx;
            gx[j].noalias() += a * Jx.transpose() * e;
          }
          const int f = free_index_[size_t(o.pose)];
          if (f < 0) continue;
          // Left perturbation of the pose: d p_rig = omega x p_rig + v.
          Eigen::Matrix<double, 2, 6> Jp;
          Jp.leftCols<3>() = -Jc * skew(p_rig);
          Jp.rightCols<3>() = Jc;
          U[size_t(f)].noalias() += a * Jp.transpose() * Jp;
          gp[size_t(f)].noalias() += a * Jp.transpose() * e;
          if (fixed_point) continue;
          if (W[j].empty() || W[j].back().first != f) W[j].emplace_back(f, Matrix63::Zero());
          W[j].back().second.noalias() += a * Jp.transpose() * Jx;
        }
      }
      // Levenberg-Marquardt steps until one lowers the cost (or the damping gives up).
      bool accepted = false;
      while (!accepted && lambda < 1e8) {
        Eigen::MatrixXd S = Eigen::MatrixXd::Zero(6 * F, 6 * F);
        Eigen::VectorXd b = Eigen::VectorXd::Zero(6 * F);
        for (int f = 0; f < F; ++f) {
          Matrix6d Uf = U[size_t(f)];
          Uf.diagonal() += lambda * Uf.diagonal() + Vector6d::Constant(1e-12);
          S.block<6, 6>(6 * f, 6 * f) += Uf;
          b.segment<6>(6 * f) -= gp[size_t(f)];
        }
        std::vector<Eigen::Matrix3d> Vinv(N);
        for (size_t j = 0; j < N; ++j) {
          if (!active_[j] || is_fixed_point(j)) continue;
          Eigen::Matrix3d Vd = V[j];
          Vd.diagonal() += lambda * Vd.diagonal() + Eigen::Vector3d::Constant(1e-9 * (V[j].trace() + 1e-12));
          Vinv[j] = Vd.inverse();
          if (!Vinv[j].allFinite()) {
            Vinv[j].setZero();
            continue;
          }
          // Schur complement: (U - W V^-1 W^T) dp = -gp + W V^-1 gx.
          for (const auto& [f, Wf] : W[j]) {
            const Matrix63 WV = Wf * Vinv[j];
            b.segment<6>(6 * f) += WV * gx[j];
            for (const auto& [g, Wg] : W[j]) S.block<6, 6>(6 * f, 6 * g) -= WV * Wg.transpose();
          }
        }
        Eigen::VectorXd dp = Eigen::VectorXd::Zero(6 * F);
        if (F > 0) {
          const Eigen::LDLT<Eigen::MatrixXd> ldlt(S);
          if (ldlt.info() != Eigen::Success) {
            lambda *= 10;
            continue;
          }
          dp = ldlt.solve(b);
          if (!dp.allFinite()) {
            lambda *= 10;
            continue;
          }
        }
        State trial = state;
        for (size_t i = 0; i < trial.poses.size(); ++i) {
          const int f = free_index_[i];
          if (f < 0) continue;
          const Eigen::Vector3d omega = dp.segment<3>(6 * f), v = dp.segment<3>(6 * f + 3);
          const Eigen::Matrix3d dR = so3_exp(omega);
          Eigen::Isometry3d& M = trial.poses[i];
          const Eigen::Matrix3d R = dR * M.linear();
          const Eigen::Vector3d t = dR * M.translation() + v;
          M.linear() = Eigen::Quaterniond(R).normalized().toRotationMatrix();
          M.translation() = t;
        }
        for (size_t j = 0; j < N; ++j) {
          if (!active_[j] || is_fixed_point(j)) continue;
          Eigen::Vector3d rhs = -gx[j];
          for (const auto& [f, Wf] : W[j]) rhs -= Wf.transpose() * dp.segment<6>(6 * f);
          trial.points[j] += Vinv[j] * rhs;
        }
        int trial_counted = 0;
        const auto [trial_cost, trial_squares] = cost(trial, trial_counted);
        if (trial_cost < current) {
          const double gain = (current - trial_cost) / std::max(current, 1e-300);
          state = std::move(trial);
          current = trial_cost;
          squares = trial_squares;
          counted = trial_counted;
          lambda = std::max(lambda * 0.1, 1e-7);
          accepted = true;
          ++summary.iterations;
          if (gain < 1e-7) it = options_.max_iterations;  // converged
        } else {
          lambda *= 10;
        }
      }
      if (!accepted) break;
    }
    if (counted > 0) summary.final_rms_px = options_.sigma_px * std::sqrt(squares / counted);
    for (size_t i = 0; i < problem.poses.size(); ++i)
      if (!problem.fixed[i]) problem.poses[i] = state.poses[i];
    for (size_t j = 0; j < N; ++j)
      if (active_[j] && !is_fixed_point(j)) problem.points[j] = state.points[j];
    return summary;
  }

 private:
  const std::vector<PinholeCamera>& cameras_;
  const BundleProblem& problem_;
  const BundleOptions& options_;
  std::vector<std::vector<int>> obs_of_;
  std::vector<std::uint8_t> active_;
  std::vector<int> free_index_;
  int free_count_ = 0;
};

}  // namespace

BundleSummary bundle_adjust(const std::vector<PinholeCamera>& cameras, BundleProblem& problem,
                            const BundleOptions& options) {
  Adjuster adjuster(cameras, problem, options);
  return adjuster.run(problem);
}

}  // namespace headtrack::estimation
