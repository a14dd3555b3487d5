// Epipolar filter on synthetic rigs: true matches pass, a 3 px perpendicular shift fails.
#include <gtest/gtest.h>

#include "pipeline/estimation/epipolar.hpp"
#include "synthetic_rig.hpp"

namespace headtrack::estimation {
namespace {

using test::make_mri2_scene;
using test::make_pet4_scene;

void check_pair(const test::SyntheticScene& s, std::size_t a, std::size_t b) {
  const EpipolarFilter filter(s.rig.cameras[a], s.rig.cameras[b], 2.0);
  const Eigen::Isometry3d I = Eigen::Isometry3d::Identity();
  int tested = 0;
  for (std::size_t i = 0; i < s.X_ref.size(); ++i) {
    Eigen::Vector2d xa, xb;
    if (!test::visible(s, i, a, I, &xa) || !test::visible(s, i, b, I, &xb)) continue;
    ++tested;
    EXPECT_LT(filter.distance_px(xa, xb), 1e-6);
    EXPECT_TRUE(filter(xa, xb));
    // Shift perpendicular to the epipolar line in b by 3 px.
    const Eigen::Vector3d l = filter.F * Eigen::Vector3d(xa.x(), xa.y(), 1.0);
    const Eigen::Vector2d normal = l.head<2>().normalized();
    const Eigen::Vector2d xb_off = xb + 3.0 * normal;
    // Exactly 3 px from the line in b; the symmetric (RMS of both images) distance is ~3 px,
    // differing with the ratio of the points' distances to the two epipoles.
    const Eigen::Vector3d lb = filter.F * Eigen::Vector3d(xa.x(), xa.y(), 1.0);
    EXPECT_NEAR(std::abs(lb.dot(Eigen::Vector3d(xb_off.x(), xb_off.y(), 1.0))) / lb.head<2>().norm(),
                3.0, 1e-6);
    const double d = filter.distance_px(xa, xb_off);
    EXPECT_GT(d, 2.4);
    EXPECT_LT(d, 4.0);
    EXPECT_FALSE(filter(xa, xb_off));
    EXPECT_TRUE(passes_epipolar(filter.F, xa, xb_off, 3.5));
  }
  EXPECT_GT(tested, 10);
}

TEST(Epipolar, Mri2TrueMatchesPassShiftedFail) {
  check_pair(make_mri2_scene(200, 3), 0, 1);
}

TEST(Epipolar, Pet4PairsTrueMatchesPassShiftedFail) {
  const auto s = make_pet4_scene(200, 4);
  check_pair(s, 0, 1);
  check_pair(s, 2, 3);
  check_pair(s, 1, 2);
}

TEST(Epipolar, DistanceIsSymmetricInTheCameras) {
  const auto s = make_mri2_scene(10, 5);
  const Eigen::Matrix3d F01 = fundamental_from_calibration(s.rig.cameras[0], s.rig.cameras[1]);
  const Eigen::Matrix3d F10 = fundamental_from_calibration(s.rig.cameras[1], s.rig.cameras[0]);
  const Eigen::Vector2d xa(100, 120), xb(400, 130);
  EXPECT_NEAR(epipolar_distance_px(F01, xa, xb), epipolar_distance_px(F10, xb, xa), 1e-9);
}

TEST(Epipolar, ViewOverlap) {
  const auto pet = make_pet4_scene(1, 6);
  const ViewOverlap pair = view_overlap(pet.rig.cameras[0], pet.rig.cameras[1]);
  EXPECT_TRUE(pair.overlap);
  EXPECT_NEAR(pair.axis_angle_deg, 12.0, 1.5);
  EXPECT_TRUE(view_overlap(pet.rig.cameras[0], pet.rig.cameras[3]).overlap);  // ~82 deg apart
  const auto mri = make_mri2_scene(1, 7);
  const ViewOverlap m = view_overlap(mri.rig.cameras[0], mri.rig.cameras[1]);
  EXPECT_TRUE(m.overlap);
  EXPECT_NEAR(m.axis_angle_deg, 37.0, 0.1);

  // A camera behind camera 0 looking the other way shares nothing.
  CameraModel away = pet.rig.cameras[0];
  away.T_rig_cam.linear() = pet.rig.cameras[0].T_rig_cam.linear() *
                            Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitY()).toRotationMatrix();
  const ViewOverlap o = view_overlap(pet.rig.cameras[0], away);
  EXPECT_FALSE(o.overlap);
  EXPECT_NEAR(o.axis_angle_deg, 180.0, 1e-6);
  // Parallel axes but side by side 2 m apart: no common volume within 2 m.
  CameraModel far = pet.rig.cameras[0];
  far.T_rig_cam.translation() += far.T_rig_cam.linear() * Eigen::Vector3d(2.0, 0, 0);
  const ViewOverlap p = view_overlap(pet.rig.cameras[0], far);
  EXPECT_FALSE(p.overlap);
  EXPECT_NEAR(p.axis_angle_deg, 0.0, 1e-6);
}

}  // namespace
}  // namespace headtrack::estimation
