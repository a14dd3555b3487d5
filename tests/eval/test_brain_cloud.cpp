// make_brain_cloud / fit_brain_ellipses: the seed 000 §2.4 construction and its properties.
#include <gtest/gtest.h>

#include <cmath>

#include "pipeline/core/rigid.hpp"
#include "tools/eval/brain_cloud.hpp"

namespace headtrack::eval {
namespace {

double plane_distance(const Eigen::Vector3d& p, const HeadLandmarks& lm) {
  const Eigen::Vector3d n = (lm.orbit_right - lm.orbit_left).normalized();
  return std::abs((p - lm.forehead).dot(n));
}

Eigen::Vector3d in_plane(const Eigen::Vector3d& p, const HeadLandmarks& lm) {
  const Eigen::Vector3d n = (lm.orbit_right - lm.orbit_left).normalized();
  return p - (p - lm.forehead).dot(n) * n;
}

double normalised_radius(const Ellipse3& e, const Eigen::Vector3d& p) {
  const Eigen::Vector3d q = p - e.center;
  return std::hypot(q.dot(e.major_axis) / e.semi_major, q.dot(e.minor_axis) / e.semi_minor);
}

TEST(BrainCloud, PointsLieInTheSagittalPlaneInsideTheBrainEllipse) {
  const HeadLandmarks lm = default_head_landmarks();
  const auto fit = fit_brain_ellipses(lm);
  ASSERT_TRUE(fit);
  const auto cloud = make_brain_cloud(lm);
  ASSERT_FALSE(cloud.empty());
  for (const auto& p : cloud) {
    EXPECT_LT(plane_distance(p, lm), 1e-12);
    EXPECT_TRUE(fit->brain.contains(p));
  }
  // Plane normal is the inter-orbital direction; axes are orthonormal and in the plane.
  EXPECT_NEAR(std::abs(fit->head.normal.dot(Eigen::Vector3d::UnitX())), 1.0, 1e-12);
  EXPECT_NEAR(fit->head.major_axis.dot(fit->head.minor_axis), 0.0, 1e-12);
  EXPECT_NEAR(fit->head.major_axis.dot(fit->head.normal), 0.0, 1e-12);
  EXPECT_NEAR(fit->head.minor_axis.dot(fit->head.normal), 0.0, 1e-12);
}

TEST(BrainCloud, CountMatchesAreaTimesDensity) {
  const HeadLandmarks lm = default_head_landmarks();
  for (double density : {4.0, 1.0, 16.0}) {
    BrainCloudOptions opt;
    opt.density_per_cm2 = density;
    const auto fit = fit_brain_ellipses(lm, opt);
    ASSERT_TRUE(fit);
    const double expected = fit->brain.area_m2() * 1e4 * density;
    const auto cloud = make_brain_cloud(lm, opt);
    EXPECT_NEAR(static_cast<double>(cloud.size()), expected, 0.03 * expected)
        << "density " << density;
  }
}

TEST(BrainCloud, GridSpacingIsHalfACentimetreAtFourPerCm2) {
  const auto cloud = make_brain_cloud(default_head_landmarks());
  double nearest_min = 1e9, nearest_max = 0;
  for (size_t i = 0; i < cloud.size(); ++i) {
    double nearest = 1e9;
    for (size_t j = 0; j < cloud.size(); ++j)
      if (i != j) nearest = std::min(nearest, (cloud[i] - cloud[j]).norm());
    nearest_min = std::min(nearest_min, nearest);
    nearest_max = std::max(nearest_max, nearest);
  }
  EXPECT_NEAR(nearest_min, 0.005, 1e-12);
  EXPECT_NEAR(nearest_max, 0.005, 1e-12);
}

TEST(BrainCloud, EllipseFollowsThePaperConstruction) {
  const HeadLandmarks lm = default_head_landmarks();
  const auto fit = fit_brain_ellipses(lm);
  ASSERT_TRUE(fit);
  const Ellipse3& head = fit->head;
  const Ellipse3& brain = fit->brain;
  // Step (ii): fixed 0.7 minor/major ratio; brain = head scaled by 0.8 about the same centre.
  EXPECT_NEAR(head.semi_minor / head.semi_major, 0.7, 1e-12);
  EXPECT_NEAR(brain.semi_minor / brain.semi_major, 0.7, 1e-12);
  EXPECT_NEAR(brain.semi_major / head.semi_major, 0.8, 1e-12);
  EXPECT_LT((brain.center - head.center).norm(), 1e-15);
  // Grown from the forehead: the forehead is the anterior apex of the major axis.
  EXPECT_LT((head.center - head.semi_major * head.major_axis - lm.forehead).norm(), 1e-12);
  // ...until it just holds the vertex (the paper's head marker).
  EXPECT_NEAR(normalised_radius(head, in_plane(lm.vertex, lm)), 1.0, 1e-9);
  // Step (iv): bounded by the orbits and ears, which lie near its boundary.
  for (const auto& p : {lm.orbit_left, lm.orbit_right, lm.ear_left, lm.ear_right})
    EXPECT_NEAR(normalised_radius(head, in_plane(p, lm)), 1.0, 0.15);
  // The major axis runs backwards (towards the ears) and rises towards the vertex.
  EXPECT_GT(head.major_axis.dot(-Eigen::Vector3d::UnitZ()), 0.9);
  EXPECT_GT(head.tilt_deg, 0.0);
  EXPECT_LT(head.tilt_deg, 30.0);
  // An adult brain slice: ~14 x 10 cm.
  EXPECT_NEAR(2 * brain.semi_major, 0.14, 0.015);
  EXPECT_NEAR(2 * brain.semi_minor, 0.10, 0.012);
}

TEST(BrainCloud, ConstructionIsFrameIndependent) {
  // The same head in any frame gives the same cloud, moved rigidly with it.
  const HeadLandmarks lm = default_head_landmarks();
  const Eigen::Isometry3d T = make_isometry_rotvec({0.3, -1.2, 2.0}, {0.1, -0.4, 0.7});
  const HeadLandmarks moved{T * lm.forehead, T * lm.orbit_left, T * lm.orbit_right,
                            T * lm.ear_left, T * lm.ear_right,  T * lm.vertex};
  const auto a = make_brain_cloud(lm);
  const auto b = make_brain_cloud(moved);
  ASSERT_EQ(a.size(), b.size());
  for (size_t i = 0; i < a.size(); ++i) EXPECT_LT((T * a[i] - b[i]).norm(), 1e-9);
}

TEST(BrainCloud, DegenerateLandmarksGiveNoCloud) {
  HeadLandmarks lm = default_head_landmarks();
  lm.orbit_right = lm.orbit_left;
  EXPECT_TRUE(make_brain_cloud(lm).empty());
  lm = default_head_landmarks();
  lm.vertex = lm.forehead;
  EXPECT_TRUE(make_brain_cloud(lm).empty());
  BrainCloudOptions bad;
  bad.axis_ratio = 0;
  EXPECT_TRUE(make_brain_cloud(default_head_landmarks(), bad).empty());
}

TEST(BrainCloud, LandmarksByName) {
  const HeadLandmarks d = default_head_landmarks();
  std::vector<NamedLandmark> named = {{"Forehead", d.forehead},     {"left_eye", d.orbit_left},
                                      {"eye_right", d.orbit_right}, {"earlobe_left", d.ear_left},
                                      {"right_ear", d.ear_right},   {"nose_tip", {0, 0, 0.1}}};
  EXPECT_FALSE(landmarks_from_named(named));  // no vertex
  named.push_back({"vertex", d.vertex});
  const auto lm = landmarks_from_named(named);
  ASSERT_TRUE(lm);
  EXPECT_EQ(lm->orbit_left, d.orbit_left);
  EXPECT_EQ(lm->ear_right, d.ear_right);
  EXPECT_EQ(lm->vertex, d.vertex);
}

TEST(BrainCloud, DefaultRigCloudFacesTheCameraAtTheGivenCentre) {
  Eigen::Isometry3d T_rig_cam = make_isometry_rotvec({0.0, 0.2, 0.0}, {0.05, 0, 0});
  const Eigen::Vector3d center = T_rig_cam * Eigen::Vector3d(0, 0, 1.0);
  const auto cloud = default_cloud_in_rig(T_rig_cam, center);
  ASSERT_FALSE(cloud.empty());
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  for (const auto& p : cloud) c += p;
  c /= static_cast<double>(cloud.size());
  EXPECT_LT((c - center).norm(), 1e-12);
  // The sagittal plane contains the optical axis: its normal is the camera's x axis.
  const Eigen::Vector3d cam_x = T_rig_cam.linear().col(0);
  double extent_along_axis = 0;
  for (const auto& p : cloud) {
    EXPECT_LT(std::abs((p - center).dot(cam_x)), 1e-12);
    extent_along_axis =
        std::max(extent_along_axis, std::abs((p - center).dot(T_rig_cam.linear().col(2))));
  }
  EXPECT_GT(extent_along_axis, 0.05);  // the long (A/P) axis points at the camera
}

}  // namespace
}  // namespace headtrack::eval
