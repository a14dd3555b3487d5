// End-to-end: headtrack-sim renders a short sequence per preset, the engine tracks it, the
// Kyme 2018 eq. 1 brain-cloud RMSE and the tracked fraction are checked against bounds.
#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <future>
#include <numeric>
#include <optional>
#include <set>

#include "tests/common/test_data.hpp"
#include "io/dataset.hpp"
#include "pipeline/core/pose_flags.hpp"
#include "tools/eval/inputs.hpp"
#include "tools/eval/metrics.hpp"
#include "tools/process/offline_runner.hpp"

namespace headtrack {
namespace {

struct Outcome {
  double rmse_mm = 1e9;
  double tracked = 0;
  double template_only = 0;  // fraction of frame sets tracked without detection
};

// Renders one sequence and tracks it once per configuration.
std::vector<Outcome> render_and_track_with(const std::string& name, const std::string& sim_args,
                                           const std::vector<EngineConfig>& configs) {
  std::vector<Outcome> out(configs.size());
  const auto data = test::render_sim("track-" + name, sim_args);
  auto dataset = load_dataset(data);
  EXPECT_TRUE(dataset.ok()) << (dataset ? "" : dataset.error().message);
  if (!dataset) return out;
  for (size_t k = 0; k < configs.size(); ++k) {
    OfflineOptions options;
    auto summary = run_offline(*dataset, configs[k], options);
    EXPECT_TRUE(summary.ok());
    if (!summary) return out;
    std::vector<PoseRecord> poses;
    for (const auto& r : summary->results) poses.push_back(r.record);
    auto report = eval::evaluate_dataset(*dataset, poses);
    EXPECT_TRUE(report.ok()) << (report ? "" : report.error().message);
    if (!report || !report->rmse_global_mm) return out;
    std::printf("%s (configuration %zu): %.3f mm, %.1f %% tracked\n", name.c_str(), k,
                *report->rmse_global_mm, 100 * report->tracked_fraction);
    out[k] = {*report->rmse_global_mm, report->tracked_fraction,
              double(summary->template_only) / double(std::max<size_t>(1, summary->frames))};
  }
  std::filesystem::remove_all(data.parent_path());
  return out;
}

Outcome render_and_track(const std::string& name, const std::string& sim_args) {
  return render_and_track_with(name, sim_args, {EngineConfig{}})[0];
}

// With configuration `with` the sequence is fully tracked under max_rmse_mm, and below max_ratio
// of the error with `without`.
void expect_beats(const std::string& name, const std::string& sim_args, const EngineConfig& with,
                  const EngineConfig& without, double max_rmse_mm, double max_ratio) {
  const auto o = render_and_track_with(name, sim_args, {with, without});
  EXPECT_EQ(o[0].tracked, 1.0);
  EXPECT_LT(o[0].rmse_mm, max_rmse_mm);
  EXPECT_LT(o[0].rmse_mm, max_ratio * o[1].rmse_mm);
}

// A default-on feature earns its place: the default configuration beats the one without it.
void expect_default_beats(const std::string& name, const std::string& sim_args, const EngineConfig& without,
                          double max_rmse_mm, double max_ratio) {
  expect_beats(name, sim_args, EngineConfig{}, without, max_rmse_mm, max_ratio);
}

TEST(TrackingIntegration, Pet4Clinical) {
  // Measured 0.014 mm over these 12 frames, 0.025 mm over 20 (issue 3 target for pet4
  // clinical: 0.20 mm; the bound keeps a margin).
  const auto o = render_and_track("pet4-clin", "--rig pet4 --motion clinical --frames 12 --seed 3");
  EXPECT_EQ(o.tracked, 1.0);
  EXPECT_LT(o.rmse_mm, 0.05);
}

TEST(TrackingIntegration, Mri2TranslationStepsWithSkinStamp) {
  // Forehead with strong texture, as with the ink stamps of Kyme 2020 §2.C. Measured 0.083 mm
  // over these 30 frames (issue 3 target 0.10 mm; 0.23 mm before the coil was kept out of the
  // map and the detector threshold lowered).
  const auto o = render_and_track("mri2-z", "--rig mri2 --motion robot-steps-z --frames 30 --seed 5 --skin-detail 0.6");
  EXPECT_EQ(o.tracked, 1.0);
  EXPECT_LT(o.rmse_mm, 0.2);
}

TEST(TrackingIntegration, Mri2BareForeheadTranslationStepsKeepTheCoilOut) {
  // The bare forehead behind the coil's window: the coil rim 3-5 cm in front of the forehead
  // must stay out of the map (the working volume's near limit), and the faint skin needs the
  // low detector threshold. Measured 0.160 mm over these 30 frames (0.31 mm without template
  // tracking). Before the near limit and the threshold, 1 mm steps read as 2 mm or the pose held
  // to the coil (5.8 mm over 44 frames). Issue 3's 0.10 mm is not reached on the bare forehead.
  const auto o = render_and_track("mri2-bare-z", "--rig mri2 --motion robot-steps-z --frames 30 --seed 5");
  EXPECT_EQ(o.tracked, 1.0);
  EXPECT_LT(o.rmse_mm, 0.3);
}

TEST(TrackingIntegration, Mri2BareForeheadRotationStepsNeedTemplateTracking) {
  // Only about half of the map's faint forehead landmarks are re-detected in a frame, and the
  // forehead's tilt is weakly determined: tracking the others' templates (and averaging the
  // templates' noise away) halves the error of 1-10 deg robot steps. Measured over these 24
  // frames: 0.40 mm with, 1.00 mm without.
  EngineConfig without;
  without.pose.template_tracking = false;
  expect_default_beats("mri2-bare-rot", "--rig mri2 --motion robot-steps-rot --frames 24 --seed 11", without, 0.6, 0.7);
}

TEST(TrackingIntegration, Mri2BareForeheadRotationStepsWarpTemplatesToTheTurnedView) {
  // Beyond pose.patch_max_rotation_deg (5 deg) an unwarped template no longer matches the turned
  // skin and the observation falls back to the detector's position; warped through its tangent
  // plane (pose.patch_warp) it stays template-precise up to 20 deg. Measured over these 24
  // frames (1-10 deg steps): 0.511 mm warped, 0.818 mm unwarped; seeds 41-45 medians 0.301 /
  // 0.409 mm, means 0.361 / 0.463 mm (tools/bench-accuracy.sh --baseline-set pose.patch_warp=false).
  EngineConfig unwarped;
  unwarped.pose.patch_warp = false;
  expect_default_beats("mri2-bare-rot-warp", "--rig mri2 --motion robot-steps-rot --frames 24 --seed 41", unwarped,
                       0.6, 0.8);
}

TEST(TrackingIntegration, Mri2BareForeheadRotationStepsCountLandmarksByTheirPlacementUncertainty) {
  // The forehead's yaw is weakly determined: the first 1-2 deg steps read 0.3-0.5 deg low, and
  // the landmarks added there keep that error and hold every later step to it (the solve on the
  // reference frame set's landmarks alone read 0.03-0.26 deg low, on those added in frames 3-5
  // 0.3-0.7 deg). pose.placement_uncertainty adds the variance a landmark's placement pose puts
  // on its projections to its observations', times the factor: 16 stands for the solve's sigma
  // being ~4x optimistic here (measured 4-8x). Measured over these 24 frames: 0.239 mm at 16,
  // 0.341 mm off; seeds 41-45 means 0.190 / 0.269 mm (rotation steps), 0.186 / 0.282 mm
  // (translation steps), 0.135 / 0.169 mm (clinical, 60 frames); at 1: 0.253 / 0.252 / 0.157 mm.
  // Off by default: on pet4's laser run with events the landmarks added in the turn are the
  // rigid, accurate ones (seeds 6 / 7 at 16: 0.58 / 4.73 mm against 0.42 / 0.63 mm; at 1: 0.50 /
  // 0.74 mm). Not applied while a region is out of the solve, the eyebrow raise is as without it
  // (frames 40-75: 0.87 / 1.45 mm), but the leave-pair transits relocalise on few inliers 3-18 mm
  // off (1.23 / 1.93 mm). Those figures were at 7 px templates; at 15 (the default since) the
  // alignments scatter less and the option gains less: 0.121 mm against 0.144 mm here. Both
  // without guided stereo: the larger reference map it grows leaves the option nothing to gain
  // (0.099 mm with it against 0.091 mm).
  EngineConfig unweighted;
  unweighted.cross_view.guided = "off";
  EngineConfig weighted = unweighted;
  weighted.pose.placement_uncertainty = 16;
  expect_beats("mri2-bare-rot-placement", "--rig mri2 --motion robot-steps-rot --frames 24 --seed 41", weighted,
               unweighted, 0.3, 0.9);
}

TEST(TrackingIntegration, Mri2BareForeheadTranslationStepsBundleAdjustTheMap) {
  // Each landmark added during the steps keeps the pose error of the set that placed it, and the
  // map drifts along the forehead's weak tilt with them. database.bundle_adjustment refines the
  // last 20 map-updating sets' poses with the landmarks they added, against the held reference.
  // Measured over these 24 frames: 0.104 mm against 0.135 mm (before guided stereo grew the
  // reference map: 0.104 against 0.209 mm, and seeds 41-50 medians 0.127 / 0.179 mm (translation
  // steps), 0.105 / 0.112 mm (clinical), 0.170 / 0.159 mm (rotation steps)).
  EngineConfig adjusted;
  adjusted.database.bundle_adjustment = true;
  expect_beats("mri2-bare-z-bundle", "--rig mri2 --motion robot-steps-z --frames 24 --seed 41", adjusted,
               EngineConfig{}, 0.15, 0.92);
}

TEST(TrackingIntegration, Mri2BareForeheadTranslationStepsGrowTheReferenceByGuidedStereo) {
  // On faint skin under noise few SIFT descriptors match across the views (49 landmarks at frame
  // 0 here, 316 from the same images without noise), so the map that defines the head frame is
  // thin and grows from sets that each add their pose error. Guided stereo (cross_view.guided)
  // finds the unmatched keypoints along their epipolar segments when the map is built (here the
  // rebuild from the mean of frames 0-2; run on frame 0 it gave 162 landmarks against 49).
  // Measured over these 24 frames: 0.135 mm against 0.209 mm; seeds 41-50 medians
  // 0.126 / 0.179 mm (translation steps), 0.120 / 0.159 mm (rotation steps), 0.091 / 0.112 mm
  // (clinical, 60 frames).
  EngineConfig off;
  off.cross_view.guided = "off";
  expect_default_beats("mri2-bare-z-guided", "--rig mri2 --motion robot-steps-z --frames 24 --seed 41", off, 0.2,
                       0.85);
}

TEST(TrackingIntegration, Mri2BareForeheadRotationStepsTakeTheReferenceFromTheStillFirstSets) {
  // The reference map of one frame set keeps that set's sensor noise in every landmark and
  // template for good: 42 landmarks, and frames 1-2, which hold still, read 0.28 / 0.18 mm. Built
  // again from the mean of frames 0-2 (database.reference_frames 3): 85 landmarks, frames 3-10
  // 0.07-0.24 mm against 0.27-0.70 mm. Measured over these 24 frames: 0.341 mm, against 0.511 mm
  // from frame 0 alone; seeds 41-45 means (medians) 0.269 / 0.361 mm (0.267 / 0.301) on rotation
  // steps, 0.282 / 0.323 mm (0.248 / 0.341) on translation steps, 0.169 / 0.232 mm (0.167 / 0.197)
  // on 60 clinical frames. pet4 keeps its first map (a smaller one from the mean): unchanged.
  EngineConfig single;
  single.database.reference_frames = 1;
  expect_default_beats("mri2-bare-rot-reference", "--rig mri2 --motion robot-steps-rot --frames 24 --seed 41", single,
                       0.45, 0.8);
}

// One frame set's images, per camera (empty where one failed to load, which fails the test).
std::vector<cv::Mat> load_images(const Dataset& dataset, const FrameSet& fs) {
  std::vector<cv::Mat> images;
  for (size_t c = 0; c < dataset.cams.size(); ++c) {
    const auto& cam = dataset.cams[c];
    auto img = load_image(cam.images[size_t(fs.image[c])].path, cam.model.width, cam.model.height);
    EXPECT_TRUE(img.ok());
    images.push_back(img ? *img : cv::Mat());
  }
  return images;
}

// Tracks the given frame sets of a dataset, in that order.
std::vector<FrameResult> track_sets(Tracker& tracker, const Dataset& dataset, const std::vector<size_t>& sets) {
  std::vector<FrameResult> results;
  for (size_t i : sets) {
    const FrameSet& fs = dataset.frame_sets[i];
    results.push_back(tracker.process(int64_t(i), fs.t_ns, load_images(dataset, fs)));
  }
  return results;
}

TEST(TrackingIntegration, Mri2BareForeheadClinicalStaysCarriedByTemplates) {
  // Tracked templates carry ~3/4 of the bare forehead's ~800 inliers. Where the keypoint matches
  // alone reach pose.template_tracking_below (200, with guided stereo's larger map), the set is
  // still template-tracked: a set solved on its ~200 keypoint matches was taken for a collapse of
  // support and lost (this sequence: frame 31 of 32, ~200 inliers against ~800 in the sets
  // around it; seeds 41-50 at 60 frames, seed 49 95 % tracked).
  const auto data = test::render_sim("track-carried-by-templates", "--rig mri2 --motion clinical --frames 32 --seed 49");
  auto dataset = load_dataset(data);
  ASSERT_TRUE(dataset.ok()) << dataset.error().message;
  Tracker tracker(dataset->rig(), EngineConfig{});
  std::vector<size_t> sets(dataset->frame_sets.size());
  std::iota(sets.begin(), sets.end(), size_t{0});
  const auto r = track_sets(tracker, *dataset, sets);
  for (size_t i = 0; i < r.size(); ++i) {
    EXPECT_EQ(r[i].record.status, PoseStatus::ok) << "frame set " << i << ", flags " << r[i].record.flags;
    if (i >= 5) {
      EXPECT_GE(2 * r[i].record.inliers, r[i - 1].record.inliers) << "frame set " << i;
    }
  }
  std::filesystem::remove_all(data.parent_path());
}

TEST(TrackingIntegration, TheReferenceMeanTakesOnlyStillSets) {
  // Robot steps hold still for frames 0-2, then turn 1 deg (frame 3). The map is built again
  // from the mean of the three still sets, at the same reference pose; a set that moved ends
  // the mean, and with one set in it the first map stays, unless guided stereo is on.
  const auto data = test::render_sim("track-reference-mean", "--rig mri2 --motion robot-steps-rot --frames 24 --seed 41");
  auto dataset = load_dataset(data);
  ASSERT_TRUE(dataset.ok()) << dataset.error().message;
  const auto first_frames = [](Tracker& tracker) {
    std::set<int> f;
    for (const auto& l : tracker.database().landmarks())
      if (l.alive) f.insert(l.first_frame);
    return f;
  };
  {
    Tracker tracker(dataset->rig(), EngineConfig{});
    const auto r = track_sets(tracker, *dataset, {0, 1, 2, 3});
    for (const auto& x : r) EXPECT_EQ(x.record.status, PoseStatus::ok);
    EXPECT_EQ(tracker.reference_id(), 1u) << "the same reference pose";
    EXPECT_GT(r[2].new_landmarks, r[0].new_landmarks) << "the mean image gives more landmarks than one set";
    const auto f = first_frames(tracker);
    EXPECT_EQ(f.count(0), 0u) << "frame 0's map was replaced";
    EXPECT_EQ(f.count(2), 1u);
  }
  {
    EngineConfig off;
    off.cross_view.guided = "off";
    Tracker tracker(dataset->rig(), off);
    const auto r = track_sets(tracker, *dataset, {0, 3, 4});
    for (const auto& x : r) EXPECT_EQ(x.record.status, PoseStatus::ok);
    EXPECT_EQ(first_frames(tracker).count(0), 1u) << "a set 1 deg away ended the mean: no rebuild";
  }
  {
    // Guided stereo, left by frame 0 to the rebuild, rebuilds from frame 0's images alone.
    Tracker tracker(dataset->rig(), EngineConfig{});
    const auto r = track_sets(tracker, *dataset, {0, 3, 4});
    for (const auto& x : r) EXPECT_EQ(x.record.status, PoseStatus::ok);
    EXPECT_EQ(tracker.reference_id(), 1u) << "the same reference pose";
    EXPECT_GT(r[1].new_landmarks, 2 * r[0].new_landmarks) << "guided stereo grew the map";
    const auto f = first_frames(tracker);
    EXPECT_EQ(f.count(0), 0u) << "frame 0's map was replaced";
    EXPECT_EQ(f.count(3), 1u) << "by the rebuild in frame 3's update";
  }
  std::filesystem::remove_all(data.parent_path());
}

TEST(TrackingIntegration, Mri2BareForeheadClinicalWeighsTemplatesByTheirMeasuredScatter) {
  // Faint skin: a template's alignments scatter more than their prediction says (relief,
  // perspective, its own noise), and the most over-trusted ones pull the weakly determined tilt.
  // Capping each template's weight by the scatter it showed in solved frames: measured over these
  // 60 frames 0.095 mm, against 0.116 mm with the predicted precision only (with the reference
  // from frame 0 alone, before database.reference_frames: 0.104 against 0.195 mm). Both without
  // guided stereo (0.067 against 0.141 mm): with the reference map it grows, this sequence reads
  // 0.097 against 0.089 mm.
  EngineConfig measured;
  measured.cross_view.guided = "off";
  EngineConfig predicted_only = measured;
  predicted_only.pose.measured_template_precision = false;
  expect_beats("mri2-bare-clin", "--rig mri2 --motion clinical --frames 60 --seed 1", measured, predicted_only, 0.13,
               0.9);
}

TEST(TrackingIntegration, Mri2BareForeheadClinicalTracksBetweenDetectionsByTemplates) {
  // detector.interval 4: keypoints on every 4th frame set once tracking is steady (8 ok sets),
  // the others tracked by their templates alone around the predicted pose. Measured over these
  // 40 frames: 0.226 mm with 24 of 40 sets template-only, 0.261 mm detecting every set; over
  // seeds 41-45 (60 frames) medians 0.229 / 0.207 mm, means 0.228 / 0.240 mm, at 16.5 / 6.1
  // frame sets/s (tools/bench-accuracy.sh).
  EngineConfig every_fourth;
  every_fourth.detector.interval = 4;
  const auto o = render_and_track_with("mri2-bare-interval", "--rig mri2 --motion clinical --frames 40 --seed 2",
                                       {every_fourth, EngineConfig{}});
  EXPECT_EQ(o[0].tracked, 1.0);
  EXPECT_GE(o[0].template_only, 0.5);
  EXPECT_EQ(o[1].template_only, 0.0);
  EXPECT_LT(o[0].rmse_mm, 0.3);
  EXPECT_LT(o[0].rmse_mm, 1.5 * o[1].rmse_mm);
}

TEST(TrackingIntegration, Mri2BareForeheadRotationStepsFallBackToDetection) {
  // 1 deg steps every other frame move the forehead ~8 px between frame sets, beyond a template's
  // search: the constant-velocity prediction misses and the skipped sets are detected after all,
  // so nothing is lost and the error stays that of detecting every set. Measured over these 24
  // frames: 0.469 mm, against 0.404 mm detecting every set (seeds 41-45: medians 0.364 / 0.409).
  EngineConfig every_fourth;
  every_fourth.detector.interval = 4;
  const auto o = render_and_track_with("mri2-bare-rot-interval", "--rig mri2 --motion robot-steps-rot --frames 24 --seed 11",
                                       {every_fourth, EngineConfig{}});
  EXPECT_EQ(o[0].tracked, 1.0);
  EXPECT_LT(o[0].rmse_mm, 1.5 * o[1].rmse_mm);
}

// The daemon on a machine slower than the cameras: it tracks the latest frame set and drops the
// ones that queued up behind it (pipeline.latest_frame_wins), and applies each map update on a
// thread of its own. Emulated here on every 8th frame set of 60 Hz (~130 ms apart, as behind a
// 2-core mri2 detection). The prediction, the jump gate and template tracking count frame sets
// decided, not frame numbers: when they counted frame numbers, every such set was relocalised
// without a prediction and never updated the map (headtrackd, 600 frames of mri2 clinical at
// 60 Hz in real time: 0.84 mm, now 0.35 mm, median of 5 runs).
std::vector<PoseRecord> track_at_daemon_pace(const Dataset& dataset, const EngineConfig& config, int every,
                                             size_t& database_size, int& template_only) {
  Tracker tracker(dataset.rig(), config);
  auto face = face_landmarks_for(dataset, config);
  EXPECT_TRUE(face.ok());
  if (face) tracker.set_face_landmarks(std::move(*face));
  std::vector<PoseRecord> poses;
  MapUpdateJob job;
  std::future<int> map_update;  // the previous set's, on the map thread
  template_only = 0;
  for (size_t i = 0; i < dataset.frame_sets.size(); i += size_t(every)) {
    const FrameSet& fs = dataset.frame_sets[i];
    const bool keypoints = tracker.detection_due();
    std::vector<FrameFeatures> features(dataset.cams.size());
    const std::vector<cv::Mat> images = load_images(dataset, fs);
    for (size_t c = 0; c < images.size(); ++c)
      if (!images[c].empty()) tracker.detect(int(c), images[c], features[c], keypoints);
    FrameResult result;
    std::vector<Track> tracks;
    tracker.match_views(features, tracks, result);
    if (map_update.valid()) map_update.get();  // before `job` is refilled
    tracker.estimate_pose(int64_t(i), fs.t_ns, features, tracks, result, job);
    map_update = std::async(std::launch::async, [&] { return tracker.apply_map_update(job); });
    poses.push_back(result.record);
    template_only += result.template_only ? 1 : 0;
  }
  if (map_update.valid()) map_update.get();
  database_size = tracker.database_size();
  return poses;
}

TEST(TrackingIntegration, Mri2BareForeheadAtDaemonPaceWithDroppedSetsKeepsPredicting) {
  const auto data = test::render_sim("track-daemon-pace", "--rig mri2 --motion clinical --frames 160 --seed 2");
  auto dataset = load_dataset(data);
  ASSERT_TRUE(dataset.ok()) << dataset.error().message;
  EngineConfig every_fourth;
  every_fourth.detector.interval = 4;
  for (const EngineConfig& config : {EngineConfig{}, every_fourth}) {
    size_t database_size = 0;
    int template_only = 0;
    const auto poses = track_at_daemon_pace(*dataset, config, 8, database_size, template_only);
    ASSERT_EQ(poses.size(), 20u);
    for (size_t k = 1; k < poses.size(); ++k) {
      EXPECT_EQ(poses[k].status, PoseStatus::ok) << "set " << k;
      EXPECT_EQ(poses[k].flags & (kFlagRelocalized | kFlagNoPrediction), 0u) << "set " << k << " flags "
                                                                            << poses[k].flags;
    }
    auto report = eval::evaluate_dataset(*dataset, poses);
    ASSERT_TRUE(report.ok() && report->rmse_global_mm);
    std::printf("daemon pace, detector.interval %d: %.3f mm, %d template-only, database %zu\n",
                config.detector.interval, *report->rmse_global_mm, template_only, database_size);
    EXPECT_LT(*report->rmse_global_mm, 0.75);  // 0.561 / 0.575 mm (fewer sets to refine the map)
    EXPECT_GT(database_size, 120u) << "the map grows from the first set's landmarks";
    if (config.detector.interval > 1) {
      EXPECT_GE(template_only, 6);
    }
  }
  std::filesystem::remove_all(data.parent_path());
}

TEST(TrackingIntegration, EurocRealStereoBeatsTheIdentityPose) {
  // The real EuRoC V1_01 snippet as it is (issue 3: >= 95 % tracked, errors well below a constant
  // identity pose). Judged against the original Vicon ground truth: the OpenVINS re-estimate
  // (V1_01_easy.csv) disagrees with it by about as much as the camera moves in these 4.7 s
  // (identity: 1.5 mm against one, 2.8 mm against the other), see the issue 3 note.
  const char* kEuroc = "euroc_v1_01_easy_micro";
  HEADTRACK_REQUIRE_SHARED(kEuroc);
  const auto root = test::shared_data_dir() / kEuroc;
  auto dataset = load_dataset(root);
  ASSERT_TRUE(dataset.ok()) << dataset.error().message;
  auto summary = run_offline(*dataset, EngineConfig{}, OfflineOptions{});
  ASSERT_TRUE(summary.ok());
  std::vector<PoseRecord> poses, identity;
  for (const auto& r : summary->results) {
    poses.push_back(r.record);
    PoseRecord still = r.record;
    still.status = PoseStatus::ok;
    still.q = Eigen::Quaterniond::Identity();
    still.t_mm = Eigen::Vector3d::Zero();
    identity.push_back(still);
  }
  auto gt = load_tum_body_groundtruth_txt(root / "groundtruth_openvins" / "V1_01_easy_original.txt");
  ASSERT_TRUE(gt.ok()) << gt.error().message;
  const auto cloud = eval::choose_cloud(&*dataset, std::nullopt);
  eval::EvalOptions options;
  options.cloud_frame = cloud.frame;
  for (const FrameSet& fs : dataset->frame_sets) options.expected_t_ns.push_back(fs.t_ns);
  auto tracked = eval::evaluate(*gt, poses, cloud.points, options);
  auto still = eval::evaluate(*gt, identity, cloud.points, options);
  ASSERT_TRUE(tracked.ok() && still.ok());
  ASSERT_TRUE(tracked->rmse_global_mm && still->rmse_global_mm);
  std::printf("EuRoC: %.3f mm (identity %.3f mm), %.1f %% tracked\n", *tracked->rmse_global_mm,
              *still->rmse_global_mm, 100 * tracked->tracked_fraction);
  EXPECT_GE(tracked->tracked_fraction, 0.95);
  EXPECT_LT(*tracked->rmse_global_mm, 0.6 * *still->rmse_global_mm);  // measured 1.09 against 2.85 mm
}

}  // namespace
}  // namespace headtrack
