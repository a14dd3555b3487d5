// ASL/EuRoC dataset layout (docs/datasets.md): reading, frame-set grouping and writing.
#pragma once

#include <Eigen/Geometry>
#include <cstdint>
#include <filesystem>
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
  std::filesystem::path dir;          // .../camN
  std::vector<ImageRecord> images;    // rows whose image exists, increasing t_ns
  int skipped_missing = 0;            // data.csv rows whose file does not exist
};

// Synchronised images across cameras. image[c] indexes cams[c].images or is -1 when camera c has
// no image within the grouping tolerance (a dropped frame).
struct FrameSet {
  int64_t t_ns = 0;  // timestamp of the set: the earliest member's timestamp
  std::vector<int> image;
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
  std::vector<std::string> warnings;  // non-fatal problems, e.g. skipped rows

  Rig rig() const;
};

struct DatasetOptions {
  // Images whose timestamps differ by at most this much are grouped into one frame set. Default:
  // half of the shortest frame period found in the data (or 1 ms when unknown).
  std::optional<int64_t> sync_tolerance_ns;
  bool check_images = false;  // decode every PNG header during load (slow for long sequences)
};

Result<Dataset> load_dataset(const std::filesystem::path& dir, const DatasetOptions& options = {});

// Reads a camera's sensor.yaml (EuRoC layout; %YAML:1.0 header accepted).
Result<CameraModel> load_sensor_yaml(const std::filesystem::path& file, const std::string& name);
Result<void> save_sensor_yaml(const std::filesystem::path& file, const CameraModel& cam,
                              const std::string& comment = {});

// Reads a pose CSV in the head_groundtruth layout:
// #timestamp [ns],p_x [m],p_y [m],p_z [m],q_w [],q_x [],q_y [],q_z [] (extra columns ignored).
Result<std::vector<PoseSample>> load_pose_groundtruth_csv(const std::filesystem::path& file);
Result<void> save_pose_groundtruth_csv(const std::filesystem::path& file,
                                       const std::vector<PoseSample>& poses);

// Brain/eval point cloud: "#x [m],y [m],z [m]" in the head frame.
Result<std::vector<Eigen::Vector3d>> load_points_csv(const std::filesystem::path& file);
Result<void> save_points_csv(const std::filesystem::path& file,
                             const std::vector<Eigen::Vector3d>& points);

// Decodes an 8-bit image as grayscale and checks its size against the camera's resolution.
// Errors name the file (unreadable, truncated, wrong size).
Result<cv::Mat> load_image(const std::filesystem::path& file, int expected_width,
                           int expected_height);

// Writes a dataset incrementally (used by headtrack-sim and recording).
class DatasetWriter {
 public:
  static Result<DatasetWriter> create(const std::filesystem::path& dir, const Rig& rig);
  // Writes camN/data/<t_ns>.png and appends the row to camN/data.csv.
  Result<void> add_image(int cam, int64_t t_ns, const cv::Mat& image, int png_compression = 1);
  Result<void> add_groundtruth(const PoseSample& sample);
  Result<void> finish();  // flushes CSV files
  const std::filesystem::path& dir() const { return dir_; }

 private:
  std::filesystem::path dir_;
  Rig rig_;
  std::vector<std::string> csv_rows_;  // per camera, buffered data.csv text
  std::vector<PoseSample> groundtruth_;
};

}  // namespace headtrack
