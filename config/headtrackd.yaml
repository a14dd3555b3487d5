# headtrack configuration: one schema for headtrack-process (offline) and headtrackd (live).
# Every key with its default, unit and range; unknown keys and out-of-range values are errors.
# Regenerate: build/bin/headtrack-process --print-config > config/headtrackd.yaml

detector:
  # feature detector (SIFT, Lowe 2004) one of: sift
  type: "sift"
  # strongest features kept per image, 0 = all range [0, 100000]
  max_features: 2000
  # SIFT layers per octave range [1, 8]
  octave_layers: 3
  # SIFT contrast threshold range [0.001, 0.2]
  contrast_threshold: 0.02
  # SIFT edge threshold range [1, 100]
  edge_threshold: 10
  # SIFT base blur [px] range [0.5, 5]
  sigma: 1.6

masks:
  # strip mask [top, bottom, left, right], for all cameras or 4 per camera [px] range [0, 10000]
  strip_px: [0, 0, 0, 0]
  # folder of camN.png masks (non-zero pixels are used); empty = none
  image_dir: ""
  # facial mask: convex hull of the reprojected facial landmarks at the latest pose
  facial: false
  # facial landmark CSV (name,x,y,z in metres, rig frame at the reference); empty = dataset head_model/face_landmarks.csv
  face_landmarks: ""
  # growth of the facial hull [px] range [0, 500]
  facial_margin_px: 25
  # working-volume gate for new landmarks one of: auto sphere none
  volume: "auto"
  # sphere centre in the rig frame (volume: sphere) [m] range [-100, 100]
  volume_center_m: [0, 0, 0]
  # sphere radius (sphere, and auto around the head) [m] range [0.01, 100]
  volume_radius_m: 0.15

cross_view:
  # ratio test between views range [0.1, 1]
  ratio: 0.75
  # epipolar distance limit [px] range [0.1, 50]
  epipolar_px: 2
  # require mutual best matches between views
  mutual: true
  # triangulation reprojection limit [px] range [0.1, 20]
  max_reprojection_px: 1.5
  # smallest triangulation angle [deg] range [0, 90]
  min_angle_deg: 1

database:
  # ratio test for frame-to-database matches range [0.1, 1]
  ratio: 0.8
  # guided search radius around predicted projections [px] range [1, 500]
  search_radius_px: 12
  # largest accepted descriptor distance (unit-norm descriptors) range [0.05, 2]
  max_descriptor_distance: 0.45
  # database size limit; the least reliable landmarks are replaced range [100, 10000000]
  max_landmarks: 20000
  # no new landmarks after this frame (f_c); 0 = never cap [frames] range [0, 100000000]
  frame_cap: 0
  # remove landmarks that match more than one image feature
  auto_prune: false
  # refresh a landmark's position when it is re-observed
  auto_update: true
  # matches before a landmark's reliability is judged range [1, 1000]
  unreliable_min_matches: 6
  # outlier fraction above which a landmark is removed range [0, 1]
  unreliable_outlier_ratio: 0.5
  # new landmarks closer than this to a known one are not added [px] range [0, 50]
  new_landmark_min_separation_px: 2

pose:
  # Gauss-Newton iterations range [1, 100]
  iterations: 10
  # first iteration using the absolute threshold range [0, 100]
  absolute_from_iteration: 6
  # modified z-score outlier limit (early iterations) range [1, 20]
  zscore_threshold: 3.5
  # residual limit (late iterations) [px] range [0.1, 50]
  absolute_threshold_px: 2
  # fewest inliers for a tracked pose range [3, 10000]
  min_inliers: 8
  # RMS reprojection error above which a pose is suspect [px] range [0.01, 50]
  max_rms_px: 1
  # outlier fraction above which a pose is suspect (non-rigid motion) range [0, 1]
  suspect_outlier_fraction: 0.4
  # largest rotation change between frames [deg] range [0.1, 180]
  jump_max_deg: 10
  # largest translation change between frames [mm] range [0.1, 1000]
  jump_max_mm: 20
  # inlier limit for relocalisation [px] range [0.1, 50]
  ransac_threshold_px: 3
  # RANSAC hypotheses for relocalisation range [10, 100000]
  ransac_iterations: 400
  # JtJ condition number above which a pose is ill-conditioned range [10, 1e+16]
  max_condition: 100000000

engine:
  # worker threads for detection (0 = one per core) range [0, 64]
  threads: 0
