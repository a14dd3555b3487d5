// Epipolar filter on synthetic rigs: true matches pass, a 3 px perpendicular shift fails; the
// epipolar index finds exactly the points a full scan finds.
#include <gtest/gtest.h>

#include <random>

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

// EpipolarIndex::near_line against testing every point: the same indices, in order, for points
// spread over (and a little beyond) a width x height image, some on the lines themselves.
void expect_index_matches_full_scan(const Eigen::Matrix3d& F, double max_px, int width, int height) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> ux(-20, width + 20), uy(-20, height + 20);
  std::vector<Eigen::Vector2d> b(4000);
  for (auto& p : b) p = {ux(rng), uy(rng)};
  std::vector<Eigen::Vector2d> queries(300);
  for (auto& q : queries) q = {ux(rng), uy(rng)};
  // Points exactly on and just inside / outside the limit of some query lines.
  for (int k = 0; k < 50; ++k) {
    const Eigen::Vector3d l = F * Eigen::Vector3d(queries[size_t(k)].x(), queries[size_t(k)].y(), 1.0);
    const Eigen::Vector2d n = l.head<2>() / l.head<2>().norm();
    const Eigen::Vector2d on = -l.z() / l.head<2>().norm() * n + Eigen::Vector2d(-n.y(), n.x()) * ux(rng);
    for (const double d : {0.0, 0.999 * max_px, -0.999 * max_px, 1.001 * max_px}) b.push_back(on + d * n);
  }
  // A point without finite coordinates (a failed undistortion) is near no line.
  b.push_back({std::nan(""), 10.0});
  EpipolarIndex index(F);
  index.build(b);
  size_t found = 0;
  for (const auto& q : queries) {
    const Eigen::Vector3d l = F * Eigen::Vector3d(q.x(), q.y(), 1.0);
    const double lim = max_px * l.head<2>().norm();
    std::vector<int> expected;
    for (size_t j = 0; j < b.size(); ++j)
      if (std::abs(l.x() * b[j].x() + l.y() * b[j].y() + l.z()) <= lim) expected.push_back(static_cast<int>(j));
    std::vector<int> got = {-1};  // appended to, not replaced
    index.near_line(q, max_px, got);
    ASSERT_EQ(got.front(), -1);
    got.erase(got.begin());
    EXPECT_EQ(got, expected);
    found += expected.size();
  }
  EXPECT_GT(found, 300u);  // the lines cross the points: the test compares something
}

TEST(Epipolar, IndexFindsExactlyThePointsNearALine) {
  const auto pet = make_pet4_scene(1, 8);
  const auto mri = make_mri2_scene(1, 9);
  // Converging pairs: the epipole far outside the image (pet4: 12 deg) or nearer (mri2: 37 deg),
  // and a pet4 pair on opposite sides of the face.
  for (const auto& [s, a, b] : {std::tuple{&pet, 0, 1}, std::tuple{&pet, 1, 2}, std::tuple{&mri, 0, 1}}) {
    const auto& ca = s->rig.cameras[size_t(a)];
    expect_index_matches_full_scan(fundamental_from_calibration(ca, s->rig.cameras[size_t(b)]), 2.0, ca.width,
                                   ca.height);
  }
  // Parallel, side by side (a rectified stereo rig, EuRoC-like): the epipole at infinity.
  CameraModel left = mri.rig.cameras[0], right = left;
  right.T_rig_cam.translation() += left.T_rig_cam.linear() * Eigen::Vector3d(0.11, 0, 0);
  expect_index_matches_full_scan(fundamental_from_calibration(left, right), 2.0, left.width, left.height);
  // One camera behind the other on its axis: the epipole inside the image, lines in all directions.
  CameraModel behind = left;
  behind.T_rig_cam.translation() -= left.T_rig_cam.linear() * Eigen::Vector3d(0.01, 0.005, 0.2);
  expect_index_matches_full_scan(fundamental_from_calibration(left, behind), 3.0, left.width, left.height);
}

}  // namespace
}  // namespace headtrack::estimation
