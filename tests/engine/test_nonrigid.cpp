// Facial expressions (Kyme 2018 §2.3.3): a patch of the mapped skin slides against the head, as
// the brows do in a raise. The pose must stay with the rigid rest, not follow the patch.
#include <gtest/gtest.h>

#include <random>

#include "pipeline/engine/tracker.hpp"
#include "tests/common/test_rig.hpp"

namespace headtrack {
namespace {

// A face-sized cap (10 x 8 cm, 0.15 m from a converging stereo pair) of 240 textured points; the
// upper ones form a "brow" band that can slide up by up to brow_mm (Gaussian falloff, sigma
// 15 mm around y = +25 mm), like headtrack-sim's eyebrow event.
struct Face {
  Rig rig;
  std::vector<Eigen::Vector3d> X;
  std::vector<cv::Mat> descriptor;
  Face() {
    rig.cameras = {test::yawed_camera("cam0", 10, {-0.025, 0, 0}),
                   test::yawed_camera("cam1", -10, {0.025, 0, 0})};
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
  std::vector<FrameFeatures> observe(const Eigen::Isometry3d& M, double brow_mm, std::mt19937& rng) const {
    std::normal_distribution<double> noise(0, 0.1);
    std::vector<FrameFeatures> f(rig.cameras.size());
    for (size_t i = 0; i < X.size(); ++i) {
      const double dy = X[i].y() - 0.025;
      const Eigen::Vector3d skin = X[i] + Eigen::Vector3d(0, 1e-3 * brow_mm * std::exp(-dy * dy / (2 * 0.015 * 0.015)), 0);
      for (size_t c = 0; c < rig.cameras.size(); ++c) {
        const auto px = rig.cameras[c].project_rig(M * skin);
        if (!px || !rig.cameras[c].in_image(*px)) continue;
        f[c].keypoints.emplace_back(cv::Point2f(float(px->x() + noise(rng)), float(px->y() + noise(rng))), 4.f);
        f[c].descriptors.push_back(descriptor[i]);
      }
    }
    for (size_t c = 0; c < f.size(); ++c) compute_ideal_pixels(rig.cameras[c], f[c]);
    return f;
  }
};

// Slow head motion (0.1 mm and 0.02 deg per frame) and a brow raise to 4 mm from frame 10 to 30.
Eigen::Isometry3d motion(int frame) {
  Eigen::Isometry3d M = Eigen::Isometry3d::Identity();
  M.linear() = Eigen::AngleAxisd(0.02 * frame * M_PI / 180, Eigen::Vector3d(0, 1, 0.2).normalized()).toRotationMatrix();
  M.translation() = Eigen::Vector3d(0.0001, 0.00005, 0) * frame;
  return M;
}
double brow(int frame) { return frame < 10 ? 0.0 : 4.0 * std::min(1.0, (frame - 10) / 20.0); }

// Error of the cap's centre per frame (mm); 1e9 for a lost frame.
std::vector<double> centre_errors(bool region_rejection) {
  Face face;
  EngineConfig config;
  config.masks.volume = "none";
  config.pose.region_rejection = region_rejection;
  Tracker tracker(face.rig, config);
  std::mt19937 rng(4);
  std::vector<double> errors;
  const Eigen::Vector3d centre(0, 0, 0.15);
  for (int frame = 0; frame < 36; ++frame) {
    auto f = face.observe(motion(frame), brow(frame), rng);
    const auto r = tracker.track(frame, 1'000'000'000 + frame * 33'333'333LL, f);
    Eigen::Isometry3d M = Eigen::Isometry3d::Identity();
    M.linear() = r.record.q.toRotationMatrix();
    M.translation() = r.record.t_mm * 1e-3;
    errors.push_back(r.record.status == PoseStatus::lost ? 1e9 : (M * centre - motion(frame) * centre).norm() * 1e3);
  }
  return errors;
}

TEST(NonRigidRegions, PoseStaysWithTheRigidFaceDuringABrowRaise) {
  const auto with = centre_errors(true), without = centre_errors(false);
  // Before the brows move both agree; once the raise is under way (frame 16 on: 1.2-4 mm of
  // brow) the regions that move are out of the solve and stay out while raised.
  double worst_with = 0, mean_with = 0, mean_without = 0;
  for (int f = 0; f < 36; ++f) {
    worst_with = std::max(worst_with, with[size_t(f)]);
    if (f < 16) continue;
    mean_with += with[size_t(f)] / 20;
    mean_without += without[size_t(f)] / 20;
  }
  std::printf("brow raise, frames 16-35: mean centre error %.3f mm with region rejection, %.3f mm without; worst %.3f mm\n",
              mean_with, mean_without, worst_with);
  EXPECT_LT(mean_with, 0.5 * mean_without);  // measured 0.26 against 0.70 mm
  EXPECT_LT(mean_with, 0.35);
  EXPECT_LT(worst_with, 1.0);  // measured 0.77 mm, at the onset before the patch is significant
}
}  // namespace
}  // namespace headtrack
