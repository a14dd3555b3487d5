// Registration of every engine parameter: key, range, unit, meaning.
#include "pipeline/engine/config.hpp"

namespace headtrack {

void EngineConfig::register_into(ConfigSchema& s) {
  s.add("detector.type", &detector.type, {"sift"}, "feature detector (SIFT, Lowe 2004)");
  s.add("detector.max_features", &detector.max_features, 0, 100000, "", "strongest features kept per image, 0 = all");
  s.add("detector.octave_layers", &detector.octave_layers, 1, 8, "", "SIFT layers per octave");
  s.add("detector.contrast_threshold", &detector.contrast_threshold, 0.001, 0.2, "", "SIFT contrast threshold");
  s.add("detector.edge_threshold", &detector.edge_threshold, 1, 100, "", "SIFT edge threshold");
  s.add("detector.sigma", &detector.sigma, 0.5, 5, "px", "SIFT base blur");
  s.add("detector.first_octave", &detector.first_octave, -1, 0, "", "finest SIFT octave: -1 = doubled image (Lowe), 0 = image resolution (~2-3x faster detection, finest scale lost: not for bare skin)");
  s.add("detector.interval", &detector.interval, 1, 1000, "frames", "detect keypoints on every Nth frame set; in between the pose comes from template tracking alone (needs pose.template_tracking), with detection as the fallback when that is weak; 1 = every frame set");

  s.add("masks.strip_px", &masks.strip_px, 0, 10000, 4, 64, "px", "strip mask [top, bottom, left, right], for all cameras or 4 per camera");
  s.add("masks.image_dir", &masks.image_dir, {}, "folder of camN.png masks (non-zero pixels are used); empty = none");
  s.add("masks.facial", &masks.facial, "facial mask: convex hull of the reprojected facial landmarks at the latest pose");
  s.add("masks.face_landmarks", &masks.face_landmarks, {}, "facial landmark CSV (name,x,y,z in metres, rig frame at the reference); empty = dataset head_model/face_landmarks.csv");
  s.add("masks.facial_margin_px", &masks.facial_margin_px, 0, 500, "px", "growth of the facial hull");
  s.add("masks.volume", &masks.volume, {"auto", "sphere", "none"}, "working-volume gate for new landmarks");
  s.add("masks.volume_center_m", &masks.volume_center_m, -100, 100, 3, 3, "m", "sphere centre in the rig frame (volume: sphere)");
  s.add("masks.volume_radius_m", &masks.volume_radius_m, 0.01, 100, "m", "sphere radius (sphere; auto: around the point the views converge on, then the map, at most half the working distance)");
  s.add("masks.volume_near_fraction", &masks.volume_near_fraction, 0, 10, "", "auto on a converging rig: no new landmark nearer the cameras than the volume's centre by more than this fraction of the working distance (keeps a head coil in front of the face out); 0 = no limit");

  s.add("cross_view.ratio", &cross_view.ratio, 0.1, 1.0, "", "ratio test between views");
  s.add("cross_view.epipolar_px", &cross_view.epipolar_px, 0.1, 50, "px", "epipolar distance limit");
  s.add("cross_view.mutual", &cross_view.mutual, "require mutual best matches between views");
  s.add("cross_view.max_reprojection_px", &cross_view.max_reprojection_px, 0.1, 20, "px", "triangulation reprojection limit");
  s.add("cross_view.min_angle_deg", &cross_view.min_angle_deg, 0, 90, "deg", "smallest triangulation angle");
  s.add("cross_view.guided", &cross_view.guided, {"reference", "off"}, "guided stereo: a keypoint its descriptor left unmatched is looked for along its epipolar segment in the other view (depth bounded by its triangulated neighbours, template warped by their plane, ZNCC then template alignment), when a map is built (the rebuild from the still sets' mean, even of the first set alone; the first set itself where no mean follows), or never (mri2 seeds 41-50 medians, reference against off: clinical 0.112 -> 0.091 mm, translation steps 0.179 -> 0.126, rotation steps 0.159 -> 0.120); needs pose.patch_refinement and pose.template_tracking");
  s.add("cross_view.guided_min_zncc", &cross_view.guided_min_zncc, 0, 1, "", "guided stereo: smallest correlation of a found patch");
  s.add("cross_view.guided_peak_margin", &cross_view.guided_peak_margin, 0, 1, "", "guided stereo: how much the correlation peak must exceed any other along the segment (3 px or more away)");
  s.add("cross_view.guided_radius_px", &cross_view.guided_radius_px, 5, 1000, "px", "guided stereo: neighbours within this distance bound the search");
  s.add("cross_view.guided_neighbours", &cross_view.guided_neighbours, 3, 100, "", "guided stereo: nearest triangulated neighbours used (at least 3 needed)");
  s.add("cross_view.guided_depth_margin_mm", &cross_view.guided_depth_margin_mm, 0, 100, "mm", "guided stereo: searched depth beyond the neighbours' range");
  s.add("cross_view.guided_min_gain", &cross_view.guided_min_gain, 0, 1000, "", "guided stereo: its tracks are kept only when it finds at least this many per track the descriptors matched, both counted in the working volume, i.e. where descriptor matching fails (faint skin: mri2 bare forehead, several per matched track; textured faces: pet4 ~0.2, whose laser run with events forced to take them read 0.26 / 0.52 / 0.24 mm on seeds 6 / 7 / 8 against 0.25 / 0.34 / 0.27 mm with an earlier version of the search, the loss one relocalisation 7 mm off in a leave-pair transit); 0 = always kept");
  s.add("cross_view.guided_max_sigma_px", &cross_view.guided_max_sigma_px, 0.01, 5, "px", "guided stereo: largest predicted uncertainty of the aligned position");

  s.add("database.ratio", &database.ratio, 0.1, 1.0, "", "ratio test for frame-to-database matches");
  s.add("database.search_radius_px", &database.search_radius_px, 1, 500, "px", "guided search radius around predicted projections");
  s.add("database.max_descriptor_distance", &database.max_descriptor_distance, 0.05, 2, "", "largest accepted descriptor distance (unit-norm descriptors)");
  s.add("database.max_landmarks", &database.max_landmarks, 100, 10000000, "", "database size limit; the least reliable landmarks are replaced");
  s.add("database.keyframe_rotation_deg", &database.keyframe_rotation_deg, 0, 180, "deg", "experimental keyframes: a frame set adds new landmarks only when its head rotation differs by more than this (0 = not a criterion), or its translation at the map's centre by more than keyframe_translation_mm, from every earlier new view (fewer landmarks that carry a pose's error: at 2 and 2, mri2 seeds 41-50 translation steps 0.253 -> 0.197 mm median, but pet4 laser with events 0.42 / 0.72 -> 0.70 / 0.94 mm on seeds 6 / 7; README); both 0 = every set adds");
  s.add("database.keyframe_translation_mm", &database.keyframe_translation_mm, 0, 1000, "mm", "the translation for keyframe_rotation_deg (0 = not a criterion)");
  s.add("database.keyframe_new_fraction", &database.keyframe_new_fraction, 0, 1000, "", "with keyframes: a frame set with at least this many new landmarks per inlier adds them wherever it is (skin newly in view)");
  s.add("database.keyframe_min_inliers", &database.keyframe_min_inliers, 0, 1000000, "", "with keyframes: a frame set with fewer inliers adds new landmarks wherever it is (a thin map needs them more than it drifts from them)");
  s.add("database.frame_cap", &database.frame_cap, 0, 100000000, "frames", "no new landmarks once a map is this many frames old (f_c), counted from the frame that set its reference or the first one tracked against a loaded map; 0 = never cap");
  s.add("database.bundle_adjustment", &database.bundle_adjustment, "experimental: after each map update, refine the poses of the last bundle_window map-updating frame sets and the landmarks they added together on their reprojection errors (bundle adjustment, the reference set and its landmarks held), so a landmark added at a set's pose error does not keep it (mri2 seeds 41-50 medians clinical / translation / rotation steps 0.112 / 0.179 / 0.159 -> 0.105 / 0.127 / 0.170 mm; off by default: pet4 laser with events seed 7 0.34 -> 0.57 mm, 98.0 -> 97.3 % tracked, in the leave-pair transit; README)");
  s.add("database.bundle_window", &database.bundle_window, 1, 100, "frames", "frame sets whose poses the bundle adjustment refines");
  s.add("database.bundle_kept_sets", &database.bundle_kept_sets, 1, 1000, "frames", "frame sets kept for their observations; older ones than the window are held fixed (the reference is always kept)");
  s.add("database.bundle_iterations", &database.bundle_iterations, 1, 50, "", "Levenberg-Marquardt steps per bundle adjustment");
  s.add("database.bundle_hold_reference", &database.bundle_hold_reference, "the bundle adjustment holds the landmarks of the reference set still: they define the head frame (their templates were cut there); off = they are refined too");
  s.add("database.bundle_young_only", &database.bundle_young_only, "the bundle adjustment moves only the landmarks that the window's frame sets added (while their placement error is young); older ones hold still and anchor the window, so the onset of a facial expression is not bent into the map");
  s.add("database.reference_frames", &database.reference_frames, 1, 100, "frames", "a new map is built again from the mean image of its first this many frame sets while the head holds still in them, and replaced by it when that gives more landmarks (one set's sensor noise stays in the reference otherwise; needs pose.template_tracking); 1 = the first set alone");
  s.add("database.reference_still_mm", &database.reference_still_mm, 0, 10, "mm", "a frame set joins the reference mean while no map landmark moved more than this under its pose");
  s.add("database.auto_prune", &database.auto_prune, "remove landmarks that match more than one image feature");
  s.add("database.auto_update", &database.auto_update, "refresh a landmark's position when it is re-observed");
  s.add("database.unreliable_min_matches", &database.unreliable_min_matches, 1, 1000, "", "matches before a landmark's reliability is judged");
  s.add("database.unreliable_outlier_ratio", &database.unreliable_outlier_ratio, 0, 1, "", "outlier fraction above which a landmark is removed");
  s.add("database.static_scene_radius_m", &database.static_scene_radius_m, 0, 0.05, "m", "no new landmarks this close to a point found to be static scene (coil, headrest); 0 = off");
  s.add("database.separate_static_motion", &database.separate_static_motion, "experimental: when part of the matches stays where it was first seen while the rest moved rigidly, the still part is static scene (coil, headrest): it leaves the solve and the map (off: it can take an eyebrow raise on a still head for the head)");
  s.add("database.static_gap_m", &database.static_gap_m, 0, 1, "m", "the moved group must lie this far from the still one (median nearest distance) to be the head; a closer one is skin deforming against the rest");
  s.add("database.max_update_outlier_fraction", &database.max_update_outlier_fraction, 0, 1, "", "frames with a larger outlier fraction give a pose but do not update the map");
  s.add("database.new_landmark_min_separation_px", &database.new_landmark_min_separation_px, 0, 50, "px", "new landmarks closer than this to a known one are not added");

  s.add("pose.iterations", &pose.iterations, 1, 100, "", "Gauss-Newton iterations");
  s.add("pose.absolute_from_iteration", &pose.absolute_from_iteration, 0, 100, "", "first iteration using the absolute threshold");
  s.add("pose.zscore_threshold", &pose.zscore_threshold, 1, 20, "", "modified z-score outlier limit (early iterations)");
  s.add("pose.absolute_threshold_px", &pose.absolute_threshold_px, 0.1, 50, "px", "residual limit (late iterations)");
  s.add("pose.min_support_fraction", &pose.min_support_fraction, 0, 1, "", "a pose with fewer inliers than this fraction of the recent median is suspect and the next set is relocalised; lost when most of those inliers are still where first seen (0 = off)");
  s.add("pose.min_inliers", &pose.min_inliers, 3, 10000, "", "fewest inliers for a tracked pose");
  s.add("pose.max_rms_px", &pose.max_rms_px, 0.01, 50, "px", "RMS reprojection error above which a pose is suspect");
  s.add("pose.suspect_outlier_fraction", &pose.suspect_outlier_fraction, 0, 1, "", "outlier fraction above which a pose is suspect (non-rigid motion)");
  s.add("pose.jump_max_deg", &pose.jump_max_deg, 0.1, 180, "deg", "largest rotation change between frames");
  s.add("pose.jump_max_mm", &pose.jump_max_mm, 0.1, 1000, "mm", "largest translation change between frames");
  s.add("pose.weak_relocalisation_jump_fraction", &pose.weak_relocalisation_jump_fraction, 0.01, 1, "",
        "the jump limits for a pose relocalised on few inliers (under 3 x min_inliers), as a fraction");
  s.add("pose.ransac_threshold_px", &pose.ransac_threshold_px, 0.1, 50, "px", "inlier limit for relocalisation");
  s.add("pose.ransac_iterations", &pose.ransac_iterations, 10, 100000, "", "RANSAC hypotheses for relocalisation");
  s.add("pose.max_condition", &pose.max_condition, 10, 1e16, "", "JtJ condition number above which a pose is ill-conditioned");
  s.add("pose.surface_fallback", &pose.surface_fallback, "when no descriptor match solves a set (motion blur in a fast turn), register its triangulated points to the map's landmark cloud (point-to-plane ICP from the last pose and from starts along the last velocity, landing within 6 mm of its start); such a pose is suspect (surface_only, 1.6-2.1 mm on the brain in pet4's leave-pair transits) and does not update the map");
  s.add("pose.surface_min_inliers", &pose.surface_min_inliers, 3, 100000, "", "fewest triangulated points within 1.5 mm of the map's surface for a surface pose");
  s.add("pose.surface_min_inlier_fraction", &pose.surface_min_inlier_fraction, 0, 1, "", "fewest of the points within 10 mm of the map that lie within 1.5 mm of it, for a surface pose");

  s.add("pose.patch_refinement", &pose.patch_refinement, "place matched keypoints by aligning each landmark's image template from the frame that defined it (less jitter than SIFT positions)");
  s.add("pose.patch_radius_px", &pose.patch_radius_px, 2, 20, "px", "template radius: (2r+1)^2 pixels");
  s.add("pose.patch_search_px", &pose.patch_search_px, 1, 10, "px", "largest correction of a detected position");
  s.add("pose.patch_blur_sigma", &pose.patch_blur_sigma, 0, 5, "px", "Gaussian pre-filter before sampling patches (0 = none)");
  s.add("pose.patch_illumination_ramp", &pose.patch_illumination_ramp, "experimental: template alignment models a linear intensity ramp across the window besides gain and bias, so shading that changes as the head turns under fixed lights does not pull it (mri2 rotation steps rendered without sensor noise, seeds 41-50 median 0.138 -> 0.090 mm; with noise neutral, medians clinical / translation / rotation steps 0.088 / 0.126 / 0.120 -> 0.096 / 0.122 / 0.121 mm; pet4 laser with events seeds 6 / 7 / 8 0.25 / 0.34 / 0.27 -> 0.22 / 0.76 / 0.27 mm, seed 8 97.7 % tracked; README)");
  s.add("pose.patch_min_zncc", &pose.patch_min_zncc, -1, 1, "", "template alignments with a lower correlation keep the detected position");
  s.add("pose.patch_max_sigma_px", &pose.patch_max_sigma_px, 0.01, 10, "px", "template alignments with a larger predicted uncertainty keep the detected position");
  s.add("pose.patch_max_rotation_deg", &pose.patch_max_rotation_deg, 0, 180, "deg", "a template is used up to this head rotation since it was taken");
  s.add("pose.patch_warp", &pose.patch_warp, "warp each template to the current view (the landmark's tangent plane, fitted to its map neighbours, under the head motion since the template) before aligning it, so templates stay usable beyond patch_max_rotation_deg");
  s.add("pose.patch_warp_max_rotation_deg", &pose.patch_warp_max_rotation_deg, 0, 90, "deg", "a warped template is used up to this head rotation since it was taken");
  s.add("pose.patch_warp_normal_radius_m", &pose.patch_warp_normal_radius_m, 0.001, 0.1, "m", "the landmarks within this distance give a landmark's surface normal for the warp");
  s.add("pose.template_tracking", &pose.template_tracking, "also observe landmarks no keypoint matched, by aligning their template around the solved pose's projection (needs patch_refinement)");
  s.add("pose.template_tracking_below", &pose.template_tracking_below, 0, 1000000, "", "templates are tracked in frames with fewer keypoint matches than this, or than half the recent sets' inliers (a track the templates carry stays carried)");
  s.add("pose.template_tracking_min_zncc", &pose.template_tracking_min_zncc, -1, 1, "", "a tracked template is accepted above this correlation");
  s.add("pose.template_average_frames", &pose.template_average_frames, 1, 10000, "", "a template becomes the running mean of up to this many aligned patches (1 = the first patch only)");
  s.add("pose.template_average_max_deg", &pose.template_average_max_deg, 0, 180, "deg", "patches are averaged into a template while the head is within this rotation of where it was taken");
  s.add("pose.weight_observations", &pose.weight_observations, "weight each observation in the solve by its expected precision: template-aligned keypoints by their alignment's predicted variance, detected ones by detector_sigma_px");
  s.add("pose.measured_template_precision", &pose.measured_template_precision, "also cap a template's weight by the scatter of its alignments about the solved poses, once seen in 3 solved frames (needs weight_observations)");
  s.add("pose.weighted_huber_px", &pose.weighted_huber_px, 0, 100, "px", "Huber threshold on sqrt(weight) x residual in the pose solve with tracked templates (0 = off): precise-weighted observations with large residuals count less");
  s.add("pose.detector_sigma_px", &pose.detector_sigma_px, 0.01, 10, "px", "positional noise of a detected keypoint (SIFT), the reference for the weights");
  s.add("pose.placement_uncertainty", &pose.placement_uncertainty, 0, 1000, "", "a landmark added at a solved pose carries that pose's error: its observations count with the variance the pose's covariance puts on its projections, times this, added to their own; not while a map region is out of the solve (non-rigid); the solve's covariance is 4-8x optimistic on faint skin (mri2: 16 helps, pet4's leave-pair transits get worse); 0 = off");

  s.add("pose.region_rejection", &pose.region_rejection, "drop map regions that move coherently against the head (facial expressions) from the solve, in frames with many outliers");
  s.add("pose.region_trigger_outlier_fraction", &pose.region_trigger_outlier_fraction, 0, 1, "", "outlier fraction from which regions are tested; once one is found moving, every frame is tested until it is back in place");
  s.add("pose.region_size_m", &pose.region_size_m, 0.005, 0.5, "m", "edge of the map cells tested as regions");
  s.add("pose.region_min_shift_mm", &pose.region_min_shift_mm, 0, 100, "mm", "a region moving this much against the head (and significantly) is non-rigid");

  s.add("engine.threads", &threads, 0, 64, "", "worker threads for detection (0 = one per core)");
}

}  // namespace headtrack
