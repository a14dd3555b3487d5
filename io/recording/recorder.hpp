// Recording of raw synchronised frames, poses and events into a dataset (docs/datasets.md,
// "Recordings") that headtrack-process can reprocess. Recording never costs the tracker a frame:
// the add_* calls copy into preallocated slots and return at once, dropping (and counting) when
// the writer thread is behind; disk limits stop the recording, never the caller.
#pragma once

#include <atomic>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <mutex>
#include <opencv2/core.hpp>
#include <semaphore>
#include <span>
#include <string>
#include <string_view>
#include <thread>
#include <vector>

#include "config/config_schema.hpp"
#include "io/dataset.hpp"
#include "io/pose_csv.hpp"
#include "pipeline/core/camera.hpp"
#include "pipeline/core/result.hpp"

namespace headtrack {

struct RecorderConfig {
  int queue_frame_sets = 16;   // preallocated frame-set slots between caller and writer
  int queue_records = 1024;    // preallocated slots for poses and for events (each)
  int png_compression = 1;     // 0..9; low levels keep the writer ahead of 60 Hz
  double max_mb = 0;           // stop when the recording would exceed this size; 0 = no limit
  double min_free_mb = 1024;   // stop when the file system has less free space than this

  void register_into(ConfigSchema& schema);  // recording.* keys
};

// One camera image of a frame set. image is a header: the pixels are copied by add_frame_set.
// t_ns names the file (camN/data/<t_ns>.png); give the cameras of one set the same stamp (or
// stamps within half a frame period) so the recording groups back into the same sets.
struct RecorderImage {
  int camera = 0;
  int64_t t_ns = 0;
  cv::Mat image;  // 8-bit gray at the camera's resolution
};

struct RecordingStatus {
  bool active = false;
  std::filesystem::path dir;
  uint64_t frame_sets_written = 0;
  uint64_t images_written = 0;
  uint64_t frame_sets_dropped = 0;  // queue full, or arrived after a self-stop began
  uint64_t images_rejected = 0;     // wrong size/type, unknown camera, repeated timestamp
  uint64_t poses_written = 0, poses_dropped = 0;
  uint64_t events_written = 0, events_dropped = 0;
  uint64_t bytes_written = 0;
  // Empty while active (and while stop() drains). "stopped: <reason given to stop()>",
  // "stopped: disk limit reached (...
  // bytes free)" or "stopped: write error: <file>: ...".
  std::string stop_reason;
};

class Recorder {
 public:
  explicit Recorder(RecorderConfig config = {});
  ~Recorder();  // stops (reason "recorder destroyed") and joins the writer
  Recorder(const Recorder&) = delete;
  Recorder& operator=(const Recorder&) = delete;

  // Creates the dataset in dir (new or empty folder), allocates the queues at the rig's
  // resolutions and starts the writer thread. A previous recording must be stopped first.
  Result<void> start(const std::filesystem::path& dir, const Rig& rig);
  // Non-blocking, allocation-free, callable from any thread. false: not recorded (not active,
  // queue full, or a bad image; counted in status()).
  bool add_frame_set(std::span<const RecorderImage> images);
  bool add_pose(const PoseRecord& pose);
  // events.csv row; type and text are truncated to 31 and 191 bytes, commas and line breaks in
  // them become ';' and ' ' (CSV fields are not quoted).
  bool add_event(int64_t t_ns, std::string_view type, double value, std::string_view text);
  // Writes what is queued, then finishes the dataset (camN/data.csv ...). Idempotent: after a
  // self-stop it only joins the writer and returns the error that stopped it, if any.
  Result<void> stop(const std::string& reason);
  RecordingStatus status() const;

 private:
  struct Impl;
  RecorderConfig config_;
  std::unique_ptr<Impl> impl_;
};

}  // namespace headtrack
