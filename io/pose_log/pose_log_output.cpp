#include "io/pose_log/pose_log_output.hpp"

#include <cmath>
#include <system_error>

namespace headtrack {

namespace fs = std::filesystem;

PoseRecord to_pose_record(const PublishedPose& p) {
  PoseRecord r;
  r.frame = p.frame_set;
  // The frame set's timestamp (replay: dataset time, as in recordings) when the pose carries it;
  // poses decoded from the wire do not, and use mid-exposure CLOCK_REALTIME.
  r.t_ns = p.t_frame_set_ns != 0 ? p.t_frame_set_ns : p.t_mid_exposure_realtime_ns;
  r.status = p.status;
  r.q = p.q;
  r.t_mm = p.t_mm;
  r.landmarks = p.landmarks;
  r.inliers = p.inliers;
  r.rms_px = p.rms_px;
  r.flags = p.flags;
  return r;
}

PoseLogOutput::PoseLogOutput(const PoseLogConfig& config, fs::path path)
    : path_(std::move(path)),
      max_bytes_(static_cast<uint64_t>(config.max_size_mb * 1024.0 * 1024.0)),
      max_age_(std::chrono::nanoseconds(static_cast<int64_t>(config.max_age_s * 1e9))),
      max_files_(config.max_files) {}

Result<std::unique_ptr<PoseLogOutput>> PoseLogOutput::create(const PoseLogConfig& config,
                                                             const fs::path& state_dir) {
  if (config.path.empty()) return make_error("pose_log.path: empty");
  if (!(config.max_size_mb > 0) || !std::isfinite(config.max_size_mb))
    return make_error("pose_log.max_size_mb: must be > 0");
  if (!(config.max_age_s > 0) || !std::isfinite(config.max_age_s))
    return make_error("pose_log.max_age_s: must be > 0");
  if (config.max_files < 1) return make_error("pose_log.max_files: must be >= 1");
  fs::path path = config.path;
  if (path.is_relative()) path = state_dir / path;
  std::unique_ptr<PoseLogOutput> out(new PoseLogOutput(config, path));

  std::error_code ec;
  if (path.has_parent_path()) fs::create_directories(path.parent_path(), ec);
  if (ec) return make_error("pose_log.path: " + path.parent_path().string() + ": " + ec.message());
  if (fs::exists(path, ec) && fs::file_size(path, ec) > 0) {
    if (auto r = out->rotate(); !r) return make_error("pose_log.path: " + r.error().message);
  } else if (auto r = out->open_fresh(); !r) {
    return make_error("pose_log.path: " + r.error().message);
  }
  // Opened here, written only by the writer thread from now on.
  out->writer_ = std::thread([o = out.get()] { o->writer_loop(); });
  return out;
}

PoseLogOutput::~PoseLogOutput() {
  if (writer_.joinable()) {
    // May wait for queue space: only at shutdown, never on the publish path.
    queue_.wait_enqueue(Item{PoseRecord{}, true});
    writer_.join();
  }
}

void PoseLogOutput::publish(const PublishedPose& pose) {
  // Lost heartbeats (no frame set behind them, frame_set -1) would break the pose CSV's
  // increasing frame order; the log holds one row per frame set.
  if (pose.frame_set < 0) return;
  // try_enqueue never allocates or waits: a disk that falls behind loses rows, not frames.
  if (!queue_.try_enqueue(Item{to_pose_record(pose), false}))
    stats_.dropped.fetch_add(1, std::memory_order_relaxed);
}

Result<void> PoseLogOutput::open_fresh() {
  out_.close();
  out_.clear();
  out_.open(path_, std::ios::binary | std::ios::trunc);
  if (!out_) return make_error(path_.string() + ": cannot open for writing");
  out_ << kPoseCsvHeader << '\n';
  out_.flush();
  if (!out_) return make_error(path_.string() + ": write error");
  bytes_ = std::char_traits<char>::length(kPoseCsvHeader) + 1;
  opened_at_ = std::chrono::steady_clock::now();
  return {};
}

Result<void> PoseLogOutput::rotate() {
  out_.close();
  std::error_code ec;
  // path.N is the oldest and goes; path.k becomes path.(k+1); the current file becomes path.1.
  auto numbered = [&](int k) { return fs::path(path_.string() + "." + std::to_string(k)); };
  fs::remove(numbered(max_files_), ec);
  for (int k = max_files_ - 1; k >= 1; --k) {
    if (fs::exists(numbered(k), ec)) {
      fs::rename(numbered(k), numbered(k + 1), ec);
      if (ec) return make_error(numbered(k).string() + ": cannot rename: " + ec.message());
    }
  }
  if (fs::exists(path_, ec)) {
    fs::rename(path_, numbered(1), ec);
    if (ec) return make_error(path_.string() + ": cannot rename: " + ec.message());
  }
  return open_fresh();
}

void PoseLogOutput::writer_loop() {
  Item item;
  for (;;) {
    queue_.wait_dequeue(item);
    if (item.end) break;
    const PoseRecord& r = item.record;
    // Same rule as PoseCsvWriter: a row load_pose_csv would reject is never written.
    if (!r.q.coeffs().allFinite() || !r.t_mm.allFinite() || !std::isfinite(r.rms_px)) {
      stats_.errors.fetch_add(1, std::memory_order_relaxed);
      stats_.note_error(path_.string() + ": frame " + std::to_string(r.frame) + ": non-finite pose not logged");
      continue;
    }
    const std::string row = format_pose_row(item.record) + '\n';
    // A file always takes at least one row, so a tiny max_size cannot loop on rotation.
    const bool too_big = bytes_ + row.size() > max_bytes_ &&
                         bytes_ > std::char_traits<char>::length(kPoseCsvHeader) + 1;
    const bool too_old = std::chrono::steady_clock::now() - opened_at_ >= max_age_;
    if (too_big || too_old || !out_.is_open()) {
      if (auto rotated = rotate(); !rotated) {
        stats_.errors.fetch_add(1, std::memory_order_relaxed);
        stats_.note_error(rotated.error().message);
        continue;  // this row is lost; the next one tries again
      }
    }
    out_ << row;
    if (!out_) {
      stats_.errors.fetch_add(1, std::memory_order_relaxed);
      stats_.note_error(path_.string() + ": write error");
      out_.close();  // reopened (rotated) on the next row
      continue;
    }
    bytes_ += row.size();
    stats_.sent.fetch_add(1, std::memory_order_relaxed);
    // Flush whenever the queue runs dry: at most the rows of one burst are lost in a crash.
    if (queue_.size_approx() == 0) out_.flush();
  }
  out_.flush();
  out_.close();
}

OutputCounters PoseLogOutput::counters() const { return stats_.snapshot(0); }

Result<std::unique_ptr<PoseOutput>> make_pose_log_output(const PoseLogConfig& config,
                                                         const fs::path& state_dir) {
  auto out = PoseLogOutput::create(config, state_dir);
  if (!out) return out.error();
  return std::unique_ptr<PoseOutput>(std::move(*out));
}

}  // namespace headtrack
