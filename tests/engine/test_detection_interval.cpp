// detector.interval: which frame sets skip keypoint detection, what a skipped set keeps, and
// that a skipped set the templates cannot track is detected by the pose stage itself. The
// accuracy of template-only frames is checked end to end in test_tracking_integration.cpp.
#include <gtest/gtest.h>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "pipeline/engine/tracker.hpp"
#include "tests/common/test_rig.hpp"

namespace headtrack {
namespace {

Rig stereo_rig() {
  Rig rig;
  rig.cameras = {test::yawed_camera("cam0", 10, {-0.03, 0, 0}), test::yawed_camera("cam1", -10, {0.03, 0, 0})};
  return rig;
}

// Blobs SIFT finds in any camera of the test rig.
cv::Mat textured_image(const CameraModel& camera, int seed) {
  cv::Mat image(camera.height, camera.width, CV_8U, cv::Scalar(110));
  cv::RNG rng(static_cast<uint64_t>(seed));
  for (int k = 0; k < 400; ++k)
    cv::circle(image, {rng.uniform(8, camera.width - 8), rng.uniform(8, camera.height - 8)}, rng.uniform(2, 6),
               cv::Scalar(rng.uniform(0, 255)), cv::FILLED);
  return image;
}

EngineConfig every_fourth() {
  EngineConfig config;
  config.detector.interval = 4;
  return config;
}

TEST(DetectionInterval, ASkippedSetKeepsOnlyItsImage) {
  Tracker tracker(stereo_rig(), every_fourth());
  const cv::Mat image = textured_image(tracker.rig().cameras[0], 1);
  FrameFeatures skipped, detected;
  tracker.detect(0, image, skipped, /*keypoints=*/false);
  EXPECT_TRUE(skipped.skipped);
  EXPECT_EQ(skipped.size(), 0u);
  ASSERT_EQ(skipped.image.size(), image.size());
  EXPECT_NE(skipped.image.data, image.data) << "an owned copy: camera buffers go back early";
  tracker.detect(0, image, detected);
  EXPECT_FALSE(detected.skipped);
  EXPECT_GT(detected.size(), 50u);
}

TEST(DetectionInterval, WithoutTemplateTrackingEverySetIsDetected) {
  EngineConfig config = every_fourth();
  config.pose.template_tracking = false;
  Tracker tracker(stereo_rig(), config);
  for (int set = 0; set < 10; ++set) EXPECT_TRUE(tracker.detection_due());
  FrameFeatures f;
  tracker.detect(0, textured_image(tracker.rig().cameras[0], 2), f, /*keypoints=*/false);
  EXPECT_FALSE(f.skipped);
  EXPECT_GT(f.size(), 50u);
}

TEST(DetectionInterval, EverySetIsDetectedUntilTrackingIsSteady) {
  Tracker interval_one(stereo_rig(), EngineConfig{});
  Tracker tracker(stereo_rig(), every_fourth());
  for (int set = 0; set < 10; ++set) {
    EXPECT_TRUE(interval_one.detection_due());
    EXPECT_TRUE(tracker.detection_due()) << "nothing tracked yet";
  }
}

TEST(DetectionInterval, ASkippedSetTheTemplatesCannotTrackIsDetectedInThePoseStage) {
  // No map yet: templates cannot track anything, so estimate_pose() detects the set's kept
  // images itself and goes on as for a detected set.
  Tracker tracker(stereo_rig(), every_fourth());
  std::vector<FrameFeatures> features(2);
  for (int c = 0; c < 2; ++c)
    tracker.detect(c, textured_image(tracker.rig().cameras[size_t(c)], 3 + c), features[size_t(c)], false);
  const FrameResult r = tracker.track(0, 1'000'000'000, features);
  EXPECT_FALSE(r.template_only);
  EXPECT_GT(r.features, 100);
  EXPECT_GT(r.times.detect_ms, 0.0);
}

}  // namespace
}  // namespace headtrack
