// The per-frame pose engine (Kyme 2018 fig. 1): detect -> cross-view match + triangulate ->
// match to the landmark database -> Gauss-Newton pose -> map update. Split into stages so the
// daemon can run detection per camera on its own threads and the map update off the pose path.
#pragma once

#include <Eigen/Geometry>
#include <array>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <limits>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "io/pose_csv.hpp"
#include "pipeline/core/camera.hpp"
#include "pipeline/core/pose_flags.hpp"
#include "pipeline/engine/config.hpp"
#include "pipeline/engine/cross_view.hpp"
#include "pipeline/engine/guided_stereo.hpp"
#include "pipeline/engine/features.hpp"
#include "pipeline/engine/landmark_db.hpp"
#include "pipeline/engine/map_refiner.hpp"
#include "pipeline/engine/patch_refine.hpp"
#include "pipeline/engine/static_scene.hpp"
#include "pipeline/estimation/pose_solver.hpp"

namespace headtrack {

struct StageTimes {
  double detect_ms = 0, cross_view_ms = 0, db_match_ms = 0, pose_ms = 0, map_ms = 0;
};

struct FrameResult {
  PoseRecord record;       // status, motion since the reference (mm), landmarks, inliers, rms, flags
  estimation::Matrix6d covariance = estimation::Matrix6d::Zero();
  int features = 0;         // over all cameras
  int tracks = 0;           // triangulated this frame
  int correspondences = 0;  // frame <-> database matches given to the solver
  int new_landmarks = 0;
  int database_size = 0;
  // The pose came from template tracking alone, without keypoint detection (detector.interval).
  bool template_only = false;
  StageTimes times;
};

// Everything the map update of one frame needs (Kyme 2018 fig. 1, "new landmarks"), owned so it
// can run on its own thread after the pose was published.
struct MapUpdateJob {
  bool pending = false;
  bool updates_map = false;  // carries this set's own update (the fields below)
  uint32_t reference_id = 0;  // a job from before a reference reset is discarded
  uint64_t map_epoch = 0;     // ... and an update made against a map rebuilt since (Tracker::map_epoch_)
  int64_t frame = 0;
  std::vector<FrameFeatures> features;
  std::vector<Track> tracks;
  Eigen::Isometry3d M = Eigen::Isometry3d::Identity();
  // M's covariance about pivot_rig (estimation::PoseSolution): new landmarks carry its error.
  estimation::Matrix6d covariance = estimation::Matrix6d::Zero();
  Eigen::Vector3d pivot_rig = Eigen::Vector3d::Zero();
  std::vector<estimation::Correspondence> corr;
  std::vector<std::array<int, 2>> corr_feature;
  std::vector<std::uint8_t> inliers;  // per correspondence
  // The database generation the indices above refer to, and the landmarks' ids to map them
  // again if an earlier job compacted the database in between.
  uint64_t db_generation = 0;
  std::vector<int64_t> corr_ids;
  // Non-empty: first build the reference map again from these mean images (one per camera,
  // Tracker::average_reference); the update above then applies only if that kept the old map.
  std::vector<cv::Mat> reference_images;
  int reference_sets = 0;  // frame sets in that mean
};

struct FaceLandmark {
  std::string name;
  Eigen::Vector3d X_ref;  // rig frame at the reference pose
};

class Tracker {
 public:
  Tracker(Rig rig, EngineConfig config);

  // Optional facial-mask landmarks (Kyme 2018 §2.3.1.2), in the rig frame at the reference.
  void set_face_landmarks(std::vector<FaceLandmark> landmarks);
  void set_mask_image(int camera, cv::Mat mask);
  // Rebuilds the strip and mask-image masks from new settings (live reload); thread-safe.
  void update_static_masks(const std::vector<double>& strip_px, const std::string& image_dir);

  // Stage 1, thread-safe across cameras (one detector per camera): image -> features. An empty
  // image (dropped frame) gives no features. keypoints = false (a frame set that
  // detection_due() skips) keeps only the image, for template tracking.
  void detect(int camera, const cv::Mat& image, FrameFeatures& out, bool keypoints = true);
  // Whether the next frame set should be detected (detector.interval): every Nth one, and every
  // one until the last few were tracked well. Call it once per frame set, in order, from one
  // thread (the detect stage); thread-safe against the pose stage. A set detected without
  // keypoints that then cannot be tracked by its templates is detected by estimate_pose() itself.
  bool detection_due();
  // Stage 2: features of all cameras -> pose, and the map update, in one call.
  FrameResult track(int64_t frame, int64_t t_ns, std::vector<FrameFeatures>& features);

  // The same split for a staged pipeline (daemon): match_views() (cross-view matching and
  // triangulation, no database access) -> estimate_pose() (database matching and Gauss-Newton;
  // fills `job` when the frame should update the map; may move `features`/`tracks` into it) ->
  // apply_map_update() on another thread. The database is guarded by one mutex: estimate_pose()
  // holds it while it reads, apply_map_update() while it writes, so the pose always sees the map
  // between two whole updates; and estimate_pose() waits (a little) for the update of the last
  // set that made one, so the staged pipeline tracks as the offline one does. Each stage
  // function must be called from one thread at a time.
  void match_views(const std::vector<FrameFeatures>& features, std::vector<Track>& tracks,
                   FrameResult& result) const;
  void estimate_pose(int64_t frame, int64_t t_ns, std::vector<FrameFeatures>& features,
                     std::vector<Track>& tracks, FrameResult& result, MapUpdateJob& job);
  // Returns the number of landmarks added.
  int apply_map_update(MapUpdateJob& job);
  // Both stages, detection of the cameras in parallel.
  FrameResult process(int64_t frame, int64_t t_ns, const std::vector<cv::Mat>& images);

  // Detection mask for a camera at the latest pose (strip, mask image, facial mask).
  cv::Mat mask_for(int camera) const;

  // Direct access for single-threaded use (offline runner, tests).
  LandmarkDatabase& database() { return db_; }
  size_t database_size() const;  // thread-safe
  Result<void> save_database(const std::filesystem::path& file) const;  // thread-safe
  Result<void> load_database(const std::filesystem::path& file);        // thread-safe
  // Drops the pose history so the next frame relocalises; keeps the map.
  void reset_tracking();
  // Forgets the map: the next good frame initialises a new one and defines a new reference pose.
  // Thread-safe; takes effect at the next estimate_pose().
  void reset_reference();
  // Increments each time a map is initialised or loaded (a new reference pose); 0 before.
  uint32_t reference_id() const { return reference_id_.load(); }

  const Rig& rig() const { return rig_; }
  const EngineConfig& config() const { return config_; }
  const CrossViewMatcher& cross_view() const { return cross_view_; }

 private:
  struct History {
    int64_t t_ns = 0;
    Eigen::Isometry3d M = Eigen::Isometry3d::Identity();
    bool ok = true;  // status ok, not suspect: its pose may give the prediction a velocity
  };
  // Whether the last two poses may give the prediction a velocity (both ok).
  bool velocity_trusted() const { return history_.size() >= 2 && history_[0].ok && history_[1].ok; }
  std::optional<Eigen::Isometry3d> predict(int64_t t_ns) const;
  // The last two poses' velocity carried on to t_s (needs two poses in history_).
  Eigen::Isometry3d extrapolate(double t_s) const;
  // A pose given for this set: the last pose, and the next prediction's history.
  void remember_pose(int64_t t_ns, const Eigen::Isometry3d& M, bool ok);
  // A frame set without keypoints (detector.interval): its pose from template tracking alone
  // around the prediction, of the templates seen since seen_since_frame (track_templates). False
  // when there is no velocity yet or the solve is weak (the caller then detects).
  bool track_by_templates(int64_t seen_since_frame, int64_t t_ns, const std::vector<FrameFeatures>& features,
                          std::vector<estimation::Correspondence>& corr,
                          std::vector<std::array<int, 2>>& corr_feature, estimation::PoseSolution& sol);
  // detect() for every camera, in parallel (EngineConfig::threads) when keypoints are wanted.
  void detect_cameras(const std::vector<cv::Mat>& images, std::vector<FrameFeatures>& features, bool keypoints);
  // Keypoints for a frame set that skipped them, from the images it kept, and its tracks.
  void detect_skipped(std::vector<FrameFeatures>& features, std::vector<Track>& tracks, FrameResult& result);
  // Projects the database with motion M and matches it to the features near each projection.
  void guided_match(const std::vector<FrameFeatures>& features, const Eigen::Isometry3d& M,
                    double radius_px, std::vector<estimation::Correspondence>& corr,
                    std::vector<std::array<int, 2>>& corr_feature) const;
  // Matches all features to the whole database (no prediction) and runs PnP-RANSAC.
  std::optional<Eigen::Isometry3d> relocalise(const std::vector<FrameFeatures>& features);
  // An observation's weight w (relative to a detector position's) with the landmark's placement
  // variance added to its own (pose.placement_uncertainty).
  double observation_weight(const Landmark& l, double w) const;
  // The variance (ideal px^2 per axis, mean over its views) that the error of pose M with
  // covariance `covariance` about `pivot_rig` puts on the projections of a point at X_rig.
  double placement_variance_px2(const Track& t, const estimation::Matrix6d& covariance,
                                const Eigen::Vector3d& pivot_rig) const;
  void reset_tracking_locked();
  std::vector<cv::Mat> build_static_masks(const std::vector<double>& strip_px,
                                          const std::string& image_dir) const;
  // in_volume at the reference pose, for guided stereo's count of a new map's tracks.
  std::function<bool(const Eigen::Vector3d&)> in_reference_volume() const;
  bool in_volume(const Eigen::Vector3d& X_rig, const Eigen::Isometry3d& M) const;
  // Whether a set at pose M may add landmarks: it is far from every keyframe (database.keyframe_*).
  bool is_keyframe(const Eigen::Isometry3d& M) const;
  // How far apart two head poses are: the rotation between them, and the distance between the
  // places they put the map's centre (the jump gate's and the keyframes' measure).
  struct PoseDifference {
    double rotation_deg = 0;
    double shift_mm = 0;
  };
  PoseDifference pose_difference(const Eigen::Isometry3d& A, const Eigen::Isometry3d& B) const;
  // pose.surface_fallback: this set's triangulations registered to the map's landmark cloud
  // from the last pose and starts along the last velocity (through suspect poses too: it is the
  // last resort, and its result is checked on the surface), or nothing when they do not lie on
  // the map's surface.
  struct SurfacePose {
    Eigen::Isometry3d M;
    PoseDifference moved;  // from the start it was registered from
    int inliers = 0, candidates = 0;
  };
  std::optional<SurfacePose> register_surface(const std::vector<Track>& tracks, int64_t t_ns) const;
  // Adds a track of this frame (head motion M) to the map at X_ref (the reference frame), with
  // its views' templates; the refiner's set begun last gets its defining observations.
  void add_landmark(const Track& t, const Eigen::Vector3d& X_ref,
                    const std::vector<FrameFeatures>& features, const Eigen::Isometry3d& M,
                    int64_t frame, double placement_var_px2 = 0);
  void initialise_map(int64_t frame, const std::vector<FrameFeatures>& features,
                      const std::vector<Track>& tracks, FrameResult& result);
  // Detection of one camera's image with a given detector (the detect stage's, or the map
  // thread's own for the reference rebuild).
  void detect_with(FeatureDetector& detector, int camera, const cv::Mat& image, FrameFeatures& out) const;
  // The reference mean (database.reference_frames): adds this set's images while the head holds
  // still at pose M; when the mean is complete, or the head moved with at least two sets in it,
  // moves the mean images into `rebuild` and their number of sets into `sets` (else leaves it
  // empty). Under db_mutex_.
  void average_reference(const std::vector<FrameFeatures>& features, const Eigen::Isometry3d& M, bool ok,
                         std::vector<cv::Mat>& rebuild, int& sets);
  // The rebuild: keypoints and tracks of the mean images (map thread, no lock needed), then the
  // map replaced by one initialised from them at the same reference pose, or kept when that
  // fails or would not be larger (under db_mutex_; returns the new map's landmarks, 0 when kept).
  void detect_reference(const std::vector<cv::Mat>& images, std::vector<FrameFeatures>& features,
                        std::vector<Track>& tracks);
  int rebuild_reference(int64_t frame, const std::vector<FrameFeatures>& features,
                        const std::vector<Track>& tracks, int sets);
  int update_map(int64_t frame, const std::vector<FrameFeatures>& features,
                 const std::vector<Track>& tracks, const Eigen::Isometry3d& M,
                 const estimation::Matrix6d& covariance, const Eigen::Vector3d& pivot_rig,
                 const std::vector<estimation::Correspondence>& corr,
                 const std::vector<std::array<int, 2>>& corr_feature,
                 const std::vector<std::uint8_t>& inliers);
  // Drops a landmark found to be static scene and registers where it is.
  // `wide`: found by the two-motion split, a separate object: its neighbourhood out to
  // database.static_gap_m / 2 is static scene too.
  void remove_as_static(int index, bool wide = false);
  // Facial expressions: finds map regions (cells of pose.region_size_m) whose observations agree
  // on a displacement against the head, drops them worst first and re-solves; then matches
  // again around the new pose without them. Returns the fraction of correspondences dropped.
  double reject_deforming_regions(const std::vector<FrameFeatures>& features,
                                std::vector<estimation::Correspondence>& corr,
                                std::vector<std::array<int, 2>>& corr_feature,
                                estimation::PoseSolution& sol);
  // Distance (px) of an observation from where its landmark was first seen (the static-scene
  // hypothesis); -1 when there is none or it is behind the camera.
  double static_residual_px(const estimation::Correspondence& c) const;
  // Inliers whose landmark is still where it was first seen (within 1 px): static-scene support.
  int static_inliers(const std::vector<estimation::Correspondence>& corr,
                     const std::vector<std::uint8_t>& inliers) const;
  // Two rigid motions among the matches (static scene and head): removes the static part from
  // the map and re-solves `sol` on the rest.
  void separate_static_scene(std::vector<estimation::Correspondence>& corr,
                             std::vector<std::array<int, 2>>& corr_feature,
                             estimation::PoseSolution& sol);
  void update_facial_masks(const Eigen::Isometry3d& M);
  // Patch refinement (patch_refine.hpp): moves each correspondence whose landmark has a usable
  // template to where the template aligns.
  void refine_observations(const std::vector<FrameFeatures>& features, const Eigen::Isometry3d& M,
                          std::vector<estimation::Correspondence>& corr,
                          const std::vector<std::array<int, 2>>& corr_feature) const;
  // Template tracking: landmarks with a usable template that no keypoint matched in a camera are
  // found by aligning the template around their projection under M (no re-detection needed).
  // Only templates with an inlier observation at or after seen_since_frame (a track continues,
  // a landmark out of sight is not looked for). Appends them to corr with feature index -1;
  // returns how many.
  int track_templates(int64_t seen_since_frame, const std::vector<FrameFeatures>& features,
                      const Eigen::Isometry3d& M,
                      std::vector<estimation::Correspondence>& corr,
                      std::vector<std::array<int, 2>>& corr_feature) const;
  // Averages the patch at aligned_px (where the template aligned in this frame) into the
  // landmark's template for the camera, while the head is within template_average_max_deg of the
  // rotation it was taken at.
  void average_template(Landmark& l, int camera, const FrameFeatures& f, const Eigen::Vector2d& aligned_px,
                        const Eigen::Isometry3d& M) const;
  // Fills c from a template alignment that started at start_px (distorted px): its aligned
  // position, ideal pixel (with the template's offset) and weight.
  // A is the template -> image warp the patch was sampled through (identity: none).
  void place_aligned(int camera, const Eigen::Vector2d& start_px, const Landmark::Template& t,
                     const PatchAlignment& a, estimation::Correspondence& c,
                     const Eigen::Matrix2d& A = Eigen::Matrix2d::Identity()) const;
  // The affine map (distorted px, template grid -> this image around the keypoint) of the
  // landmark's tangent plane from where template t was taken to head motion M; nullopt without a
  // normal or where the plane is seen too obliquely (pose.patch_warp).
  std::optional<Eigen::Matrix2d> template_warp(const Landmark& l, const Landmark::Template& t, int camera,
                                               const Eigen::Isometry3d& M) const;
  // How template t may be aligned in this frame at motion M: through template_warp, unwarped
  // (identity) within pose.patch_max_rotation_deg of where it was taken, or not at all.
  std::optional<Eigen::Matrix2d> usable_warp(const Landmark& l, const Landmark::Template& t, int camera,
                                             const FrameFeatures& f, const Eigen::Isometry3d& M) const;
  // Fits the surface normal of landmarks that have none or a weakly supported one to the map's
  // landmarks around them (pose.patch_warp_normal_radius_m).
  void update_normals();
  // Keeps the patch of (camera, feature) as the landmark's template for that camera, if it has none.
  void add_template(Landmark& l, int camera, const FrameFeatures& f, int feature,
                    const Eigen::Isometry3d& M) const;
  estimation::PoseSolverOptions solver_options() const;
  // Median inliers of the last solved sets (recent_inliers_; 0 when none), and the same as the
  // support gates' reference: 0 while fewer than 5 are known.
  int median_recent_inliers() const;
  int typical_inliers() const;

  Rig rig_;
  EngineConfig config_;
  CrossViewMatcher cross_view_;
  GuidedStereo guided_stereo_;
  std::vector<estimation::PinholeCamera> cameras_;
  MapRefiner refiner_;  // bundle adjustment of the map (database.bundle_*); under db_mutex_
  std::vector<std::unique_ptr<FeatureDetector>> detectors_;
  std::vector<cv::Mat> static_masks_;  // strip + mask image per camera
  std::vector<cv::Mat> facial_masks_;  // empty when the facial mask is off
  mutable std::mutex masks_mutex_;      // facial masks: written by the pose stage, read by detect
  std::vector<FaceLandmark> face_landmarks_;
  mutable std::mutex db_mutex_;  // see estimate_pose()
  LandmarkDatabase db_;
  StaticScene static_scene_;  // guarded by db_mutex_
  std::atomic<bool> reset_requested_{false};
  std::atomic<uint32_t> reference_id_{0};
  std::vector<History> history_;  // last good poses, newest last (at most 2)
  std::deque<int> recent_inliers_;  // of the last solved frames, for the support-collapse gate
  int64_t decided_sets_ = 0;    // estimate_pose() calls, this one included
  int64_t last_good_set_ = -1;  // decided_sets_ at the last good frame set; -1 = none since a reset
  std::deque<int64_t> decided_frames_;  // the last frame sets estimate_pose() decided, newest last
  int64_t last_job_frame_ = -1;          // of the last map update job made (estimate_pose)
  int64_t last_applied_job_frame_ = -1;  // ... and applied (apply_map_update); both under db_mutex_
  std::condition_variable map_applied_;  // apply_map_update() -> estimate_pose()
  static constexpr std::chrono::milliseconds kMapUpdateWait{20};
  std::atomic<int> skipped_since_detection_{0};  // detection_due()
  std::atomic<bool> detection_needed_{true};
  // Frame sets tracked ok in a row (pose stage). Skipping detection waits for this many after a
  // lost or suspect one: the map near a new view is young then, its landmarks added at poses
  // that may be off, and templates alone would hold that error where keypoint matches to the
  // older map correct it (pet4 laser 300 frames, after a leave-pair transit: 1.6-2.0 mm for
  // 12 frames without the wait).
  static constexpr int kSteadyFramesBeforeSkipping = 8;
  int steady_frames_ = 0;
  // The last pose rested on weak support (a small fraction of the recent frames' inliers): the
  // next set is found again against the whole map, not tracked on from it (estimate_pose).
  bool relocalise_next_ = false;
  Eigen::Isometry3d last_M_ = Eigen::Isometry3d::Identity();
  std::optional<Eigen::Vector3d> volume_center_rig_;  // auto volume before the map exists
  double volume_radius_m_ = 0.15;
  // Auto volume of a converging rig: the mean viewing direction and how far in front of the
  // centre (along it, towards the cameras) a new landmark may lie (config volume_near_fraction).
  Eigen::Vector3d volume_view_dir_ = Eigen::Vector3d::UnitZ();
  double volume_near_m_ = std::numeric_limits<double>::infinity();
  Eigen::Vector3d map_centroid_ref_ = Eigen::Vector3d::Zero();
  estimation::PoseWorkspace workspace_;
  PatchGeometry patch_geometry_;
  // The frame number of this map's first frame set (where it was initialised, or the first one
  // tracked against a loaded map); -1 = none yet. database.frame_cap counts from here.
  int64_t map_origin_frame_ = -1;
  // The new views that added landmarks to this map (is_keyframe), the reference first; empty =
  // none yet (a loaded map). Grows only while database.keyframe_* gate the map.
  std::vector<Eigen::Isometry3d> keyframe_poses_;
  // The reference mean: per camera the sum of the images of the still sets since the map was
  // initialised, and how many; 0 = not averaging (database.reference_frames).
  std::vector<cv::Mat> reference_sum_;
  int reference_count_ = 0;
  std::vector<std::unique_ptr<FeatureDetector>> reference_detectors_;  // the map thread's
  uint64_t map_epoch_ = 0;  // counts reference rebuilds; under db_mutex_
  // Regions found moving against the head, and the last set (decided_sets_) they still did: they
  // stay out of the solve until they are back in place (reject_deforming_regions).
  std::vector<std::pair<int64_t, int64_t>> nonrigid_regions_;
  // Whether this frame set may warp templates (pose.patch_warp) and weigh landmarks by their
  // placement (pose.placement_uncertainty): not while it looks non-rigid.
  bool warp_this_set_ = true;
  std::pair<size_t, int64_t> normals_fitted_for_{0, 0};  // update_normals(): map size, newest id
};

}  // namespace headtrack
