// The landmark database (Kyme 2018 fig. 1): 3D landmarks in the reference pose with their SIFT
// descriptors and reliability statistics; saved and loaded so a subject's map can be reused.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <opencv2/core.hpp>
#include <opencv2/flann.hpp>
#include <vector>

#include "pipeline/core/result.hpp"

namespace headtrack {

struct Landmark {
  Eigen::Vector3d X_ref = Eigen::Vector3d::Zero();  // rig frame at the reference pose, metres
  int64_t id = 0;
  int first_frame = 0;
  int last_matched_frame = -1;
  int observations = 0;   // times its position was (re)triangulated
  int matched = 0;        // frames in which it was matched to an image feature
  int inliers = 0;        // frames in which it was a pose inlier
  int multi_matches = 0;  // frames in which it matched more than one image feature
  // Frames whose observation fitted the static scene (the reference pose) better than the head's
  // motion, and frames where it fitted the head better: static background leaves the map.
  int static_votes = 0, moving_votes = 0;
  // Where it was first seen in this session, in the rig frame: the static-scene hypothesis (a
  // landmark on the coil or bed stays there whatever the head does). Not saved: a loaded map
  // takes it from its first sighting.
  Eigen::Vector3d X_static_rig = Eigen::Vector3d::Zero();
  bool has_static_ref = false;
  // Image templates around its keypoint (patch_refine.hpp), per camera, from the frame that
  // defined the landmark or its first match in that camera. Saved (database version 2): a
  // reloaded map keeps its observations at template accuracy.
  struct Template {
    int camera = -1;
    Eigen::Quaterniond q_M = Eigen::Quaterniond::Identity();  // head rotation when taken
    Eigen::Vector3d t_M = Eigen::Vector3d::Zero();  // and translation (m; zero from a version-2 file)
    // Grey levels, (2r+1)^2: the patch it was cut from, then the running mean of the patches
    // it aligned to while the head stayed near q_M (Tracker::average_template), so its own
    // sensor noise, which biases every alignment to it alike, averages out. Saved rounded.
    std::vector<float> pixels;
    int frames = 1;  // patches averaged into it
    // The last frame with an inlier observation in this camera (not saved): template tracking
    // only continues a track, it does not find a landmark that went out of sight (turned away,
    // occluded) on a look-alike patch.
    int64_t last_frame = -1;
    // Running mean of the squared residual (ideal px^2) of its aligned inlier observations at
    // the solved pose (not saved): how precise its alignments turn out to be, which an
    // alignment's own prediction misses (relief, perspective, the template's own noise).
    double residual_px2 = 0;
    int residuals = 0;
    // The landmark's projection minus the keypoint when taken (ideal px): added to aligned
    // observations (Tracker::add_template).
    Eigen::Vector2d offset_px = Eigen::Vector2d::Zero();
  };
  std::vector<Template> templates;
  // Unit surface normal in the reference frame, fitted to the map's landmarks around it
  // (Tracker::update_normals), for warping its templates to the current view; normal_support
  // landmarks carried the fit, 0 = none yet. Not saved: refitted from a loaded map.
  Eigen::Vector3d normal_ref = Eigen::Vector3d::Zero();
  int normal_support = 0;
  // Variance (ideal px^2, per image axis) its projections carry from the error of the solved
  // pose it was placed at (Tracker::placement_variance_px2); 0 at the reference pose. Not saved:
  // a loaded map is the new session's reference.
  double placement_var_px2 = 0;
  const Template* template_for(int camera) const {
    for (const auto& t : templates)
      if (t.camera == camera) return &t;
    return nullptr;
  }
  Template* template_for(int camera) {
    return const_cast<Template*>(static_cast<const Landmark*>(this)->template_for(camera));
  }
  bool alive = true;
  int desc_begin = 0, desc_count = 0;  // rows in LandmarkDatabase::descriptors()
};

class LandmarkDatabase {
 public:
  explicit LandmarkDatabase(int descriptor_dims = 128) : dims_(descriptor_dims) {}

  // Adds a landmark with 1..n descriptor rows (CV_32F, dims columns), seen now at X_rig (its
  // static-scene hypothesis, Landmark::X_static_rig). Returns its index.
  int add(const Eigen::Vector3d& X_ref, const cv::Mat& descriptor_rows, int frame,
          const Eigen::Vector3d& X_rig);
  // The same for a landmark with no sighting in this session (a loaded map).
  int add(const Eigen::Vector3d& X_ref, const cv::Mat& descriptor_rows, int frame);
  void remove(int index);  // marks dead; compact() reclaims
  // Removes dead landmarks and renumbers; invalidates indices (generation() changes).
  void compact();
  // Changes whenever indices were renumbered: a holder of indices from an older generation
  // must map them again through the landmarks' ids (remap()).
  uint64_t generation() const { return generation_; }
  // Rewrites indices of an older generation to this one (-1: the landmark is gone), given the
  // ids they had.
  void remap(const std::vector<int64_t>& ids, std::vector<int>& indices) const;

  size_t size() const { return landmarks_.size(); }
  size_t alive_count() const { return alive_; }
  int dims() const { return dims_; }
  Landmark& operator[](size_t i) { return landmarks_[i]; }
  const Landmark& operator[](size_t i) const { return landmarks_[i]; }
  const std::vector<Landmark>& landmarks() const { return landmarks_; }
  const cv::Mat& descriptors() const { return descriptors_; }
  // Smallest squared descriptor distance between a row and a landmark's descriptors.
  float min_distance2(int index, const float* descriptor) const;

  // Approximate nearest-neighbour index over all descriptor rows (for relocalisation). Rebuilt
  // lazily when the database changed by more than 10 % since the last build.
  struct Neighbour {
    int landmark = -1;
    float distance2 = 0;
  };
  // k = 2 nearest distinct landmarks for each query row.
  void knn2(const cv::Mat& queries, std::vector<std::array<Neighbour, 2>>& out);

  Result<void> save(const std::filesystem::path& file) const;
  static Result<LandmarkDatabase> load(const std::filesystem::path& file);

 private:
  void rebuild_index();

  int dims_;
  std::vector<Landmark> landmarks_;
  cv::Mat descriptors_;           // rows of every landmark, contiguous per landmark
  std::vector<int> desc_owner_;   // landmark index of each descriptor row
  size_t alive_ = 0;
  int64_t next_id_ = 1;
  uint64_t generation_ = 0;
  std::unique_ptr<cv::flann::Index> index_;
  size_t indexed_rows_ = 0;
  cv::Mat indexed_descriptors_;  // the matrix the index refers to
  std::vector<int> indexed_owner_;
};

}  // namespace headtrack
