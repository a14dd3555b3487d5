// Head model: scale and frame, the 16 facial landmarks, the facial actions, the brain cloud.
#include <gtest/gtest.h>

#include <cmath>

#include "tools/sim/head_model.hpp"

namespace headtrack::sim {
namespace {

const HeadModel& head() {
  static const HeadModel model = [] {
    HeadModelOptions o;
    const auto dir = default_asset_dir() / "head" / "lee_perry_smith";
    o.mesh_file = dir / "LeePerrySmith.glb";
    o.texture_file = dir / "color.jpg";
    o.texture_size = 512;  // geometry only; keeps the test fast
    auto m = load_head_model(o);
    if (!m) ADD_FAILURE() << m.error().message;
    return m ? std::move(*m) : HeadModel{};
  }();
  return model;
}

Eigen::Vector3d lm(const std::string& name) {
  const Landmark* l = find_landmark(head(), name);
  EXPECT_NE(l, nullptr) << name;
  return l ? l->p_head : Eigen::Vector3d::Zero();
}

TEST(HeadModel, IsAnAdultHeadInTheRigAxes) {
  const HeadModel& h = head();
  ASSERT_FALSE(h.head.positions.empty());
  Eigen::Vector3f lo = h.head.positions[0], hi = lo;
  for (const auto& p : h.head.positions) lo = lo.cwiseMin(p), hi = hi.cwiseMax(p);
  // Width with the ears 15-19 cm; chin to crown 19-25 cm (with some neck); nose in front (+z).
  EXPECT_GT(hi.x() - lo.x(), 0.15);
  EXPECT_LT(hi.x() - lo.x(), 0.19);
  EXPECT_GT(hi.y() - lm("chin_centre").y(), 0.18);
  EXPECT_LT(hi.y() - lm("chin_centre").y(), 0.25);
  EXPECT_NEAR(lm("nose_tip").z(), hi.z(), 1e-6);
  // The origin is inside the skull, near the mid-sagittal plane.
  EXPECT_LT(std::abs(lm("nose_tip").x()), 0.005);
  EXPECT_GT(lm("nose_tip").z(), 0.08);
  EXPECT_LT(-lo.z(), 0.13);
}

TEST(HeadModel, SixteenLandmarksAtPlausiblePlaces) {
  const HeadModel& h = head();
  ASSERT_EQ(h.landmarks.size(), 16u);
  for (const auto& l : h.landmarks) {
    // Subject's left is +x.
    if (l.name.rfind("left_", 0) == 0) {
      EXPECT_GT(l.p_head.x(), 0.01) << l.name;
    }
    if (l.name.rfind("right_", 0) == 0) {
      EXPECT_LT(l.p_head.x(), -0.01) << l.name;
    }
    // On the skin: close to a mesh vertex (the scan's vertices are a few mm apart).
    double best = 1e9;
    for (const auto& p : h.head.positions) best = std::min(best, (p.cast<double>() - l.p_head).norm());
    EXPECT_LT(best, 0.006) << l.name;
  }
  const double eye_y = 0.5 * (lm("left_eye").y() + lm("right_eye").y());
  EXPECT_GT(lm("left_eyebrow").y(), eye_y);
  EXPECT_GT(eye_y, lm("nose_tip").y());
  EXPECT_GT(lm("nose_tip").y(), lm("upper_lip_top").y());
  EXPECT_GT(lm("upper_lip_top").y(), lm("left_mouth_corner").y());
  EXPECT_GT(lm("left_mouth_corner").y(), lm("chin_centre").y());
  EXPECT_GT(lm("forehead_centre").y(), lm("left_eyebrow").y());
  EXPECT_GT(lm("left_hairline").y(), lm("forehead_centre").y());
  // Inter-pupillary distance of an adult: 5.5-7.5 cm.
  EXPECT_GT((lm("left_eye") - lm("right_eye")).norm(), 0.055);
  EXPECT_LT((lm("left_eye") - lm("right_eye")).norm(), 0.075);
  EXPECT_GT(std::abs(lm("left_earlobe").x()), std::abs(lm("left_temple").x()));
}

TEST(HeadModel, FacialActionsAreLocalAndAFewMillimetres) {
  const HeadModel& h = head();
  ASSERT_EQ(h.action_displacement.size(), 3u);
  const char* names[] = {"eyebrow", "smile", "talk"};
  const Eigen::Vector3d centres[] = {0.5 * (lm("left_eyebrow") + lm("right_eyebrow")),
                                     0.5 * (lm("left_mouth_corner") + lm("right_mouth_corner")),
                                     0.5 * (lm("chin_centre") + h.tmj_head)};  // the mandible
  for (size_t a = 0; a < 3; ++a) {
    double peak = 0;
    for (size_t i = 0; i < h.head.positions.size(); ++i) {
      const double d = h.action_displacement[a][i].norm();
      peak = std::max(peak, d);
      // Nothing moves on the back of the head or the crown.
      const Eigen::Vector3f& p = h.head.positions[i];
      if (p.z() < -0.02 || p.y() > 0.06) {
        EXPECT_LT(d, 1e-5) << names[a];
      }
      // Far (> 10 cm) from the action's region almost nothing moves.
      if ((p.cast<double>() - centres[a]).norm() > 0.10) {
        EXPECT_LT(d, 2e-4) << names[a];
      }
    }
    EXPECT_GT(peak, 0.002) << names[a];
    EXPECT_LT(peak, 0.008) << names[a];
  }
  std::vector<Eigen::Vector3f> out;
  deform_head(h, {0, 0, 0}, out);
  EXPECT_EQ(out, h.head.positions);
}

TEST(HeadModel, BrainCloudLandmarksAreInsideTheHead) {
  const auto& e = head().eval_landmarks;
  EXPECT_GT(e.ear_left.x(), 0.05);
  EXPECT_LT(e.ear_right.x(), -0.05);
  EXPECT_GT(e.vertex.y(), 0.03);
  EXPECT_LT(e.vertex.z(), 0.0);
  EXPECT_LT(e.orbit_left.z(), lm("left_eye").z());
  const std::vector<Eigen::Vector3d> cloud = eval::make_brain_cloud(e);
  ASSERT_FALSE(cloud.empty());
  for (const auto& p : cloud) EXPECT_LT(p.norm(), 0.12);
}

}  // namespace
}  // namespace headtrack::sim
