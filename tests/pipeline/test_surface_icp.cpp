// Point-to-plane surface registration (the tracker's last resort for blurred sets): it recovers
// a face-like surface's pose from a start ~8 mm and 7 deg off with noise and background points,
// and refuses what has a sliding direction (a plane) or nothing near the map.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "pipeline/estimation/surface_icp.hpp"

namespace headtrack::estimation {
namespace {

// A face-sized curved patch: an ellipsoid cap 60 x 80 mm with a nose-like ridge and a brow
// ridge, so no rotation slides it along itself (a rotationally symmetric bump would).
double face_height(double x, double y) {
  return -(x * x) / (2 * 0.07) - (y * y) / (2 * 0.09) +
         0.012 * std::exp(-(x * x) / (2 * 0.006 * 0.006) - (y + 0.005) * (y + 0.005) / (2 * 0.015 * 0.015)) +
         0.004 * std::exp(-(y - 0.022) * (y - 0.022) / (2 * 0.004 * 0.004)) + 0.5;
}

// Sampled every ~2.5 mm, as the map's landmarks are.
std::vector<Eigen::Vector3d> face_like_surface() {
  std::vector<Eigen::Vector3d> pts;
  for (double x = -0.03; x <= 0.03; x += 0.0025)
    for (double y = -0.04; y <= 0.04; y += 0.0025) pts.emplace_back(x, y, face_height(x, y));
  return pts;
}

Eigen::Isometry3d pose(double rx_deg, double ry_deg, double rz_deg, const Eigen::Vector3d& t_m) {
  Eigen::Isometry3d M = Eigen::Isometry3d::Identity();
  M.linear() = (Eigen::AngleAxisd(rz_deg * M_PI / 180, Eigen::Vector3d::UnitZ()) *
                Eigen::AngleAxisd(ry_deg * M_PI / 180, Eigen::Vector3d::UnitY()) *
                Eigen::AngleAxisd(rx_deg * M_PI / 180, Eigen::Vector3d::UnitX()))
                   .toRotationMatrix();
  M.translation() = t_m;
  return M;
}

double rotation_deg(const Eigen::Isometry3d& A, const Eigen::Isometry3d& B) {
  return Eigen::AngleAxisd(A.linear() * B.linear().transpose()).angle() * 180 / M_PI;
}

TEST(SurfaceIcp, RecoversAFaceFromAnOffStartWithNoiseAndBackground) {
  const auto model = face_like_surface();
  // Offsets about the patch's centre, as a head turns.
  const Eigen::Vector3d centre(0, 0, 0.5);
  const Eigen::Isometry3d M_true = Eigen::Translation3d(centre) * pose(4, -12, 3, Eigen::Vector3d(0.02, -0.01, 0.015)) *
                                   Eigen::Translation3d(-centre);
  std::mt19937 rng(7);
  std::normal_distribution<double> noise(0, 0.0003);
  std::uniform_real_distribution<double> u(-0.06, 0.06), shift(-0.00125, 0.00125);
  std::vector<Eigen::Vector3d> data;
  // Every second point of the surface, resampled off the model's points, with 0.3 mm noise.
  for (size_t i = 0; i < model.size(); i += 2) {
    Eigen::Vector3d p = model[i] + Eigen::Vector3d(shift(rng), shift(rng), 0);
    p.z() = face_height(p.x(), p.y());
    data.push_back(M_true * p + Eigen::Vector3d(noise(rng), noise(rng), noise(rng)));
  }
  const size_t on_surface = data.size();
  for (int k = 0; k < 150; ++k) data.push_back(centre + Eigen::Vector3d(u(rng), u(rng), 0.05 + u(rng)));  // background
  const Eigen::Isometry3d start = Eigen::Translation3d(centre) * pose(-3, 5, -4, Eigen::Vector3d(-0.005, 0.004, 0.004)) *
                                  Eigen::Translation3d(-centre) * M_true;
  const SurfaceIcpResult r = align_surface(model, data, start);
  ASSERT_TRUE(r.converged);
  EXPECT_LT((r.M * centre - M_true * centre).norm(), 1e-4);  // 0.1 mm at the patch's centre
  EXPECT_LT(rotation_deg(r.M, M_true), 0.2);  // measured 0.10 deg: a fallback, not the reprojection solve
  EXPECT_GT(r.inliers, int(0.85 * double(on_surface)));
  EXPECT_LT(r.inliers, int(on_surface) + 20);  // background mostly off the surface
  EXPECT_LT(r.rms_m, 0.0005);
}

TEST(SurfaceIcp, ExactDataConvergeToTheExactPose) {
  const auto model = face_like_surface();
  const Eigen::Isometry3d M_true = pose(2, 3, -1, Eigen::Vector3d(0.004, 0.002, -0.003));
  std::vector<Eigen::Vector3d> data;
  for (const auto& X : model) data.push_back(M_true * X);
  Eigen::Isometry3d start = M_true;
  start.translation() += Eigen::Vector3d(0.002, 0, 0);
  const SurfaceIcpResult r = align_surface(model, data, start);
  ASSERT_TRUE(r.converged);
  EXPECT_LT((r.M.matrix() - M_true.matrix()).norm(), 1e-6);
  EXPECT_EQ(r.inliers, int(model.size()));
}

TEST(SurfaceIcp, RefusesAPlaneItCouldSlideAlong) {
  std::vector<Eigen::Vector3d> plane;
  for (double x = -0.03; x <= 0.03; x += 0.0025)
    for (double y = -0.04; y <= 0.04; y += 0.0025) plane.emplace_back(x, y, 0.5);
  std::vector<Eigen::Vector3d> data;
  for (const auto& X : plane) data.push_back(X + Eigen::Vector3d(0.003, 0, 0.001));
  const SurfaceIcpResult r = align_surface(plane, data, Eigen::Isometry3d::Identity());
  EXPECT_FALSE(r.converged);
  EXPECT_GT(r.condition, 1e8);
}

TEST(SurfaceIcp, NothingNearTheMapIsNoPose) {
  const auto model = face_like_surface();
  std::vector<Eigen::Vector3d> data;
  for (const auto& X : model) data.push_back(X + Eigen::Vector3d(0, 0, 0.2));  // 20 cm away
  const SurfaceIcpResult r = align_surface(model, data, Eigen::Isometry3d::Identity());
  EXPECT_FALSE(r.converged);
  EXPECT_EQ(r.inliers, 0);
  // Too little input, and non-finite points, are handled.
  EXPECT_FALSE(align_surface(model, std::vector<Eigen::Vector3d>{}, Eigen::Isometry3d::Identity()).converged);
  std::vector<Eigen::Vector3d> nan_data(50, Eigen::Vector3d::Constant(std::nan("")));
  EXPECT_FALSE(align_surface(model, nan_data, Eigen::Isometry3d::Identity()).converged);
}

}  // namespace
}  // namespace headtrack::estimation
