// Map refinement (map_refiner.hpp): landmarks a set added at its pose error, and that pose, come
// back to the truth once later sets see them with the reference landmarks; the reference
// landmarks hold still; a disabled refiner or one without a later set changes nothing.
#include <gtest/gtest.h>

#include <random>

#include "pipeline/engine/map_refiner.hpp"
#include "tests/pipeline/synthetic_rig.hpp"

namespace headtrack {
namespace {

using test::motion_about;

cv::Mat descriptor() { return cv::Mat(1, 128, CV_32F, cv::Scalar(1.0f / std::sqrt(128.0f))); }

struct World {
  test::SyntheticScene scene = test::make_mri2_scene(400, 5);
  std::vector<estimation::PinholeCamera> cameras = estimation::make_pinhole_cameras(scene.rig);
  LandmarkDatabase db;
  std::vector<int> landmark_of;  // scene point -> database index, -1 = not in the map
  World() : landmark_of(scene.X_ref.size(), -1) {}

  // A set at true motion M_true that the tracker solved as M_est: it observes the mapped points it
  // sees (exact pixels) and adds the others it sees, placed with M_est (as Tracker::update_map).
  void add_set(MapRefiner& refiner, int64_t frame, const Eigen::Isometry3d& M_true, const Eigen::Isometry3d& M_est,
               bool reference) {
    refiner.begin_set(frame, M_est, reference);
    for (size_t j = 0; j < scene.X_ref.size(); ++j) {
      std::vector<std::pair<int, Eigen::Vector2d>> views;
      for (size_t k = 0; k < cameras.size(); ++k) {
        Eigen::Vector2d px;
        if (test::visible(scene, j, k, M_true, &px)) views.emplace_back(int(k), px);
      }
      if (landmark_of[j] < 0) {
        if (views.size() < 2) continue;
        const Eigen::Vector3d X_ref = M_est.inverse() * (M_true * scene.X_ref[j]);
        landmark_of[j] = db.add(X_ref, descriptor(), int(frame));
        refiner.added(db[size_t(landmark_of[j])].id);
      }
      const int64_t id = db[size_t(landmark_of[j])].id;
      for (const auto& [k, px] : views) refiner.observe(id, k, px, 1.0);
    }
  }
  double error_m(size_t j) const { return (db[size_t(landmark_of[j])].X_ref - scene.X_ref[j]).norm(); }
};

MapRefinerOptions options() {
  MapRefinerOptions o;
  o.iterations = 10;
  return o;
}

// Part of the points in view at the reference; a 14 deg turn brings more in, the first turned
// set is solved 0.3 deg / 0.3 mm off, and the later ones see its landmarks.
Eigen::Isometry3d turned(const World& w, double a) {
  return motion_about(w.scene.head_center, Eigen::Vector3d(0, 0.25 * a, 0), Eigen::Vector3d(0.004 * a, 0, 0));
}
const Eigen::Isometry3d kError = motion_about(Eigen::Vector3d(0, 0, 0.09), Eigen::Vector3d(0, 0.005, 0),
                                              Eigen::Vector3d(0.0003, 0, 0));

TEST(MapRefiner, TakesASetsPoseErrorBackOutOfItsLandmarks) {
  World w;
  MapRefiner refiner(options());
  w.add_set(refiner, 0, Eigen::Isometry3d::Identity(), Eigen::Isometry3d::Identity(), true);
  std::vector<size_t> reference_points, added_points;
  for (size_t j = 0; j < w.landmark_of.size(); ++j)
    if (w.landmark_of[j] >= 0) reference_points.push_back(j);
  ASSERT_GT(reference_points.size(), 40u);
  w.add_set(refiner, 1, turned(w, 0.5), kError * turned(w, 0.5), false);
  for (size_t j = 0; j < w.landmark_of.size(); ++j)
    if (w.landmark_of[j] >= 0 && w.error_m(j) > 0) added_points.push_back(j);
  ASSERT_GT(added_points.size(), 10u);
  double before = 0;
  for (const size_t j : added_points) before = std::max(before, w.error_m(j));
  ASSERT_GT(before, 2e-4);
  w.add_set(refiner, 2, turned(w, 0.75), turned(w, 0.75), false);
  w.add_set(refiner, 3, turned(w, 1.0), kError * turned(w, 1.0), false);
  const MapRefinement r = refiner.refine(w.cameras, w.db);
  ASSERT_TRUE(r.ran);
  EXPECT_EQ(r.free_sets, 3);
  EXPECT_LT(r.final_rms_px, 1e-4);
  EXPECT_GT(r.initial_rms_px, 0.1);
  for (const size_t j : reference_points) EXPECT_EQ(w.error_m(j), 0.0) << "reference point " << j;
  double after = 0;
  for (const size_t j : added_points) after = std::max(after, w.error_m(j));
  EXPECT_LT(after, 1e-7);
  EXPECT_LT((r.M_newest * w.scene.head_center - turned(w, 1.0) * w.scene.head_center).norm(), 1e-7);
}

TEST(MapRefiner, DisabledOrAloneChangesNothing) {
  World w;
  MapRefinerOptions o = options();
  o.enabled = false;
  MapRefiner off(o);
  w.add_set(off, 0, Eigen::Isometry3d::Identity(), Eigen::Isometry3d::Identity(), true);
  w.add_set(off, 1, turned(w, 1.0), kError * turned(w, 1.0), false);
  std::vector<Eigen::Vector3d> before;
  for (const auto& l : w.db.landmarks()) before.push_back(l.X_ref);
  EXPECT_FALSE(off.refine(w.cameras, w.db).ran);
  EXPECT_EQ(off.kept_sets(), 0u);
  // A reference set alone has nothing to refine.
  MapRefiner alone(options());
  w.add_set(alone, 0, Eigen::Isometry3d::Identity(), Eigen::Isometry3d::Identity(), true);
  EXPECT_FALSE(alone.refine(w.cameras, w.db).ran);
  for (size_t i = 0; i < before.size(); ++i) EXPECT_EQ(w.db[i].X_ref, before[i]);
}

TEST(MapRefiner, ALoadedMapHoldsStill) {
  // A map from an earlier session: no reference set, and none of its landmarks added by a kept
  // set; the poses are refined against it, the landmarks stay.
  World w;
  MapRefiner earlier(options());
  w.add_set(earlier, 0, Eigen::Isometry3d::Identity(), Eigen::Isometry3d::Identity(), true);
  w.add_set(earlier, 1, turned(w, 0.5), kError * turned(w, 0.5), false);
  std::vector<Eigen::Vector3d> before;
  for (const auto& l : w.db.landmarks()) before.push_back(l.X_ref);
  MapRefiner refiner(options());  // as after Tracker::load_database
  w.add_set(refiner, 10, turned(w, 0.6), turned(w, 0.6), false);
  w.add_set(refiner, 11, turned(w, 0.7), kError * turned(w, 0.7), false);
  const size_t mapped = before.size();
  const MapRefinement r = refiner.refine(w.cameras, w.db);
  ASSERT_TRUE(r.ran);
  EXPECT_EQ(r.free_sets, 2);  // the loaded landmarks hold the gauge
  for (size_t i = 0; i < mapped; ++i) EXPECT_EQ(w.db[i].X_ref, before[i]);
}

TEST(MapRefiner, KeepsTheReferenceAndTheNewestSets) {
  World w;
  MapRefinerOptions o = options();
  o.window = 2;
  o.kept_sets = 3;
  MapRefiner refiner(o);
  w.add_set(refiner, 0, Eigen::Isometry3d::Identity(), Eigen::Isometry3d::Identity(), true);
  for (int k = 1; k <= 6; ++k) w.add_set(refiner, k, turned(w, 0.1 * k), turned(w, 0.1 * k), false);
  EXPECT_EQ(refiner.kept_sets(), 4u);  // the reference and the last three
  const MapRefinement r = refiner.refine(w.cameras, w.db);
  ASSERT_TRUE(r.ran);
  EXPECT_EQ(r.free_sets, 2);
  // A new reference begins a new map.
  w.add_set(refiner, 7, Eigen::Isometry3d::Identity(), Eigen::Isometry3d::Identity(), true);
  EXPECT_EQ(refiner.kept_sets(), 1u);
}

}  // namespace
}  // namespace headtrack
