# headtrack configuration: one schema for headtrackd (live) and headtrack-process (offline).
# Every key with its default, unit and range; unknown keys and out-of-range values are errors
# naming the key (headtrackd exits with 78, EX_CONFIG). Override one key with --set section.key=value.
# Regenerate: tools/gen-config.sh

detector:
  # feature detector (SIFT, Lowe 2004) one of: sift
  type: "sift"
  # strongest features kept per image, 0 = all range [0, 100000]
  max_features: 6000
  # SIFT layers per octave range [1, 8]
  octave_layers: 3
  # SIFT contrast threshold range [0.001, 0.2]
  contrast_threshold: 0.005
  # SIFT edge threshold range [1, 100]
  edge_threshold: 10
  # SIFT base blur [px] range [0.5, 5]
  sigma: 1.6
  # finest SIFT octave: -1 = doubled image (Lowe), 0 = image resolution (~2-3x faster detection, finest scale lost: not for bare skin) range [-1, 0]
  first_octave: -1
  # detect keypoints on every Nth frame set; in between the pose comes from template tracking alone (needs pose.template_tracking), with detection as the fallback when that is weak; 1 = every frame set [frames] range [1, 1000]
  interval: 1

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
  # sphere radius (sphere; auto: around the point the views converge on, then the map, at most half the working distance) [m] range [0.01, 100]
  volume_radius_m: 0.1
  # auto on a converging rig: no new landmark nearer the cameras than the volume's centre by more than this fraction of the working distance (keeps a head coil in front of the face out); 0 = no limit range [0, 10]
  volume_near_fraction: 0.15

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
  # guided stereo: a keypoint its descriptor left unmatched is looked for along its epipolar segment in the other view (depth bounded by its triangulated neighbours, template warped by their plane, ZNCC then template alignment), when a map is built (the rebuild from the still sets' mean, even of the first set alone; the first set itself where no mean follows), or never (mri2 seeds 41-50 medians, reference against off: clinical 0.112 -> 0.091 mm, translation steps 0.179 -> 0.126, rotation steps 0.159 -> 0.120); needs pose.patch_refinement and pose.template_tracking one of: reference off
  guided: "reference"
  # guided stereo: smallest correlation of a found patch range [0, 1]
  guided_min_zncc: 0.6
  # guided stereo: how much the correlation peak must exceed any other along the segment (3 px or more away) range [0, 1]
  guided_peak_margin: 0.1
  # guided stereo: neighbours within this distance bound the search [px] range [5, 1000]
  guided_radius_px: 60
  # guided stereo: nearest triangulated neighbours used (at least 3 needed) range [3, 100]
  guided_neighbours: 6
  # guided stereo: searched depth beyond the neighbours' range [mm] range [0, 100]
  guided_depth_margin_mm: 3
  # guided stereo: its tracks are kept only when it finds at least this many per track the descriptors matched, both counted in the working volume, i.e. where descriptor matching fails (faint skin: mri2 bare forehead, several per matched track; textured faces: pet4 ~0.2, whose laser run with events forced to take them read 0.26 / 0.52 / 0.24 mm on seeds 6 / 7 / 8 against 0.25 / 0.34 / 0.27 mm with an earlier version of the search, the loss one relocalisation 7 mm off in a leave-pair transit); 0 = always kept range [0, 1000]
  guided_min_gain: 1
  # guided stereo: largest predicted uncertainty of the aligned position [px] range [0.01, 5]
  guided_max_sigma_px: 0.3

database:
  # ratio test for frame-to-database matches range [0.1, 1]
  ratio: 0.8
  # guided search radius around predicted projections [px] range [1, 500]
  search_radius_px: 12
  # largest accepted descriptor distance (unit-norm descriptors) range [0.05, 2]
  max_descriptor_distance: 0.45
  # database size limit; the least reliable landmarks are replaced range [100, 10000000]
  max_landmarks: 20000
  # experimental keyframes: a frame set adds new landmarks only when its head rotation differs by more than this (0 = not a criterion), or its translation at the map's centre by more than keyframe_translation_mm, from every earlier new view (fewer landmarks that carry a pose's error: at 2 and 2, mri2 seeds 41-50 translation steps 0.253 -> 0.197 mm median, but pet4 laser with events 0.42 / 0.72 -> 0.70 / 0.94 mm on seeds 6 / 7; README); both 0 = every set adds [deg] range [0, 180]
  keyframe_rotation_deg: 0
  # the translation for keyframe_rotation_deg (0 = not a criterion) [mm] range [0, 1000]
  keyframe_translation_mm: 0
  # with keyframes: a frame set with at least this many new landmarks per inlier adds them wherever it is (skin newly in view) range [0, 1000]
  keyframe_new_fraction: 0.2
  # with keyframes: a frame set with fewer inliers adds new landmarks wherever it is (a thin map needs them more than it drifts from them) range [0, 1000000]
  keyframe_min_inliers: 200
  # no new landmarks once a map is this many frames old (f_c), counted from the frame that set its reference or the first one tracked against a loaded map; 0 = never cap [frames] range [0, 100000000]
  frame_cap: 0
  # experimental: after each map update, refine the poses of the last bundle_window map-updating frame sets and the landmarks they added together on their reprojection errors (bundle adjustment, the reference set and its landmarks held), so a landmark added at a set's pose error does not keep it (mri2 seeds 41-50 medians clinical / translation / rotation steps 0.112 / 0.179 / 0.159 -> 0.105 / 0.127 / 0.170 mm; off by default: pet4 laser with events seed 7 0.34 -> 0.57 mm, 98.0 -> 97.3 % tracked, in the leave-pair transit; README)
  bundle_adjustment: false
  # frame sets whose poses the bundle adjustment refines [frames] range [1, 100]
  bundle_window: 20
  # frame sets kept for their observations; older ones than the window are held fixed (the reference is always kept) [frames] range [1, 1000]
  bundle_kept_sets: 40
  # Levenberg-Marquardt steps per bundle adjustment range [1, 50]
  bundle_iterations: 3
  # the bundle adjustment holds the landmarks of the reference set still: they define the head frame (their templates were cut there); off = they are refined too
  bundle_hold_reference: true
  # the bundle adjustment moves only the landmarks that the window's frame sets added (while their placement error is young); older ones hold still and anchor the window, so the onset of a facial expression is not bent into the map
  bundle_young_only: true
  # a new map is built again from the mean image of its first this many frame sets while the head holds still in them, and replaced by it when that gives more landmarks (one set's sensor noise stays in the reference otherwise; needs pose.template_tracking); 1 = the first set alone [frames] range [1, 100]
  reference_frames: 3
  # a frame set joins the reference mean while no map landmark moved more than this under its pose [mm] range [0, 10]
  reference_still_mm: 0.3
  # remove landmarks that match more than one image feature
  auto_prune: false
  # refresh a landmark's position when it is re-observed
  auto_update: true
  # matches before a landmark's reliability is judged range [1, 1000]
  unreliable_min_matches: 6
  # outlier fraction above which a landmark is removed range [0, 1]
  unreliable_outlier_ratio: 0.5
  # no new landmarks this close to a point found to be static scene (coil, headrest); 0 = off [m] range [0, 0.05]
  static_scene_radius_m: 0.004
  # experimental: when part of the matches stays where it was first seen while the rest moved rigidly, the still part is static scene (coil, headrest): it leaves the solve and the map (off: it can take an eyebrow raise on a still head for the head)
  separate_static_motion: false
  # the moved group must lie this far from the still one (median nearest distance) to be the head; a closer one is skin deforming against the rest [m] range [0, 1]
  static_gap_m: 0.015
  # frames with a larger outlier fraction give a pose but do not update the map range [0, 1]
  max_update_outlier_fraction: 0.25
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
  # a pose with fewer inliers than this fraction of the recent median is suspect and the next set is relocalised; lost when most of those inliers are still where first seen (0 = off) range [0, 1]
  min_support_fraction: 0.25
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
  # the jump limits for a pose relocalised on few inliers (under 3 x min_inliers), as a fraction range [0.01, 1]
  weak_relocalisation_jump_fraction: 0.2
  # inlier limit for relocalisation [px] range [0.1, 50]
  ransac_threshold_px: 3
  # RANSAC hypotheses for relocalisation range [10, 100000]
  ransac_iterations: 4000
  # JtJ condition number above which a pose is ill-conditioned range [10, 1e+16]
  max_condition: 100000000
  # when no descriptor match solves a set (motion blur in a fast turn), register its triangulated points to the map's landmark cloud (point-to-plane ICP from the last pose and from starts along the last velocity, landing within 6 mm of its start); such a pose is suspect (surface_only, 1.6-2.1 mm on the brain in pet4's leave-pair transits) and does not update the map
  surface_fallback: true
  # fewest triangulated points within 1.5 mm of the map's surface for a surface pose range [3, 100000]
  surface_min_inliers: 30
  # fewest of the points within 10 mm of the map that lie within 1.5 mm of it, for a surface pose range [0, 1]
  surface_min_inlier_fraction: 0.35
  # place matched keypoints by aligning each landmark's image template from the frame that defined it (less jitter than SIFT positions)
  patch_refinement: true
  # template radius: (2r+1)^2 pixels [px] range [2, 20]
  patch_radius_px: 15
  # largest correction of a detected position [px] range [1, 10]
  patch_search_px: 3
  # Gaussian pre-filter before sampling patches (0 = none) [px] range [0, 5]
  patch_blur_sigma: 0
  # experimental: template alignment models a linear intensity ramp across the window besides gain and bias, so shading that changes as the head turns under fixed lights does not pull it (mri2 rotation steps rendered without sensor noise, seeds 41-50 median 0.138 -> 0.090 mm; with noise neutral, medians clinical / translation / rotation steps 0.088 / 0.126 / 0.120 -> 0.096 / 0.122 / 0.121 mm; pet4 laser with events seeds 6 / 7 / 8 0.25 / 0.34 / 0.27 -> 0.22 / 0.76 / 0.27 mm, seed 8 97.7 % tracked; README)
  patch_illumination_ramp: false
  # template alignments with a lower correlation keep the detected position range [-1, 1]
  patch_min_zncc: 0.5
  # template alignments with a larger predicted uncertainty keep the detected position [px] range [0.01, 10]
  patch_max_sigma_px: 0.3
  # a template is used up to this head rotation since it was taken [deg] range [0, 180]
  patch_max_rotation_deg: 5
  # warp each template to the current view (the landmark's tangent plane, fitted to its map neighbours, under the head motion since the template) before aligning it, so templates stay usable beyond patch_max_rotation_deg
  patch_warp: true
  # a warped template is used up to this head rotation since it was taken [deg] range [0, 90]
  patch_warp_max_rotation_deg: 20
  # the landmarks within this distance give a landmark's surface normal for the warp [m] range [0.001, 0.1]
  patch_warp_normal_radius_m: 0.012
  # also observe landmarks no keypoint matched, by aligning their template around the solved pose's projection (needs patch_refinement)
  template_tracking: true
  # templates are tracked in frames with fewer keypoint matches than this, or than half the recent sets' inliers (a track the templates carry stays carried) range [0, 1000000]
  template_tracking_below: 200
  # a tracked template is accepted above this correlation range [-1, 1]
  template_tracking_min_zncc: 0.6
  # a template becomes the running mean of up to this many aligned patches (1 = the first patch only) range [1, 10000]
  template_average_frames: 30
  # patches are averaged into a template while the head is within this rotation of where it was taken [deg] range [0, 180]
  template_average_max_deg: 1
  # weight each observation in the solve by its expected precision: template-aligned keypoints by their alignment's predicted variance, detected ones by detector_sigma_px
  weight_observations: true
  # also cap a template's weight by the scatter of its alignments about the solved poses, once seen in 3 solved frames (needs weight_observations)
  measured_template_precision: true
  # Huber threshold on sqrt(weight) x residual in the pose solve with tracked templates (0 = off): precise-weighted observations with large residuals count less [px] range [0, 100]
  weighted_huber_px: 0
  # positional noise of a detected keypoint (SIFT), the reference for the weights [px] range [0.01, 10]
  detector_sigma_px: 0.5
  # a landmark added at a solved pose carries that pose's error: its observations count with the variance the pose's covariance puts on its projections, times this, added to their own; not while a map region is out of the solve (non-rigid); the solve's covariance is 4-8x optimistic on faint skin (mri2: 16 helps, pet4's leave-pair transits get worse); 0 = off range [0, 1000]
  placement_uncertainty: 0
  # drop map regions that move coherently against the head (facial expressions) from the solve, in frames with many outliers
  region_rejection: true
  # outlier fraction from which regions are tested; once one is found moving, every frame is tested until it is back in place range [0, 1]
  region_trigger_outlier_fraction: 0.2
  # edge of the map cells tested as regions [m] range [0.005, 0.5]
  region_size_m: 0.03
  # a region moving this much against the head (and significantly) is non-rigid [mm] range [0, 100]
  region_min_shift_mm: 0.5

engine:
  # worker threads for detection (0 = one per core) range [0, 64]
  threads: 0

camera:
  # camera back end: replay (a recorded dataset, replay.*), aravis (GigE/USB3 Vision), v4l2 one of: replay aravis v4l2
  driver: "replay"

replay:
  # dataset folder to replay (camN/ or mav0/camN/, docs/datasets.md)
  dataset: ""
  # playback speed: 1 = real time, 4 = 4x faster; 0 = as fast as the pipeline takes frames (none dropped) [x] range [0, 1000]
  speed: 1
  # restart at replay.start_s after the last frame set (timestamps keep increasing)
  loop: false
  # start this far after the dataset's first frame set [s] range [0, 10000000]
  start_s: 0
  # exposure duration reported with each frame [us] range [0, 1000000]
  exposure_us: 2000
  # delay from exposure end to frame arrival, as a camera's readout and link [us] range [0, 1000000]
  readout_us: 1000
  # frame sets decoded ahead of emission [frame sets] range [1, 1024]
  read_ahead: 8

pipeline:
  # frame sets in the pipeline at once (preallocated) range [2, 64]
  frame_sets_in_flight: 12
  # camera frame buffers per camera (preallocated) range [2, 256]
  buffers_per_camera: 8
  # skip queued frame sets when detection falls behind (counted); off = process every frame set
  latest_frame_wins: true
  # fault injection for tests: the pose stage stops advancing after this many frame sets (0 = off) range [0, 1073741824]
  fault_stall_after_sets: 0
  # publish a lost pose when no frame set arrived for this long [ms] range [10, 10000]
  lost_heartbeat_ms: 250

realtime:
  # real-time scheduling of the I/O threads (needs LimitRTPRIO or CAP_SYS_NICE)
  enabled: false
  # SCHED_FIFO priority of the publish thread range [1, 99]
  io_priority: 50
  # CPUs of the I/O threads; empty = any range [0, 1023]
  io_cpus: []
  # CPUs of the compute threads; empty = any range [0, 1023]
  compute_cpus: []
  # mlockall so page faults never stall a real-time thread
  lock_memory: true

outputs:
  # file with T_scanner_tracker (docs/protocol.md); empty = poses in the tracker frame
  scanner_calibration: ""

udp:
  # send one native datagram per pose (docs/protocol.md)
  enabled: true
  # host:port unicast or multicast destinations
  destinations: ["127.0.0.1:27500"]
  # interface name or address for multicast; empty = default
  multicast_interface: ""
  # multicast time-to-live range [0, 255]
  multicast_ttl: 1
  # deliver multicast to receivers on this host
  multicast_loop: true
  # also send event datagrams (sync pulses, reference resets, camera errors)
  events: true

shm:
  # publish poses into a POSIX shared-memory ring
  enabled: true
  # shared-memory object name (starts with /)
  name: "/headtrack"
  # ring size [poses] range [2, 1048576]
  capacity: 1024

igtl:
  # OpenIGTLink v2 TRANSFORM server
  enabled: false
  # address to listen on
  bind: "127.0.0.1"
  # TCP port range [1, 65535]
  port: 18944
  # simultaneous clients range [1, 64]
  max_clients: 8

rtmoco:
  # Stanford RTMOCO 60-byte packets to the scanner
  enabled: false
  # scanner host:port
  destination: "127.0.0.1:4950"
  # port for the scanner's 40-byte packets (0 = off) range [0, 65535]
  listen_port: 0
  # byte order of both packet types one of: little big
  byte_order: "little"
  # packet type field (0 OPTICAL) range [0, 3]
  packet_type: 0

pose_log:
  # append every published pose to a rotating pose CSV log
  enabled: false
  # log file (relative = to the state directory)
  path: "poses.csv"
  # rotate when the file reaches this size [MiB] range [0.01, 1000000]
  max_size_mb: 64
  # rotate when the file is this old [s] range [1, 100000000]
  max_age_s: 3600
  # rotated files kept range [1, 1000]
  max_files: 8

recording:
  # frame sets buffered for the writer; when full, frames are dropped from the recording (never from tracking) [frame sets] range [1, 1024]
  queue_frame_sets: 16
  # poses and events (each) buffered for the writer [records] range [16, 16384]
  queue_records: 1024
  # PNG compression level of recorded images (low = fast) range [0, 9]
  png_compression: 1
  # stop recording before it exceeds this size; 0 = no limit [MiB] range [0, 1000000000]
  max_mb: 0
  # stop recording when the file system has less free space [MiB] range [0, 1000000000]
  min_free_mb: 1024

daemon:
  # control socket path (headtrackctl)
  control_socket: "/run/headtrack/control.sock"
  # state directory: databases, recordings, pose log
  state_dir: "/var/lib/headtrack"
  # landmark database loaded at start; empty = build a new map
  database: ""
  # exit when a replay without loop ends
  exit_at_end_of_stream: true
  # refresh of the systemd status line [s] range [0.1, 60]
  status_interval_s: 1
  # status line in the log every so often (0 = never) [s] range [0, 86400]
  log_status_every_s: 10

logging:
  # log level one of: trace debug info warn error critical off
  level: "info"
  # auto = journald under systemd, else stderr one of: auto stderr journal
  target: "auto"
