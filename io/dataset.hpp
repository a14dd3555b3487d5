// ASL/EuRoC dataset layout (docs/datasets.md): reading, frame-set grouping and writing.
#pragma once

#include <Eigen/Geometry>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "pipeline/core/camera.hpp"
#include "pipeline/core/result.hpp"

namespace cv {
class Mat;
}

namespace headtrack {

struct ImageRecord {
  int64_t t_ns = 0;
  std::filesystem::path path;  // absolute path of the PNG
  int csv_line = 0;            // line in camN/data.csv, for error messages
};

struct CameraStream {
  CameraModel model;
  std::filesystem::path dir;        // .../camN
  std::vector<ImageRecord> images;  // rows whose image exists, increasing t_ns
  int skipped_missing = 0;          // data.csv rows whose file does not exist
};

// Synchronised images across cameras. image[c] indexes cams[c].images or is -1 when camera c has
// no image within the grouping tolerance (a dropped frame).
struct FrameSet {
  int64_t t_ns = 0;  // timestamp of the set: the earliest member's timestamp
  std::vector<int> image;
};

// A named point in the head frame, metres (head_model/face_landmarks.csv).
struct NamedPoint {
  std::string name;
  Eigen::Vector3d p_head = Eigen::Vector3d::Zero();
};

// A pose sample: head pose in the rig frame, T_rig_head (p_rig = T_rig_head * p_head).
struct PoseSample {
  int64_t t_ns = 0;
  Eigen::Isometry3d T_rig_head = Eigen::Isometry3d::Identity();
};

struct Dataset {
  std::filesystem::path root;  // folder holding camN/ (the mav0/ folder when wrapped)
  std::vector<CameraStream> cams;
  std::vector<FrameSet> frame_sets;
  // head_groundtruth/data.csv, or EuRoC's state_groundtruth_estimate0/data.csv converted to
  // head poses (the tracked "head" is the static world: T_rig_head = T_W_B^-1). Empty if absent.
  std::vector<PoseSample> groundtruth;
  std::string groundtruth_source;  // file it came from; empty when none
  // Optional eval model: brain point cloud in the head frame, metres (head_model/brain_points.csv).
  std::vector<Eigen::Vector3d> brain_points_head;
  // Optional named face landmarks in the head frame, metres (head_model/face_landmarks.csv).
  std::vector<NamedPoint> face_landmarks_head;
  int64_t sync_tolerance_ns = 0;      // the grouping tolerance that was used
  std::vector<std::string> warnings;  // non-fatal problems, e.g. skipped rows

  Rig rig() const;
};

struct DatasetOptions {
  // Images whose timestamps differ by at most this much are grouped into one frame set. Default:
  // half of the shortest frame period found in the data (median spacing per camera; 1 ms when
  // unknown). See group_frame_sets.
  std::optional<int64_t> sync_tolerance_ns;
  // Check every PNG's signature, IHDR size and trailing IEND during load (reads 45 bytes of each).
  bool check_images = false;
};

Result<Dataset> load_dataset(const std::filesystem::path& dir, const DatasetOptions& options = {});

// Groups the cameras' images into frame sets (docs/datasets.md, "Frame sets"): the earliest
// image not yet grouped anchors a set, and each camera contributes its earliest ungrouped image
// within tolerance_ns after the anchor, or -1. Sets are in increasing t_ns.
std::vector<FrameSet> group_frame_sets(const std::vector<CameraStream>& cams, int64_t tolerance_ns);
// Half of the shortest camera frame period (median spacing of each camera's timestamps), or 1 ms
// when no camera has two images.
int64_t default_sync_tolerance_ns(const std::vector<CameraStream>& cams);

// Reads a camera's sensor.yaml (EuRoC layout; %YAML:1.0 header accepted).
Result<CameraModel> load_sensor_yaml(const std::filesystem::path& file, const std::string& name);
Result<void> save_sensor_yaml(const std::filesystem::path& file, const CameraModel& cam,
                              const std::string& comment = {});

// Reads a pose CSV in the head_groundtruth layout:
// #timestamp [ns],p_x [m],p_y [m],p_z [m],q_w [],q_x [],q_y [],q_z [] (extra columns ignored).
Result<std::vector<PoseSample>> load_pose_groundtruth_csv(const std::filesystem::path& file);
Result<void> save_pose_groundtruth_csv(const std::filesystem::path& file,
                                       const std::vector<PoseSample>& poses);

// EuRoC body ground truth, "#timestamp,p_RS_R_x [m],p_RS_R_y [m],p_RS_R_z [m],q_RS_w [],q_RS_x [],
// q_RS_y [],q_RS_z [],..." (also OpenVINS' "#time(ns),px,py,pz,qw,qx,qy,qz,..."): body pose T_W_B
// in the world. Returned as head poses with the static world as the tracked object and the body
// as the rig: T_rig_head = T_W_B^-1.
Result<std::vector<PoseSample>> load_euroc_body_groundtruth_csv(const std::filesystem::path& file);

// The same body trajectory in the TUM RGB-D text layout ("timestamp tx ty tz qx qy qz qw",
// seconds, whitespace-separated, '#' comments), as OpenVINS ships the original EuRoC Vicon
// ground truth (V1_01_easy_original.txt). T_rig_head = T_W_B^-1.
Result<std::vector<PoseSample>> load_tum_body_groundtruth_txt(const std::filesystem::path& file);

// Brain/eval point cloud: "#x [m],y [m],z [m]" in the head frame.
Result<std::vector<Eigen::Vector3d>> load_points_csv(const std::filesystem::path& file);
Result<void> save_points_csv(const std::filesystem::path& file,
                             const std::vector<Eigen::Vector3d>& points);

// Named points: "#name,x [m],y [m],z [m]" in the head frame; names are unique and comma-free.
Result<std::vector<NamedPoint>> load_named_points_csv(const std::filesystem::path& file);
Result<void> save_named_points_csv(const std::filesystem::path& file,
                                   const std::vector<NamedPoint>& points);

// Decodes an 8-bit image as grayscale and checks its size against the camera's resolution.
// Errors name the file (unreadable, truncated, wrong size).
Result<cv::Mat> load_image(const std::filesystem::path& file, int expected_width,
                           int expected_height);

// Writes a dataset incrementally (used by headtrack-sim and recording). create() makes
// camN/{data/, sensor.yaml} in a new or empty folder; finish() writes camN/data.csv,
// head_groundtruth/data.csv (when samples were added) and head_model/ files (when set).
// add_image, add_groundtruth and the head-model setters may be called from several threads at
// once (the simulator renders cameras in parallel); finish() must not race with them.
class DatasetWriter {
 public:
  static Result<DatasetWriter> create(const std::filesystem::path& dir, const Rig& rig);
  // Writes camN/data/<t_ns>.png (8-bit gray or BGR, the camera's resolution) and records the
  // row for camN/data.csv. Timestamps of one camera must be unique; any order is accepted.
  Result<void> add_image(int cam, int64_t t_ns, const cv::Mat& image, int png_compression = 1);
  Result<void> add_groundtruth(const PoseSample& sample);
  void set_brain_points(std::vector<Eigen::Vector3d> points_head);
  void set_face_landmarks(std::vector<NamedPoint> landmarks_head);
  Result<void> finish();  // writes the CSV files (rows sorted by time)
  const std::filesystem::path& dir() const { return dir_; }

 private:
  DatasetWriter() = default;

  std::filesystem::path dir_;
  Rig rig_;
  std::unique_ptr<std::mutex> mutex_;  // guards the members below; unique_ptr keeps us movable
  std::vector<std::vector<int64_t>> stamps_;  // per camera, timestamps of written images
  std::vector<PoseSample> groundtruth_;
  std::vector<Eigen::Vector3d> brain_points_;
  std::vector<NamedPoint> face_landmarks_;
};

}  // namespace headtrack
