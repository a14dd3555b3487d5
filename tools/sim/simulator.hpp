// headtrack-sim: renders a synthetic multi-camera head-tracking dataset (EuRoC/ASL layout) with
// ground truth, from a rig, a head model, a motion programme and events.
#pragma once

#include <Eigen/Geometry>
#include <array>
#include <cstdint>
#include <filesystem>
#include <iosfwd>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "pipeline/core/result.hpp"
#include "tools/sim/camera_view.hpp"
#include "tools/sim/head_model.hpp"
#include "tools/sim/motion.hpp"
#include "tools/sim/rig.hpp"

namespace headtrack::sim {

struct SimConfig {
  std::string rig = "pet4";  // pet4 | mri2 | dataset folder
  bool hires = false;        // mri2 at 1284x724
  std::string motion = "static";
  int frames = 100;
  uint64_t seed = 0;
  std::filesystem::path out;
  bool overwrite = false;  // replace an earlier headtrack-sim output in `out`

  double motion_scale = 1.0;
  double motion_speed = 1.0;
  bool motion_fit = false;
  double motion_offset_s = 0;
  std::vector<std::string> events;  // --event specs
  double drop_rate = 0;

  std::filesystem::path head_file, texture_file;  // empty: the bundled Lee Perry-Smith scan
  std::optional<std::array<double, 6>> head_pose;  // x y z (mm) rx ry rz (deg): T_rig_head_ref

  double exposure_ms = -1;  // < 0: the rig's default
  int blur_subframes = 0;   // 0: adaptive from the predicted pixel motion
  int max_subframes = 16;
  int supersample = 0;      // 0: per rig (pet4 1 for speed, mri2 2), else 1..4
  double vignetting = 0;
  double skin_detail = 0.12;
  SensorModel sensor;
  bool mark_landmarks = false;

  int threads = 0;  // 0: hardware concurrency
  int png_compression = 1;
  int64_t t0_ns = 1'000'000'000;  // timestamp of frame 0
  bool progress = true;
  std::string command_line;  // recorded in sim.yaml
};

// A parsed --event.
struct SimEvent {
  std::string spec;
  std::string kind;  // eyebrow | smile | talk | leave-pair | drop
  int index = -1;    // pair (leave-pair) or camera (drop)
  int f0 = 0, f1 = 0;
  // leave-pair: full offset applied about the head centre (rig frame).
  Eigen::Vector3d rotvec = Eigen::Vector3d::Zero();
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();
};

Result<SimEvent> parse_event(const std::string& spec);

// Everything prepared for rendering; frames can then be rendered in any order.
class Simulator {
 public:
  static Result<std::unique_ptr<Simulator>> create(const SimConfig& config);

  int frame_count() const { return config_.frames; }
  int camera_count() const { return static_cast<int>(views_.size()); }
  int64_t frame_time_ns(int frame) const;
  // Head pose (ground truth) at a time in seconds from frame 0, events included.
  Eigen::Isometry3d head_pose(double t) const;
  // Pose of the body (the scan's shoulders) in the head frame's reference convention: T_ref,
  // moved only by leave-pair events (the whole subject shifts).
  Eigen::Isometry3d body_pose(double t) const;
  // The frame's images; an empty Mat for a dropped camera image.
  std::vector<cv::Mat> render_frame(int frame, RenderScratch& scratch, int* subframes = nullptr) const;
  bool dropped(int frame, int cam) const;

  const RigSetup& rig() const { return rig_; }
  const HeadModel& head() const { return head_; }
  const Motion& motion() const { return motion_; }
  const std::vector<SimEvent>& events() const { return events_; }
  const CameraView& view(int cam) const { return views_[static_cast<size_t>(cam)]; }
  const SimConfig& config() const { return config_; }
  double exposure_s() const { return exposure_s_; }

 private:
  Simulator() = default;
  std::array<float, 3> face_actions(double t) const;
  // The leave-pair offsets at time t for a head whose motion pose is T (identity outside
  // events): the whole subject shifts (body and head), the head also turns about its centre.
  struct Offsets {
    Eigen::Isometry3d body = Eigen::Isometry3d::Identity();
    Eigen::Isometry3d head = Eigen::Isometry3d::Identity();
  };
  Offsets event_offsets(double t, const Eigen::Isometry3d& T) const;
  int subframes_for(double t) const;
  Result<void> resolve_leave_pair(SimEvent& e);

  SimConfig config_;
  RigSetup rig_;
  HeadModel head_;
  Scene scene_;
  Motion motion_;
  std::vector<SimEvent> events_;
  std::vector<CameraView> views_;
  // What is rendered per frame: the head, plus the body when it can move (leave-pair).
  Mesh subject_;
  std::vector<float> subject_weight_;  // 1 head, 0 body, neck in between
  double exposure_s_ = 0;
};

struct SimSummary {
  int frames = 0;
  int images_written = 0;
  int images_dropped = 0;
  double wall_s = 0;            // everything, start-up included
  double setup_s = 0;           // head model, scene, distortion maps, backgrounds
  double frame_sets_per_s = 0;  // frames / (wall_s - setup_s): the rendering rate
  double mean_subframes = 0;
};

// Renders the whole dataset into config.out (progress on `log` when given).
Result<SimSummary> run_simulation(const SimConfig& config, std::ostream* log);

}  // namespace headtrack::sim
