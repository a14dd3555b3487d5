// The pose engine's parameters, with defaults from the papers (Kyme 2018, Kyme 2020) and the
// open Python ancestor (REFERENCE.md §1.9). Registered into the shared ConfigSchema.
#pragma once

#include <string>
#include <vector>

#include "config/config_schema.hpp"

namespace headtrack {

struct DetectorConfig {
  std::string type = "sift";
  // Per image, strongest kept (0 = all). At the low contrast threshold below a pet4 image holds
  // ~12 000, and the strongest 2000 lay mostly on the headrest, gown and bed: a head 50 deg
  // turned in a new view kept ~30 of the map's landmarks near a keypoint and relocalised on ~20
  // inliers set after set. At 6000, pet4 laser 300 frames with events, seeds 6 / 7 / 8: 0.421 /
  // 0.718 / 0.597 -> 0.204 / 0.383 / 0.275 mm (the eyebrow raise, frames 40-75, 0.87 / 1.47 ->
  // 0.36 / 0.50 mm); an mri2 image holds ~2240, all kept now (seeds 41-50 medians 0.154 / 0.253 /
  // 0.268 -> 0.158 / 0.221 / 0.262 mm).
  int max_features = 6000;
  int octave_layers = 3;            // Lowe 2004
  // Well below Lowe's 0.04: bare forehead skin is faint (mri2 at 0.02: ~5 forehead landmarks in
  // the first frame, at 0.005: 25-42).
  double contrast_threshold = 0.005;
  double edge_threshold = 10;
  double sigma = 1.6;
  // Finest octave (Lowe 2004 §3.3). -1: SIFT's base image doubled in size, as cv::SIFT always
  // does; 0: detection on the image halved (area mean), which the doubling restores to the
  // original resolution, so the pyramid is that of the image itself at a quarter of the work,
  // and only the finest scale (blobs of ~1 px) is lost. Keypoints are mapped back to
  // full-resolution pixels, and template alignment works on the full image either way. pet4
  // clinical 20 fr: detection p50 609 -> 270 ms, 0.020 -> 0.019 mm; mri2 bare forehead z-steps:
  // 0.104 -> 0.453 mm (its faint skin texture is the finest scale), so -1 stays the default.
  int first_octave = -1;
  // Keypoint detection on every Nth frame set only. In between, the pose comes from template
  // tracking alone (Tracker::track_by_templates): every landmark's template aligned around its
  // projection at the constant-velocity prediction, then Gauss-Newton as usual. A frame whose
  // template solve is weak (few inliers against the recent frames, many outliers, a high RMS,
  // no velocity yet) is detected after all, and every frame is detected until 8 in a row were
  // tracked ok (after the start, a suspect or a lost one).
  // Needs pose.template_tracking. SIFT is most of a frame's time (mri2 ~190 of ~210 ms on 2
  // cores), so this is the rate lever for the daemon; 1 = detect every frame set (the papers).
  int interval = 1;
};

struct MaskConfig {
  // Strip mask (Kyme 2018 §2.3.1.1): rows/columns ignored at [top, bottom, left, right], either 4
  // values for every camera or 4 per camera in camera order.
  std::vector<double> strip_px{0, 0, 0, 0};
  std::string image_dir;       // optional camN.png masks (non-zero = use) in this folder
  bool facial = false;         // facial mask (Kyme 2018 §2.3.1.2)
  std::string face_landmarks;  // CSV of facial landmarks (head frame at the reference); "" = dataset's
  double facial_margin_px = 25;
  // Working-volume gate for new landmarks: "auto" (sphere where the views converge, following
  // the head once the map exists), "sphere" (volume_center/volume_radius_m), "none".
  std::string volume = "auto";
  std::vector<double> volume_center_m{0, 0, 0};
  double volume_radius_m = 0.10;  // a head fits in ~0.1 m around where the views converge
  // "auto" on a converging rig: no new landmark nearer the cameras than the volume's centre by
  // more than this fraction of the working distance. The head's surface lies around the point
  // the views converge on; structure well in front of it is the mount (an MRI head coil 3-5 cm
  // in front of the forehead at 8 cm). 0 = no such limit.
  double volume_near_fraction = 0.15;
};

struct CrossViewConfig {
  double ratio = 0.75;            // Lowe ratio among epipolar candidates
  double epipolar_px = 2.0;       // Kyme 2018 §2.1.4 epipolar constraint
  bool mutual = true;             // mutual best match
  double max_reprojection_px = 1.5;
  double min_angle_deg = 1.0;     // smallest triangulation angle
  // Guided stereo (guided_stereo.hpp): unmatched keypoints searched along the epipolar segment,
  // in the sets that build a map ("reference", the default) or never ("off").
  std::string guided = "reference";
  double guided_min_zncc = 0.6;
  double guided_peak_margin = 0.1;
  double guided_radius_px = 60;
  int guided_neighbours = 6;
  double guided_depth_margin_mm = 3;
  double guided_max_sigma_px = 0.3;
  double guided_min_gain = 1.0;  // guided tracks kept only when at least this many per matched one
};

struct DatabaseConfig {
  double ratio = 0.8;             // ratio test inside the guided search window
  double search_radius_px = 12;   // around the predicted projection of a landmark
  double max_descriptor_distance = 0.45;  // relative to descriptor norm (SIFT L2 after normalising)
  int max_landmarks = 20000;
  int frame_cap = 0;              // f_c of Kyme 2018 §2.3.4: no new landmarks once the map is this many frames old (0 = never)
  // Bundle adjustment (map_refiner.hpp): after each map update, the poses of the last
  // bundle_window map-updating sets and the landmarks they added are refined together on their
  // reprojection errors, against the held reference, so landmarks added at a set's pose error
  // do not keep it. Off by default: mri2 gains (translation steps 0.179 -> 0.127 mm median over
  // seeds 41-50), pet4's leave-pair transits lose (laser with events, seed 7: 0.34 -> 0.57 mm).
  bool bundle_adjustment = false;  // experimental: pet4's leave-pair transits get worse (README)
  int bundle_window = 20;       // sets whose poses are refined
  int bundle_kept_sets = 40;    // sets kept for their observations (fixed when out of the window)
  int bundle_iterations = 3;    // Levenberg-Marquardt steps per update
  bool bundle_hold_reference = true;  // the reference set's landmarks hold still
  bool bundle_young_only = true;  // only landmarks the window's sets added move
  // Keyframes (Tracker::is_keyframe): a set adds landmarks only when its pose is this far from
  // every earlier new view; 0 and 0 = every set adds (the default: pet4 laser gets worse).
  double keyframe_rotation_deg = 0;
  double keyframe_translation_mm = 0;
  int keyframe_min_inliers = 200;  // a set with fewer inliers adds landmarks wherever it is
  double keyframe_new_fraction = 0.2;  // and one with this many new landmarks per inlier
  // The reference map is built again from the mean image of its first frame sets while the head
  // holds still in them (Tracker::average_reference): a single set's sensor noise stays in
  // every landmark and template of the reference for good.
  int reference_frames = 3;
  double reference_still_mm = 0.3;  // the most a map landmark may have moved for a set to count as still
  bool auto_prune = false;        // Kyme 2018 §2.3.2: drop landmarks matching > 1 image feature
  bool auto_update = true;        // Kyme 2018 §2.3.3.2: refresh position on re-observation (best, test 6B)
  int unreliable_min_matches = 6; // prune landmarks that were outliers in most of >= N matches
  double unreliable_outlier_ratio = 0.5;
  double new_landmark_min_separation_px = 2.0;  // a new landmark must not duplicate a projected one
  // Frames with more outliers than this still give a pose but do not update the map, so the onset
  // of non-rigid motion (an eyebrow raise) does not bend it: pet4 laser with events, 300 frames,
  // 0.71 -> 0.58 mm against the suspect limit alone (pose.suspect_outlier_fraction).
  double max_update_outlier_fraction = 0.25;
  // Static scene (the rig is fixed to the scanner): landmarks that stay where they were first
  // seen while the head moves leave the map, and no new one is added within this radius of them.
  double static_scene_radius_m = 0.004;
  // Two-motion split (Tracker::separate_static_scene): when part of the matches stays where it
  // was first seen and the rest moved rigidly, the still part is static scene and leaves the
  // map, with its surroundings out to static_gap_m / 2. For static scene inside the working
  // volume (the mri2 coil). Off by default: it still takes an eyebrow raise on a near-still
  // head for the head's motion (pet4 laser with events, 60 frames: 0.27 -> 1.63 mm), although
  // it needs the moved group to lie static_gap_m apart from the still points it cannot explain.
  // Measured on mri2 with a low detector threshold (0.005, 6000 features): robot rotation steps
  // 29.8 -> 3.5 mm, translation steps 1.27 mm either way, clinical 1.50 -> 1.39 mm.
  bool separate_static_motion = false;
  double static_gap_m = 0.015;
};

struct PoseConfig {
  int iterations = 10;               // ancestor: 10 Gauss-Newton iterations
  int absolute_from_iteration = 6;   // Kyme 2018 §2.1.4 two-stage rejection; ancestor index 6
  double zscore_threshold = 3.5;     // Iglewicz & Hoaglin modified z-score
  double absolute_threshold_px = 2.0;  // Kyme 2018 §2.1.4
  int min_inliers = 8;
  double max_rms_px = 1.0;           // above: suspect
  double suspect_outlier_fraction = 0.4;  // many outliers: non-rigid motion suspected
  double min_support_fraction = 0.25;     // fewer inliers than this x the recent median: suspect (or lost)
  double jump_max_deg = 10;          // ancestor pose-jump gate, per frame
  double jump_max_mm = 20;
  // The jump limits for a relocalisation on few inliers (under 3 x min_inliers), as a fraction.
  double weak_relocalisation_jump_fraction = 0.2;
  double ransac_threshold_px = 3.0;
  // Relocalisation hypotheses at most (adaptive stop): a blurred or new view matches the map
  // with 10-15 % inliers, for which 400 samples of 3 hold an all-inlier one with p ~ 0.3-0.7.
  int ransac_iterations = 4000;
  double max_condition = 1e8;        // JtJ condition number above: ill-conditioned
  // Last resort for a set no descriptor match could solve (motion blur in a fast turn): register
  // its triangulated points to the map's landmark cloud from starts along the last velocity
  // (estimation::align_surface, Tracker::register_surface); reported suspect, it never updates
  // the map.
  bool surface_fallback = true;
  int surface_min_inliers = 30;           // triangulated points on the map's surface at the pose
  double surface_min_inlier_fraction = 0.35;  // of the points near the map that lie on its surface
  // Photometric refinement of matched keypoints (pipeline/engine/patch_refine.hpp): observations
  // placed by aligning the landmark's template from the frame that defined it.
  bool patch_refinement = true;
  // Template (2r+1)^2. A larger one aligns faint skin with less noise (mri2 template sigma ~0.15
  // px at r7 against pet4's 0.07). With 6000 features per image, mri2 seeds 41-50 medians
  // (clinical / translation / rotation steps) 0.158 / 0.221 / 0.262 mm at r7, 0.112 / 0.179 /
  // 0.159 at r15; pet4 laser with events seeds 6 / 7 / 8 0.204 / 0.383 / 0.275 -> 0.193 / 0.317 /
  // 0.265 mm (its rigid stretches a little worse, e.g. seed 6 frames 76-100 0.07 -> 0.12 mm);
  // pet4 clinical seeds 3-5 0.023 / 0.040 / 0.033 -> 0.017 / 0.044 / 0.038. With 2000 features
  // r15 had made pet4 laser worse (0.42 / 0.72 -> 0.92 / 0.87 mm). The pose stage costs ~4x.
  int patch_radius_px = 15;
  int patch_search_px = 3;           // largest correction of a SIFT position
  double patch_blur_sigma = 0;       // pre-filter before sampling patches
  // Experimental: the alignment's photometric model also takes a linear intensity ramp across
  // the window (PatchGeometry::illumination_ramp), for shading that changes as the head turns
  // under lights fixed in the room. Off: neutral under sensor noise on mri2, and pet4 laser seed 7
  // got worse (figures in config.cpp).
  bool patch_illumination_ramp = false;
  double patch_min_zncc = 0.5;       // alignment accepted above this correlation
  double patch_max_sigma_px = 0.3;   // and below this predicted uncertainty
  double patch_max_rotation_deg = 5; // beyond this rotation since the template, SIFT positions
  // Warped templates (Tracker::template_warp): the template is resampled through the affine map
  // its landmark's tangent plane (normal fitted to the map's landmarks within
  // patch_warp_normal_radius_m) undergoes from the template's view to this one, so the
  // translation-only alignment stays unbiased as the head turns, up to
  // patch_warp_max_rotation_deg. Beyond patch_max_rotation_deg without a warp the detector's
  // positions are used, ~0.9 px RMS on the turning pet4 face against ~0.3 px at the template.
  bool patch_warp = true;
  double patch_warp_max_rotation_deg = 20;
  double patch_warp_normal_radius_m = 0.012;
  // Template tracking (Tracker::track_templates): in frames with fewer keypoint matches than
  // template_tracking_below, or than half the recent sets' inliers, landmarks no keypoint
  // matched in a camera are looked for by aligning their template around the solved pose's
  // projection, accepted above the correlation template_tracking_min_zncc. Bare forehead
  // (mri2): clinical 0.36 -> 0.20 mm, robot rotation steps 0.96 -> 0.42 mm (with template
  // averaging). Not where keypoints are plentiful: pet4 clinical, 250-330 matches per frame,
  // 0.025 -> 0.035 mm with it in every frame.
  bool template_tracking = true;
  double template_tracking_min_zncc = 0.6;
  int template_tracking_below = 200;
  // Template averaging (Tracker::average_template): a template becomes the running mean of the
  // patches it aligned to (inlier observations with the head within template_average_max_deg of
  // the rotation it was taken at), over up to template_average_frames frames (1 = never). The
  // first patch's sensor noise otherwise biases every later alignment to it alike. Needs the
  // frame's image, kept only with template_tracking on.
  int template_average_frames = 30;
  double template_average_max_deg = 1.0;
  // Weighted least squares: template-aligned observations count by their predicted variance
  // against detector positions of detector_sigma_px.
  bool weight_observations = true;
  double detector_sigma_px = 0.5;
  // A landmark added at a solved pose keeps that pose's error, which the map then treats as exact
  // (on the mri2 forehead the weakly determined yaw of the first steps lived on in the landmarks
  // added there). Its observations count with the variance the pose's covariance puts on its
  // projections, times this, added to their own (Tracker::observation_weight); 0 = off.
  double placement_uncertainty = 0;
  // A template's weight is also capped by how its alignments scattered about the solved poses
  // (a running mean of the squared residual, from its 3rd solved frame): the prediction misses
  // relief, perspective change and the template's own noise (mri2 bare forehead: 0.5 px RMS
  // residuals at a predicted 0.1-0.3 px).
  bool measured_template_precision = true;
  // Huber on the weighted residual (sqrt(weight) x pixels) in the solve with tracked templates:
  // an observation weighted as very precise whose residual says otherwise (a template on relief
  // or by the coil rim: 1.5 px off at a predicted 0.08 px) counts less. At 3 px a detector
  // position (weight 1) inside the 2 px threshold is never down-weighted. Off by default (0):
  // 3 px helps the bare forehead (mri2 clinical 0.195 -> 0.120 mm, z-steps 0.127 -> 0.093,
  // rotation steps 0.401 -> 0.334) but broke pet4's leave-pair (300-frame laser run, frames
  // 228-243: 0.3-0.7 -> ~4 mm: the relocalisation at 229 came out 3.9 mm off on 21 inliers and
  // the landmarks added at that pose kept every later frame there). Still so with relocalised
  // frames kept out of the map update and measured template precision on (a 6.8 mm relocalisation,
  // then ~3 mm frames); in every solve it also broke the eyebrow raise (1.3 -> 4.4 mm).
  double weighted_huber_px = 0;
  // Non-rigid regions (Tracker::reject_deforming_regions): in frames with this outlier fraction or
  // more, map cells of region_size_m whose observations move coherently against the head by more
  // than region_min_shift_mm leave the solve, worst first, and stay out while they are displaced
  // (pet4 laser with events, first 100 frames: 0.77 -> 0.53 mm).
  bool region_rejection = true;
  double region_trigger_outlier_fraction = 0.2;
  double region_size_m = 0.03;
  double region_min_shift_mm = 0.5;
};

struct EngineConfig {
  DetectorConfig detector;
  MaskConfig masks;
  CrossViewConfig cross_view;
  DatabaseConfig database;
  PoseConfig pose;
  int threads = 0;  // worker threads for per-camera detection (0 = one per core)

  void register_into(ConfigSchema& schema);
};

}  // namespace headtrack
