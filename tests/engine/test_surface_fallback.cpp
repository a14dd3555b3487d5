// The surface fallback (pose.surface_fallback): sets whose descriptors no longer match the map,
// as in motion blur, while the views of the set still match each other, are registered by the
// shape of what they triangulate. Suspect, never in the map, and tracking resumes after them.
#include <gtest/gtest.h>

#include <random>

#include "pipeline/engine/tracker.hpp"
#include "tests/common/synthetic_face.hpp"

namespace headtrack {
namespace {
using test::Face;

// The cap with a nose-like ridge and a brow ridge: a paraboloid alone turns about its axis
// unseen, which the fallback refuses (tested below).
Face ridged_face() {
  Face face;
  for (auto& X : face.X) {
    const double x = X.x(), y = X.y();
    X.z() -= 0.012 * std::exp(-x * x / (2 * 0.008 * 0.008) - (y + 0.005) * (y + 0.005) / (2 * 0.02 * 0.02)) +
             0.004 * std::exp(-(y - 0.025) * (y - 0.025) / (2 * 0.005 * 0.005));
  }
  return face;
}

// Slow motion to frame 9, then 6 mm and 2 deg per set for sets 10-14 (a fast turn), slow again.
Eigen::Isometry3d motion(int frame) {
  const double fast = std::clamp(frame - 9, 0, 5);
  Eigen::Isometry3d M = Eigen::Isometry3d::Identity();
  M.linear() = Eigen::AngleAxisd((0.02 * frame + 2.0 * fast) * M_PI / 180, Eigen::Vector3d(0, 1, 0.2).normalized())
                   .toRotationMatrix();
  M.translation() = Eigen::Vector3d(0.0001, 0.00005, 0) * frame + Eigen::Vector3d(0.006, 0, 0) * fast;
  return M;
}

// Sets 11-13 "blurred": every point's descriptor replaced by another, the same in both views;
// there the head is also displaced by away_mm along the view from where the motion takes it.
std::vector<FrameResult> run(const Face& face, bool fallback, double away_mm = 0) {
  EngineConfig config = Face::config();
  config.pose.surface_fallback = fallback;
  Tracker tracker(face.rig, config);
  std::mt19937 rng(5);
  Face blurred = face;
  std::normal_distribution<float> n;
  for (auto& d : blurred.descriptor) {
    cv::Mat b(1, 128, CV_32F);
    for (int k = 0; k < 128; ++k) b.at<float>(0, k) = std::abs(n(rng));
    b /= cv::norm(b);
    d = b;  // a new buffer: `d = b / norm` would write into the one the copy shares with `face`
  }
  std::vector<FrameResult> results;
  for (int frame = 0; frame < 20; ++frame) {
    const bool blur = frame >= 11 && frame <= 13;
    const Eigen::Isometry3d M = blur ? Eigen::Translation3d(0, 0, 1e-3 * away_mm) * motion(frame) : motion(frame);
    auto f = (blur ? blurred : face).observe(M, 0, rng, 0.1);
    results.push_back(tracker.track(frame, Face::t_ns(frame), f));
  }
  return results;
}

TEST(SurfaceFallback, BlurredSetsAreRegisteredByShapeAndSuspect) {
  const Face face = ridged_face();
  const auto with = run(face, true), without = run(face, false);
  ASSERT_EQ(with[10].record.status, PoseStatus::ok);
  for (int frame = 11; frame <= 13; ++frame) {
    SCOPED_TRACE(frame);
    EXPECT_EQ(without[size_t(frame)].record.status, PoseStatus::lost);
    const auto& r = with[size_t(frame)];
    ASSERT_EQ(r.record.status, PoseStatus::suspect);
    EXPECT_TRUE(r.record.flags & kFlagSurfaceOnly);
    EXPECT_LT(Face::centre_error_mm(r.record, motion(frame)), 0.5);
    EXPECT_EQ(r.database_size, with[10].database_size);  // nothing added from it
  }
  // Tracked again, and as well, once the descriptors match.
  for (int frame = 15; frame < 20; ++frame) {
    SCOPED_TRACE(frame);
    EXPECT_EQ(with[size_t(frame)].record.status, PoseStatus::ok);
    EXPECT_LT(Face::centre_error_mm(with[size_t(frame)].record, motion(frame)), 0.3);
  }
}

TEST(SurfaceFallback, APointCloudOffTheMapsSurfaceIsNoPose) {
  // 15 mm from where the prediction expects it, the blurred head's points are beyond the
  // registration's reach (10 mm): no pose rather than a guess.
  const auto results = run(ridged_face(), true, 15);
  for (int frame = 11; frame <= 13; ++frame) {
    SCOPED_TRACE(frame);
    EXPECT_EQ(results[size_t(frame)].record.status, PoseStatus::lost);
    EXPECT_FALSE(results[size_t(frame)].record.flags & kFlagSurfaceOnly);
  }
  EXPECT_EQ(results[15].record.status, PoseStatus::ok);  // found again once it is recognised
}

}  // namespace
}  // namespace headtrack
