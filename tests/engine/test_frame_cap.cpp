// Map growth. Frame cap f_c (Kyme 2018 §2.3.4, database.frame_cap): a map takes no new landmarks
// once it is f_c frames old, counted from the frame that set its reference, so a map begun again
// after reset_reference() grows for its own first f_c frames. Keyframes: see below.
#include <gtest/gtest.h>

#include <random>

#include "pipeline/engine/tracker.hpp"
#include "tests/common/synthetic_face.hpp"

namespace headtrack {
namespace {
using test::Face;

Eigen::Isometry3d slow_motion(int frame) {
  Eigen::Isometry3d M = Eigen::Isometry3d::Identity();
  M.translation() = Eigen::Vector3d(0.0001, 0.00005, 0) * frame;
  return M;
}

// Map size after each frame: half the face in view for frames [0, 8) and [30, 38), all of it
// otherwise; the reference is reset before frame 30.
std::vector<int> map_sizes(int frame_cap, const EngineConfig& base = Face::config()) {
  Face face;
  EngineConfig config = base;
  config.database.frame_cap = frame_cap;
  Tracker tracker(face.rig, config);
  std::mt19937 rng(5);
  std::vector<int> sizes;
  for (int frame = 0; frame < 40; ++frame) {
    if (frame == 30) tracker.reset_reference();
    const bool half = frame < 8 || (frame >= 30 && frame < 38);
    auto f = face.observe(slow_motion(frame), 0, rng, 0.1, half ? 120 : 240);
    const auto r = tracker.track(frame, Face::t_ns(frame), f);
    EXPECT_NE(r.record.status, PoseStatus::lost) << "frame " << frame;
    sizes.push_back(r.database_size);
  }
  return sizes;
}

TEST(FrameCap, NoNewLandmarksOnceTheMapIsFcFramesOld) {
  const auto uncapped = map_sizes(0), capped = map_sizes(5);
  // Uncapped, the other half of the face joins the map when it comes into view (frame 8).
  ASSERT_GT(uncapped[8], uncapped[7] + 50);
  // Capped at 5 frames, it does not: the map holds what frames 0-5 saw.
  EXPECT_EQ(capped[8], capped[7]);
  EXPECT_EQ(capped[29], capped[5]);
}

TEST(FrameCap, AMapBegunAgainAfterAResetGrowsForItsOwnFirstFcFrames) {
  // The reset map is initialised at frame 30 from half the face; the cap counts from there, so
  // the rest still joins at frame 38 with a cap of 10 (frame 38 is 8 frames into that map), but
  // not with a cap of 5. Counted from frame 0, both would have been closed since frame 10.
  const auto cap10 = map_sizes(10), cap5 = map_sizes(5);
  EXPECT_LT(cap10[30], cap10[29]);  // the reset map starts from half the face
  EXPECT_GT(cap10[38], cap10[37] + 50);
  EXPECT_EQ(cap5[38], cap5[37]);
}

// Keyframes (database.keyframe_*): with the gate on, a set near the poses that added landmarks
// adds none unless its view holds much the map has not seen (keyframe_new_fraction) or the map
// is thin there (keyframe_min_inliers).
EngineConfig keyframes(double new_fraction, int min_inliers) {
  EngineConfig config = Face::config();
  config.database.keyframe_rotation_deg = 2;
  config.database.keyframe_translation_mm = 2;
  config.database.keyframe_new_fraction = new_fraction;
  config.database.keyframe_min_inliers = min_inliers;
  return config;
}

TEST(Keyframes, SkinNewlyInViewJoinsTheMapWithoutAMove) {
  // The head moves 0.11 mm per frame: frame 8, where the other half of the face comes into view,
  // is 0.9 mm from the reference, within the keyframe distance.
  const auto plain = map_sizes(0), gated = map_sizes(0, keyframes(0.2, 0)),
             blind = map_sizes(0, keyframes(1000, 0));
  ASSERT_GT(plain[8], plain[7] + 50);
  EXPECT_GT(gated[8], gated[7] + 50);  // half the face new: a new-view fraction of ~0.5
  // Without the fraction it waits for the head to move 2 mm (frame 18).
  EXPECT_EQ(blind[8], blind[7]);
  EXPECT_EQ(blind[17], blind[7]);
  EXPECT_GT(blind[29], blind[7] + 50);
}

TEST(Keyframes, AThinMapGrowsWhereverTheHeadIs) {
  // Under keyframe_min_inliers every set adds, as without the gate.
  const auto plain = map_sizes(0), thin = map_sizes(0, keyframes(1000, 1000000));
  EXPECT_EQ(thin, plain);
}
}  // namespace
}  // namespace headtrack
