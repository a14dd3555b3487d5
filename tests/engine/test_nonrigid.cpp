// Facial expressions (Kyme 2018 §2.3.3): a patch of the mapped skin slides against the head, as
// the brows do in a raise. The pose must stay with the rigid rest, not follow the patch.
#include <gtest/gtest.h>

#include <random>

#include "pipeline/engine/tracker.hpp"
#include "tests/common/synthetic_face.hpp"

namespace headtrack {
namespace {
using test::Face;

// Slow head motion (0.1 mm and 0.02 deg per frame) and a brow raise to 4 mm from frame 10 to 30,
// held after.
Eigen::Isometry3d motion(int frame) {
  Eigen::Isometry3d M = Eigen::Isometry3d::Identity();
  M.linear() = Eigen::AngleAxisd(0.02 * frame * M_PI / 180, Eigen::Vector3d(0, 1, 0.2).normalized()).toRotationMatrix();
  M.translation() = Eigen::Vector3d(0.0001, 0.00005, 0) * frame;
  return M;
}
double brow(int frame) { return frame < 10 ? 0.0 : 4.0 * std::min(1.0, (frame - 10) / 20.0); }

// Error of the cap's centre per frame (mm); 1e9 for a lost frame. Keypoints carry noise_px of
// Gaussian noise per coordinate.
std::vector<double> centre_errors(bool region_rejection, double noise_px = 0.1, int frames = 36) {
  Face face;
  EngineConfig config = Face::config();
  config.pose.region_rejection = region_rejection;
  Tracker tracker(face.rig, config);
  std::mt19937 rng(4);
  std::vector<double> errors;
  for (int frame = 0; frame < frames; ++frame) {
    auto f = face.observe(motion(frame), brow(frame), rng, noise_px);
    const auto r = tracker.track(frame, Face::t_ns(frame), f);
    errors.push_back(r.record.status == PoseStatus::lost ? 1e9 : Face::centre_error_mm(r.record, motion(frame)));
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

// The raise held for 30 frames (to frame 59), with 0.3 px of noise: a removed region's shift is
// less significant from frame to frame. One that still moved by more than
// pose.region_min_shift_mm must stay out even when its chi^2 is small; let back in, the solve
// followed the raised brow for some frames (measured: mean 1.21 mm, worst 3.03 mm, against
// 0.27 / 0.47 mm).
TEST(NonRigidRegions, ARegionStillShiftedStaysOutWhileTheRaiseIsHeld) {
  const auto with = centre_errors(true, 0.3, 60);
  double worst = 0, mean = 0;
  for (int f = 16; f < 60; ++f) {
    worst = std::max(worst, with[size_t(f)]);
    mean += with[size_t(f)] / 44;
  }
  std::printf("brow raise held, 0.3 px noise, frames 16-59: mean centre error %.3f mm, worst %.3f mm\n", mean, worst);
  EXPECT_LT(mean, 0.45);
  EXPECT_LT(worst, 1.0);
}
// Most of the map out of sight at once (the head turned to a new view): the pose on the few left
// is suspect, does not grow the map, and the next set is relocalised against the whole map
// rather than tracked on from it (Tracker::estimate_pose, pose.min_support_fraction).
TEST(WeakSupport, APoseOnAFewOfTheUsualInliersIsSuspectAndTheNextIsRelocalised) {
  Face face;
  EngineConfig config = Face::config();
  Tracker tracker(face.rig, config);
  std::mt19937 rng(9);
  std::vector<FrameResult> results;
  for (int frame = 0; frame < 16; ++frame) {
    auto f = face.observe(motion(frame), 0, rng, 0.1, frame < 10 ? 240 : 40);
    results.push_back(tracker.track(frame, Face::t_ns(frame), f));
  }
  ASSERT_EQ(results[9].record.status, PoseStatus::ok);
  const int map_before = results[9].database_size;
  for (int frame = 10; frame < 16; ++frame) {
    const auto& r = results[size_t(frame)];
    SCOPED_TRACE(frame);
    // Still tracked: ~80 of the usual ~480 inliers, and the pose is right.
    ASSERT_NE(r.record.status, PoseStatus::lost);
    EXPECT_LT(Face::centre_error_mm(r.record, motion(frame)), 0.3);
    EXPECT_LE(r.database_size, map_before);
  }
  // The recent median follows the new view within ~8 sets; until then each set is weak.
  for (int frame = 10; frame < 13; ++frame) {
    const auto& r = results[size_t(frame)];
    SCOPED_TRACE(frame);
    EXPECT_EQ(r.record.status, PoseStatus::suspect);
    EXPECT_TRUE(r.record.flags & kFlagInsufficientPoints);
    if (frame > 10) {
      EXPECT_TRUE(r.record.flags & kFlagNoPrediction);
    }
  }
}

// A head seen on a few landmarks only is relocalised set after set; one of those relocalisations
// that lands degrees away from the sets around it, while the head barely moves, is a consensus of
// a few mismatches, and is lost rather than reported (pose.weak_relocalisation_jump_fraction; pet4
// laser 300 frames, seed 7: 3-6 deg off, 5-11 mm on the brain, among sets 0.6 mm off).
std::vector<FrameResult> weak_relocalisations(double weak_jump_fraction) {
  Face face;
  EngineConfig config = Face::config();
  config.pose.weak_relocalisation_jump_fraction = weak_jump_fraction;
  Tracker tracker(face.rig, config);
  std::mt19937 rng(9);
  std::vector<FrameResult> results;
  for (int frame = 0; frame < 16; ++frame) {
    Eigen::Isometry3d M = motion(frame);
    // Set 13 shows its few landmarks where a pose 4 deg turned about the cap's centre puts them.
    const Eigen::Vector3d centre = M * Eigen::Vector3d(0, 0, 0.15);
    if (frame == 13)
      M = Eigen::Translation3d(centre) * Eigen::AngleAxisd(4 * M_PI / 180, Eigen::Vector3d::UnitY()) *
          Eigen::Translation3d(-centre) * M;
    auto f = face.observe(M, 0, rng, 0.1, frame < 10 ? 240 : 8);
    results.push_back(tracker.track(frame, Face::t_ns(frame), f));
  }
  return results;
}

TEST(WeakSupport, AWeakRelocalisationFarFromTheSetsBeforeIsLost) {
  const auto gated = weak_relocalisations(0.2), ungated = weak_relocalisations(1.0);
  for (int frame = 10; frame < 16; ++frame) {
    SCOPED_TRACE(frame);
    std::printf("set %d: %s %s / %s %s\n", frame, to_string(gated[size_t(frame)].record.status),
                describe_flags(gated[size_t(frame)].record.flags).c_str(),
                to_string(ungated[size_t(frame)].record.status),
                describe_flags(ungated[size_t(frame)].record.flags).c_str());
  }
  // Sets 11-12 and 14-15 are weak relocalisations at the right pose; 13 is 4 deg off.
  for (int frame : {11, 12, 14, 15}) {
    SCOPED_TRACE(frame);
    ASSERT_NE(gated[size_t(frame)].record.status, PoseStatus::lost);
    EXPECT_TRUE(gated[size_t(frame)].record.flags & kFlagRelocalized);
    EXPECT_LT(gated[size_t(frame)].record.inliers, 3 * Face::config().pose.min_inliers);
    EXPECT_LT(Face::centre_error_mm(gated[size_t(frame)].record, motion(frame)), 0.5);
  }
  EXPECT_EQ(gated[13].record.status, PoseStatus::lost);
  EXPECT_TRUE(gated[13].record.flags & kFlagJumpRejected);
  // Under the plain jump gate (10 deg per set) the wrong pose is reported.
  EXPECT_NE(ungated[13].record.status, PoseStatus::lost);
}
}  // namespace
}  // namespace headtrack
