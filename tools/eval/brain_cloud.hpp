// Brain point cloud for the accuracy metric (seed 000 §2.4, figure 5): a mid-sagittal brain
// ellipse filled with points at a uniform density.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <optional>
#include <string>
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

// An ellipse in 3D: centre + semi_major * cos(a) * major_axis + semi_minor * sin(a) * minor_axis.
struct Ellipse3 {
  Eigen::Vector3d center = Eigen::Vector3d::Zero();
  Eigen::Vector3d normal = Eigen::Vector3d::UnitX();      // unit, left-to-right orbit direction
  Eigen::Vector3d major_axis = Eigen::Vector3d::UnitZ();  // unit, forehead -> back of the head
  Eigen::Vector3d minor_axis = Eigen::Vector3d::UnitY();  // unit, towards the vertex side
  double semi_major = 0;                                  // metres
  double semi_minor = 0;                                  // metres
  double tilt_deg = 0;  // major axis above the orbit->ear line, in the sagittal plane

  bool contains(const Eigen::Vector3d& p_in_plane) const;
  double area_m2() const;
};

struct BrainEllipses {
  Ellipse3 head;
  Ellipse3 brain;
};

// The head and brain ellipses of §2.4, or nullopt for degenerate landmarks (coincident orbits,
// vertex or ears on the forehead, ...).
std::optional<BrainEllipses> fit_brain_ellipses(const HeadLandmarks& landmarks,
                                                const BrainCloudOptions& options = {});

// Points of the brain ellipse in the head frame (metres), in the sagittal plane through the
// forehead landmark perpendicular to the inter-orbital line. Empty for degenerate landmarks.
std::vector<Eigen::Vector3d> make_brain_cloud(const HeadLandmarks& landmarks,
                                              const BrainCloudOptions& options = {});

// Uniform grid (spacing 1/sqrt(density)) inside an ellipse, aligned with its axes and centred
// on its centre.
std::vector<Eigen::Vector3d> fill_ellipse(const Ellipse3& ellipse, double density_per_cm2);

// A typical adult head (docs/evaluation.md, "Default cloud") in the head frame used by
// default_cloud_in_rig: origin midway between the tragi, x towards the subject's left, y up
// (superior), z forward (anterior).
HeadLandmarks default_head_landmarks();

// Landmarks picked by name from named head-frame points (head_model/face_landmarks.csv): the
// HeadLandmarks field names, or the aliases listed in docs/evaluation.md. nullopt if any is absent.
struct NamedLandmark {
  std::string name;
  Eigen::Vector3d p_head;
};
std::optional<HeadLandmarks> landmarks_from_named(const std::vector<NamedLandmark>& points);

// Default cloud for data without a head model (e.g. EuRoC): the brain cloud of
// default_head_landmarks(), as if that head faced camera `T_rig_cam` (its anterior axis towards
// the camera, its up axis along the image's up), translated so the cloud's centroid lies at
// center_rig. Returned in the rig frame at the reference.
std::vector<Eigen::Vector3d> default_cloud_in_rig(const Eigen::Isometry3d& T_rig_cam,
                                                  const Eigen::Vector3d& center_rig,
                                                  const BrainCloudOptions& options = {});

}  // namespace headtrack::eval
