// Brain point cloud for the accuracy metric (seed 000 §2.4, figure 5): a mid-sagittal brain
// ellipse filled with points at a uniform density.
#pragma once

#include <Eigen/Core>
#include <vector>

namespace headtrack::eval {

// Anatomical landmarks in the head frame (metres), as the paper uses them to fit the ellipse.
struct HeadLandmarks {
  Eigen::Vector3d forehead;     // centre of the forehead (skin surface)
  Eigen::Vector3d orbit_left;   // left orbit (eye) centre
  Eigen::Vector3d orbit_right;  // right orbit (eye) centre
  Eigen::Vector3d ear_left;     // left tragus / earlobe
  Eigen::Vector3d ear_right;    // right tragus / earlobe
  Eigen::Vector3d vertex;       // top-back of the skull, where the paper's head marker sat
};

struct BrainCloudOptions {
  double axis_ratio = 0.7;       // minor/major axis of the head ellipse (§2.4 step ii)
  double brain_scale = 0.8;      // brain ellipse = head ellipse scaled about its centre
  double density_per_cm2 = 4.0;  // uniform point density in the sagittal plane
};

// Points of the brain ellipse in the head frame (metres), in the sagittal plane through the
// forehead landmark perpendicular to the inter-orbital line.
std::vector<Eigen::Vector3d> make_brain_cloud(const HeadLandmarks& landmarks,
                                              const BrainCloudOptions& options = {});

}  // namespace headtrack::eval
