// The static scene (head coil, headrest) against the head: the registry of static points, the
// tracker following a head that is the smaller of two rigid groups in view, and the gate that
// reports a pose held by a collapsed fraction of its usual support as lost.
#include <gtest/gtest.h>

#include <random>

#include "pipeline/engine/static_scene.hpp"
#include "pipeline/engine/tracker.hpp"
#include "tests/common/test_rig.hpp"

namespace headtrack {
namespace {

TEST(StaticScene, FindsPointsWithinItsRadiusOnly) {
  StaticScene s(0.004);
  EXPECT_FALSE(s.contains({0, 0, 0}));
  s.add({0.10, -0.02, 0.30});
  s.add({std::nan(""), 0, 0});  // ignored
  EXPECT_EQ(s.size(), 1u);
  EXPECT_TRUE(s.contains({0.10, -0.02, 0.30}));
  EXPECT_TRUE(s.contains({0.1035, -0.02, 0.30}));  // 3.5 mm, across a cell boundary
  EXPECT_FALSE(s.contains({0.1045, -0.02, 0.30}));
  EXPECT_FALSE(s.contains({-0.10, -0.02, 0.30}));
  EXPECT_FALSE(s.contains({0.10, -0.02, std::nan("")}));
  s.clear();
  EXPECT_FALSE(s.contains({0.10, -0.02, 0.30}));
}

TEST(StaticScene, PointsOfASeparateObjectCoverTheirSurroundings) {
  StaticScene s(0.004, 0.0075);
  s.add({0, 0, 0.14}, /*wide=*/true);  // found by the two-motion split (a coil)
  s.add({0.05, 0, 0.14});              // found by its votes
  EXPECT_TRUE(s.contains({0.007, 0, 0.14}));
  EXPECT_FALSE(s.contains({0.008, 0, 0.14}));
  EXPECT_TRUE(s.contains({0.0535, 0, 0.14}));
  EXPECT_FALSE(s.contains({0.0545, 0, 0.14}));
}

struct Point {
  Eigen::Vector3d X;
  cv::Mat descriptor;
  bool head;
};

// A forehead patch (60 points on a cap ~0.12 m away) seen through a static frame with 150 points
// around it 3 cm nearer the cameras, everything inside the working volume: the MRI rig's coil.
struct Scene {
  Rig rig;
  std::vector<Point> points;
  explicit Scene(int static_points) {
    rig.cameras = {test::yawed_camera("cam0", 12, {-0.025, 0, 0}),
                   test::yawed_camera("cam1", -12, {0.025, 0, 0})};
    std::mt19937 rng(11);
    std::uniform_real_distribution<double> u(-1, 1);
    std::normal_distribution<float> n;
    auto descriptor = [&] {
      cv::Mat d(1, 128, CV_32F);
      for (int k = 0; k < 128; ++k) d.at<float>(0, k) = std::abs(n(rng));
      return cv::Mat(d / cv::norm(d));
    };
    while (points.size() < 60) {
      const double x = 0.025 * u(rng), y = 0.02 * u(rng);
      points.push_back({{x, y, 0.12 + 0.5 * (x * x + y * y) / 0.08}, descriptor(), true});
    }
    for (int i = 0; i < static_points; ++i) {
      // A frame around the head, 3-5 cm nearer the cameras.
      const double a = M_PI * u(rng), r = 0.035 + 0.005 * u(rng);
      points.push_back({{r * std::cos(a), r * std::sin(a), 0.09 + 0.005 * u(rng)}, descriptor(), false});
    }
  }
  std::vector<FrameFeatures> observe(const Eigen::Isometry3d& M_head, std::mt19937& rng) const {
    std::normal_distribution<double> noise(0, 0.05);
    std::vector<FrameFeatures> f(rig.cameras.size());
    for (const auto& p : points) {
      const Eigen::Vector3d X = p.head ? Eigen::Vector3d(M_head * p.X) : p.X;
      for (size_t c = 0; c < rig.cameras.size(); ++c) {
        const auto px = rig.cameras[c].project_rig(X);
        if (!px || !rig.cameras[c].in_image(*px)) continue;
        f[c].keypoints.emplace_back(cv::Point2f(float(px->x() + noise(rng)), float(px->y() + noise(rng))), 4.f);
        f[c].descriptors.push_back(p.descriptor);
      }
    }
    for (size_t c = 0; c < f.size(); ++c) compute_ideal_pixels(rig.cameras[c], f[c]);
    return f;
  }
};

const Eigen::Vector3d kHeadCentre(0, 0, 0.2);

// Still for 5 frames (head and frame enter the map together), then steps of 1 mm and 0.2 deg
// about the head's centre every 3 frames, like the robot steps of Kyme 2020 §2.C.
Eigen::Isometry3d head_motion(int frame) {
  const int step = std::max(0, (frame - 2) / 3);
  const Eigen::Isometry3d pivot{Eigen::Translation3d(kHeadCentre)};
  Eigen::Isometry3d R = Eigen::Isometry3d::Identity();
  R.linear() = Eigen::AngleAxisd(0.2 * step * M_PI / 180, Eigen::Vector3d(0.3, 1, 0).normalized()).toRotationMatrix();
  Eigen::Isometry3d M = pivot * R * pivot.inverse();
  M.pretranslate(Eigen::Vector3d(0.0008, -0.0005, 0.0003) * step);
  return M;
}

// How far the pose puts the head's centre from where the motion took it (mm).
double centre_error_mm(const PoseRecord& r, const Eigen::Isometry3d& M_true) {
  Eigen::Isometry3d M = Eigen::Isometry3d::Identity();
  M.linear() = r.q.toRotationMatrix();
  M.translation() = r.t_mm * 1e-3;
  return (M * kHeadCentre - M_true * kHeadCentre).norm() * 1e3;
}

EngineConfig engine_config() {
  EngineConfig config;
  config.masks.volume = "none";  // the static frame is inside the working volume, like a coil
  config.database.separate_static_motion = true;
  // The separating frame still has ~30 % outliers (the rest of the static frame); it must update
  // the map, which is what removes the static landmarks.
  config.database.max_update_outlier_fraction = 0.4;
  return config;
}

TEST(StaticSceneSeparation, TrackerFollowsTheHeadNotTheLargerStaticFrame) {
  Scene scene(150);
  Tracker tracker(scene.rig, engine_config());
  std::mt19937 rng(3);
  double worst_mm = 0;
  for (int frame = 0; frame < 30; ++frame) {
    auto features = scene.observe(head_motion(frame), rng);
    const auto r = tracker.track(frame, 1'000'000'000 + frame * 16'666'667LL, features);
    ASSERT_NE(r.record.status, PoseStatus::lost) << "frame " << frame;
    if (frame < 8) continue;  // the first step is the one that separates the two groups
    worst_mm = std::max(worst_mm, centre_error_mm(r.record, head_motion(frame)));
  }
  EXPECT_LT(worst_mm, 0.15);  // locked onto the frame it would be 1 mm per step
  // The static frame has left the map: no landmark sits at a static point any more.
  int static_in_map = 0;
  for (const auto& l : tracker.database().landmarks()) {
    if (!l.alive) continue;
    for (const auto& p : scene.points)
      if (!p.head && (l.X_static_rig - p.X).norm() < 0.001) ++static_in_map;
  }
  EXPECT_LE(static_in_map, 5);
}

TEST(StaticSceneSeparation, StillHeadKeepsItsWholeMap) {
  Scene scene(150);
  Tracker tracker(scene.rig, engine_config());
  std::mt19937 rng(5);
  for (int frame = 0; frame < 15; ++frame) {
    auto features = scene.observe(Eigen::Isometry3d::Identity(), rng);
    const auto r = tracker.track(frame, 1'000'000'000 + frame * 16'666'667LL, features);
    ASSERT_EQ(r.record.status, PoseStatus::ok) << "frame " << frame;
    EXPECT_LT(centre_error_mm(r.record, Eigen::Isometry3d::Identity()), 0.02);
  }
  // Nothing moved, so nothing could be told apart: every point is still mapped.
  EXPECT_GE(tracker.database().alive_count(), 200u);
}

// Keeps every n-th feature of each camera (a view mostly covered, or mostly out of the map).
void thin_out(std::vector<FrameFeatures>& features, int keep_every) {
  for (auto& f : features) {
    FrameFeatures t;
    for (size_t i = 0; i < f.size(); i += size_t(keep_every)) {
      t.keypoints.push_back(f.keypoints[i]);
      t.descriptors.push_back(f.descriptors.row(int(i)));
      t.ideal_px.push_back(f.ideal_px[i]);
    }
    f = std::move(t);
  }
}

TEST(SupportCollapse, PoseHeldByAFewInliersIsLostUntilTheViewSettles) {
  Scene scene(150);
  EngineConfig config;
  config.masks.volume = "none";
  Tracker tracker(scene.rig, config);
  std::mt19937 rng(9);
  int frame = 0;
  for (; frame < 10; ++frame) {
    auto features = scene.observe(Eigen::Isometry3d::Identity(), rng);
    ASSERT_EQ(tracker.track(frame, frame * 16'666'667LL, features).record.status, PoseStatus::ok);
  }
  // Suddenly a tenth of the support: lost, flagged, not a pose.
  auto few = scene.observe(Eigen::Isometry3d::Identity(), rng);
  thin_out(few, 10);
  const auto r = tracker.track(frame, frame * 16'666'667LL, few);
  ++frame;
  EXPECT_EQ(r.record.status, PoseStatus::lost);
  EXPECT_TRUE(r.record.flags & kFlagInsufficientPoints);
  // The same reduced view for a while: accepted once it is what the recent frames look like.
  int first_tracked = -1;
  for (int k = 0; k < 15 && first_tracked < 0; ++k, ++frame) {
    auto f = scene.observe(Eigen::Isometry3d::Identity(), rng);
    thin_out(f, 10);
    if (tracker.track(frame, frame * 16'666'667LL, f).record.status != PoseStatus::lost) first_tracked = k;
  }
  EXPECT_GE(first_tracked, 0);
  EXPECT_LE(first_tracked, 10);
}

}  // namespace
}  // namespace headtrack
