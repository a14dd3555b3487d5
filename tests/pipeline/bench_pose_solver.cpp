// Micro-benchmark (not a test): median wall time of solve_pose, 200 correspondences, pet4 rig.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <vector>

#include "pipeline/estimation/pose_solver.hpp"
#include "synthetic_rig.hpp"

int main() {
  using namespace headtrack;
  using estimation::PoseSolution;
  using estimation::PoseSolverOptions;
  using estimation::PoseWorkspace;
  const auto scene = test::make_pet4_scene(150, 7);
  const Eigen::Isometry3d M_true = test::motion_about(
      scene.head_center, Eigen::Vector3d(0.05, -0.08, 0.03), Eigen::Vector3d(0.008, -0.005, 0.01));
  // A typical per-frame start: constant-velocity prediction off by ~1 deg / 3 mm.
  const Eigen::Isometry3d M_init =
      test::motion_about(scene.head_center, Eigen::Vector3d(0.01, -0.01, 0.005),
                         Eigen::Vector3d(0.002, 0.002, -0.001)) *
      M_true;
  const auto data = test::make_correspondences(scene, M_true, 200, 0.5, 0.2, 8);
  const auto cameras = estimation::make_pinhole_cameras(scene.rig);

  PoseWorkspace ws;
  PoseSolution sol;
  const PoseSolverOptions options;
  constexpr int kRuns = 1000;
  std::vector<double> us(kRuns);
  for (int warm = 0; warm < 20; ++warm) estimation::solve_pose(cameras, data.corr, M_init, options, ws, sol);
  for (int r = 0; r < kRuns; ++r) {
    const auto t0 = std::chrono::steady_clock::now();
    estimation::solve_pose(cameras, data.corr, M_init, options, ws, sol);
    const auto t1 = std::chrono::steady_clock::now();
    us[static_cast<std::size_t>(r)] = std::chrono::duration<double, std::micro>(t1 - t0).count();
  }
  std::sort(us.begin(), us.end());
  std::printf("solve_pose: %zu correspondences (20%% outliers, 0.5 px noise), %d runs\n",
              data.corr.size(), kRuns);
  std::printf("  median %.1f us, p10 %.1f us, p90 %.1f us, max %.1f us\n", us[kRuns / 2],
              us[kRuns / 10], us[kRuns * 9 / 10], us.back());
  std::printf("  status %s, %d inliers, %d iterations, converged %d, rms %.3f px\n",
              estimation::to_string(sol.status), sol.num_inliers, sol.iterations,
              sol.converged ? 1 : 0, sol.rms_px);
  return sol.ok() ? 0 : 1;
}
