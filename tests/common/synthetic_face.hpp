// A synthetic face for engine tests: SIFT-like keypoints with descriptors on a textured cap that
// a pose moves and an expression deforms, without rendering images.
#pragma once
#include <Eigen/Geometry>
#include <cmath>
#include <opencv2/core.hpp>
#include <random>
#include <vector>

#include "pipeline/engine/tracker.hpp"
#include "tests/common/test_rig.hpp"

namespace headtrack::test {

// A face-sized cap (10 x 8 cm, 0.15 m from a converging stereo pair) of 240 textured points; the
// upper ones form a "brow" band that can slide up by up to brow_mm (Gaussian falloff, sigma
// 15 mm around y = +25 mm), like headtrack-sim's eyebrow event.
struct Face {
  Rig rig;
  std::vector<Eigen::Vector3d> X;
  std::vector<cv::Mat> descriptor;
  Face() {
    rig.cameras = {yawed_camera("cam0", 10, {-0.025, 0, 0}),
                   yawed_camera("cam1", -10, {0.025, 0, 0})};
    std::mt19937 rng(21);
    std::uniform_real_distribution<double> u(-1, 1);
    std::normal_distribution<float> n;
    while (X.size() < 240) {
      const double x = 0.05 * u(rng), y = 0.04 * u(rng);
      X.push_back({x, y, 0.15 + 0.5 * (x * x + y * y) / 0.1});
      cv::Mat d(1, 128, CV_32F);
      for (int k = 0; k < 128; ++k) d.at<float>(0, k) = std::abs(n(rng));
      descriptor.push_back(d / cv::norm(d));
    }
  }
  // Engine settings for tracking it: no working volume, the cap is not a head in a scanner.
  static EngineConfig config() {
    EngineConfig c;
    c.masks.volume = "none";
    return c;
  }
  // Frame sets at 30 Hz from t = 1 s.
  static int64_t t_ns(int frame) { return 1'000'000'000 + frame * 33'333'333LL; }
  // How far a reported pose puts the cap's centre from where the true motion M_true took it (mm).
  static double centre_error_mm(const PoseRecord& record, const Eigen::Isometry3d& M_true) {
    Eigen::Isometry3d M = Eigen::Isometry3d::Identity();
    M.linear() = record.q.toRotationMatrix();
    M.translation() = record.t_mm * 1e-3;
    const Eigen::Vector3d centre(0, 0, 0.15);
    return (M * centre - M_true * centre).norm() * 1e3;
  }
  std::vector<FrameFeatures> observe(const Eigen::Isometry3d& M, double brow_mm, std::mt19937& rng,
                                     double noise_px = 0.1, size_t visible = 240) const {
    std::normal_distribution<double> noise(0, noise_px);
    std::vector<FrameFeatures> f(rig.cameras.size());
    for (size_t i = 0; i < X.size() && i < visible; ++i) {
      const double dy = X[i].y() - 0.025;
      const Eigen::Vector3d skin =
          X[i] + Eigen::Vector3d(0, 1e-3 * brow_mm * std::exp(-dy * dy / (2 * 0.015 * 0.015)), 0);
      for (size_t c = 0; c < rig.cameras.size(); ++c) {
        const auto px = rig.cameras[c].project_rig(M * skin);
        if (!px || !rig.cameras[c].in_image(*px)) continue;
        f[c].keypoints.emplace_back(
            cv::Point2f(float(px->x() + noise(rng)), float(px->y() + noise(rng))), 4.f);
        f[c].descriptors.push_back(descriptor[i]);
      }
    }
    for (size_t c = 0; c < f.size(); ++c) compute_ideal_pixels(rig.cameras[c], f[c]);
    return f;
  }
};

}  // namespace headtrack::test
