// Recorder: producers copy into preallocated slots taken from lock-free free lists and publish
// the slot index; one writer thread encodes PNGs (through DatasetWriter) and appends CSV rows.
#include "io/recording/recorder.hpp"

#include <sys/statvfs.h>

#include <algorithm>
#include <array>
#include <boost/lockfree/queue.hpp>
#include <chrono>
#include <cmath>
#include <cstring>
#include <fstream>
#include <opencv2/core/utility.hpp>
#include <optional>

namespace headtrack {
namespace fs = std::filesystem;

namespace {

constexpr auto kIdleWake = std::chrono::milliseconds(50);  // writer re-checks stop when idle

// Preallocated slots and two fixed-capacity lock-free index queues: free -> producer fills ->
// filled -> writer consumes -> free. push/pop never allocate (fixed_sized nodes).
template <typename T>
class SlotQueue {
 public:
  explicit SlotQueue(size_t capacity) : slots_(capacity), free_(capacity), filled_(capacity) {
    for (size_t i = 0; i < capacity; ++i) free_.bounded_push(static_cast<uint32_t>(i));
  }
  std::vector<T>& slots() { return slots_; }
  // Producer side. The queue's pop/push order the slot's contents between threads.
  T* take_free(uint32_t& i) { return free_.pop(i) ? &slots_[i] : nullptr; }
  void publish(uint32_t i) { filled_.bounded_push(i); }  // cannot fail: at most capacity indices
  // Consumer side.
  T* take_filled(uint32_t& i) { return filled_.pop(i) ? &slots_[i] : nullptr; }
  void give_back(uint32_t i) { free_.bounded_push(i); }

 private:
  std::vector<T> slots_;
  boost::lockfree::queue<uint32_t, boost::lockfree::fixed_sized<true>> free_, filled_;
};

struct FrameSlot {
  std::vector<cv::Mat> image;  // per camera, at its resolution
  std::vector<int64_t> t_ns;
  std::vector<unsigned char> present;
};

struct EventSlot {
  int64_t t_ns = 0;
  double value = 0;
  std::array<char, 32> type{};
  std::array<char, 192> text{};
};

// Copies s into a fixed buffer, truncated, with the characters a CSV field cannot hold replaced.
template <size_t N>
void copy_field(std::array<char, N>& dst, std::string_view s) {
  const size_t n = std::min(s.size(), N - 1);
  for (size_t i = 0; i < n; ++i) {
    const char c = s[i];
    dst[i] = c == ',' ? ';' : (c == '\n' || c == '\r') ? ' ' : c;
  }
  dst[n] = '\0';
}

std::string mb_text(double mb) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", mb);
  return buf;
}

}  // namespace

void RecorderConfig::register_into(ConfigSchema& s) {
  s.add("recording.queue_frame_sets", &queue_frame_sets, 1, 1024, "frame sets", "frame sets buffered for the writer; when full, frames are dropped from the recording (never from tracking)");
  s.add("recording.queue_records", &queue_records, 16, 16384, "records", "poses and events (each) buffered for the writer");
  s.add("recording.png_compression", &png_compression, 0, 9, "", "PNG compression level of recorded images (low = fast)");
  s.add("recording.max_mb", &max_mb, 0, 1e9, "MiB", "stop recording before it exceeds this size; 0 = no limit");
  s.add("recording.min_free_mb", &min_free_mb, 0, 1e9, "MiB", "stop recording when the file system has less free space");
}

struct Recorder::Impl {
  Impl(const RecorderConfig& c, const Rig& r)
      : config(c), rig(r), frames(static_cast<size_t>(c.queue_frame_sets)),
        poses(static_cast<size_t>(c.queue_records)), events(static_cast<size_t>(c.queue_records)) {
    const size_t ncam = rig.cameras.size();
    for (FrameSlot& s : frames.slots()) {
      for (const CameraModel& cam : rig.cameras) {
        s.image.emplace_back(cam.height, cam.width, CV_8UC1, cv::Scalar(0));
      }
      s.t_ns.assign(ncam, 0);
      s.present.assign(ncam, 0);
    }
    last_t.assign(ncam, INT64_MIN);
    encode_ok.assign(ncam, 0);
    encode_bytes.assign(ncam, 0);
    encode_error.resize(ncam);
    for (const CameraModel& cam : rig.cameras) {
      raw_set_bytes += static_cast<uint64_t>(cam.width) * static_cast<uint64_t>(cam.height);
    }
  }

  void run();
  size_t drain_records();
  // 1 when a frame set was written, 0 when none was queued; sets self_stopped on a limit/error.
  size_t write_one_frame_set();
  void self_stop(const std::string& reason, std::optional<Error> error);
  void finish();
  uint64_t free_bytes() const;

  RecorderConfig config;
  Rig rig;
  fs::path dir;
  std::optional<DatasetWriter> writer;
  std::optional<PoseCsvWriter> pose_writer;
  std::ofstream event_out;

  SlotQueue<FrameSlot> frames;
  SlotQueue<PoseRecord> poses;
  SlotQueue<EventSlot> events;
  std::counting_semaphore<> work{0};  // one release per published slot and per stop request

  std::atomic<bool> active{false};          // add_* accept while true
  std::atomic<bool> stop_requested{false};  // stop(): drain, then finish
  bool self_stopped = false;                // writer thread only
  std::vector<int64_t> last_t;              // writer thread only: per camera, last written stamp
  std::vector<unsigned char> encode_ok;     // writer thread only: per camera, this set's result
  std::vector<uint64_t> encode_bytes;
  std::vector<std::string> encode_error;
  uint64_t raw_set_bytes = 0;               // size estimate before the first set is written
  uint64_t last_set_bytes = 0;

  std::atomic<uint64_t> sets_written{0}, images_written{0}, sets_dropped{0}, images_rejected{0};
  std::atomic<uint64_t> poses_written{0}, poses_dropped{0}, events_written{0}, events_dropped{0};
  std::atomic<uint64_t> bytes_written{0};

  mutable std::mutex mutex;  // guards the two members below
  std::string stop_reason;
  std::optional<Error> error;
  std::thread thread;
};

uint64_t Recorder::Impl::free_bytes() const {
  struct statvfs st{};
  if (::statvfs(dir.c_str(), &st) != 0) return UINT64_MAX;  // unknown: do not stop on it
  return static_cast<uint64_t>(st.f_bavail) * static_cast<uint64_t>(st.f_frsize);
}

void Recorder::Impl::self_stop(const std::string& reason, std::optional<Error> err) {
  active.store(false);
  self_stopped = true;
  const std::lock_guard lock(mutex);
  if (stop_reason.empty()) stop_reason = reason;
  if (err && !error) error = std::move(err);
}

size_t Recorder::Impl::drain_records() {
  size_t n = 0;
  uint32_t i = 0;
  while (PoseRecord* p = poses.take_filled(i)) {
    if (pose_writer->write(*p)) {
      poses_written.fetch_add(1, std::memory_order_relaxed);
      bytes_written.fetch_add(format_pose_row(*p).size() + 1, std::memory_order_relaxed);
    } else {
      poses_dropped.fetch_add(1, std::memory_order_relaxed);  // not finite: unreadable if written
    }
    poses.give_back(i);
    ++n;
  }
  while (EventSlot* e = events.take_filled(i)) {
    char value[32];
    std::snprintf(value, sizeof value, "%.17g", e->value);
    const std::string row = std::to_string(e->t_ns) + "," + e->type.data() + "," + value + "," +
                            e->text.data() + "\n";
    event_out << row;
    events_written.fetch_add(1, std::memory_order_relaxed);
    bytes_written.fetch_add(row.size(), std::memory_order_relaxed);
    events.give_back(i);
    ++n;
  }
  if (!event_out) self_stop("stopped: write error: " + (dir / "events.csv").string(),
                            make_error((dir / "events.csv").string() + ": write error"));
  return n;
}

size_t Recorder::Impl::write_one_frame_set() {
  uint32_t i = 0;
  FrameSlot* s = frames.take_filled(i);
  if (s == nullptr) return 0;
  const uint64_t estimate = last_set_bytes > 0 ? last_set_bytes : raw_set_bytes;
  const uint64_t free = free_bytes();
  const uint64_t min_free = static_cast<uint64_t>(config.min_free_mb * 1024 * 1024);
  const uint64_t max_bytes = static_cast<uint64_t>(config.max_mb * 1024 * 1024);
  const uint64_t written = bytes_written.load();
  if (free < min_free + estimate) {
    self_stop("stopped: disk limit reached (recording.min_free_mb = " + mb_text(config.min_free_mb) +
                  " MiB; " + std::to_string(free) + " bytes free)",
              std::nullopt);
  } else if (max_bytes > 0 && written + estimate > max_bytes) {
    self_stop("stopped: disk limit reached (recording.max_mb = " + mb_text(config.max_mb) +
                  " MiB, " + std::to_string(written) + " bytes written; " + std::to_string(free) +
                  " bytes free)",
              std::nullopt);
  }
  if (self_stopped) {
    sets_dropped.fetch_add(1, std::memory_order_relaxed);
    frames.give_back(i);
    return 1;
  }
  const size_t ncam = rig.cameras.size();
  for (size_t c = 0; c < ncam; ++c) {
    encode_ok[c] = 0;
    encode_bytes[c] = 0;
    encode_error[c].clear();
    if (s->present[c] && s->t_ns[c] <= last_t[c]) {  // a repeated stamp would reuse a file name
      images_rejected.fetch_add(1, std::memory_order_relaxed);
      s->present[c] = 0;
    }
  }
  // PNG encoding is the writer's cost: the cameras of a set are encoded in parallel on OpenCV's
  // thread pool (DatasetWriter::add_image may be called from several threads).
  cv::parallel_for_(cv::Range(0, static_cast<int>(ncam)), [&](const cv::Range& range) {
    for (int ci = range.start; ci < range.end; ++ci) {
      const auto c = static_cast<size_t>(ci);
      if (!s->present[c]) continue;
      auto r = writer->add_image(ci, s->t_ns[c], s->image[c], config.png_compression);
      if (!r) {
        encode_error[c] = r.error().message;
        continue;
      }
      encode_ok[c] = 1;
      std::error_code ec;
      const auto size = fs::file_size(
          dir / rig.cameras[c].name / "data" / (std::to_string(s->t_ns[c]) + ".png"), ec);
      if (!ec) encode_bytes[c] = size;
    }
  });
  uint64_t set_bytes = 0;
  for (size_t c = 0; c < ncam; ++c) {
    if (encode_ok[c]) {
      last_t[c] = s->t_ns[c];
      set_bytes += encode_bytes[c];
      images_written.fetch_add(1, std::memory_order_relaxed);
    } else if (!encode_error[c].empty() && !self_stopped) {
      self_stop("stopped: write error: " + encode_error[c], make_error(encode_error[c]));
    }
  }
  frames.give_back(i);
  if (self_stopped) return 1;
  last_set_bytes = set_bytes;
  bytes_written.fetch_add(set_bytes, std::memory_order_relaxed);
  sets_written.fetch_add(1, std::memory_order_relaxed);
  return 1;
}

void Recorder::Impl::finish() {
  // Whatever is still queued was not recorded.
  uint32_t i = 0;
  while (frames.take_filled(i)) {
    sets_dropped.fetch_add(1, std::memory_order_relaxed);
    frames.give_back(i);
  }
  while (poses.take_filled(i)) {
    poses_dropped.fetch_add(1, std::memory_order_relaxed);
    poses.give_back(i);
  }
  while (events.take_filled(i)) {
    events_dropped.fetch_add(1, std::memory_order_relaxed);
    events.give_back(i);
  }
  pose_writer->flush();
  event_out.flush();
  std::optional<Error> err;
  if (!event_out) err = make_error((dir / "events.csv").string() + ": write error");
  if (auto r = writer->finish(); !r) err = r.error();  // e.g. a camera that got no image
  std::error_code ec;
  for (const CameraModel& cam : rig.cameras) {
    const auto size = fs::file_size(dir / cam.name / "data.csv", ec);
    if (!ec) bytes_written.fetch_add(size, std::memory_order_relaxed);
  }
  const std::lock_guard lock(mutex);
  if (err && !error) error = std::move(err);
}

void Recorder::Impl::run() {
  for (;;) {
    // Read the request first: everything published before stop() was called gets written.
    const bool stopping = stop_requested.load(std::memory_order_acquire);
    size_t did = drain_records();
    if (!self_stopped) did += write_one_frame_set();
    if (self_stopped) break;
    if (did == 0) {
      if (stopping) break;
      pose_writer->flush();  // idle: make what is written visible to readers of the files
      event_out.flush();
      (void)work.try_acquire_for(kIdleWake);
    }
  }
  finish();
}

Recorder::Recorder(RecorderConfig config) : config_(config) {}

Recorder::~Recorder() { (void)stop("recorder destroyed"); }

Result<void> Recorder::start(const fs::path& dir, const Rig& rig) {
  if (impl_ && impl_->thread.joinable()) {
    return make_error(dir.string() + ": a recording is already running in " + impl_->dir.string());
  }
  const RecorderConfig& c = config_;
  if (c.queue_frame_sets < 1 || c.queue_frame_sets > 1024 || c.queue_records < 16 ||
      c.queue_records > 16384 || c.png_compression < 0 || c.png_compression > 9 ||
      !(c.max_mb >= 0) || !(c.min_free_mb >= 0)) {
    return make_error(dir.string() + ": recording configuration out of range (recording.*)");
  }
  auto writer = DatasetWriter::create(dir, rig);
  if (!writer) return writer.error();
  auto pose_writer = PoseCsvWriter::open(dir / "poses.csv");
  if (!pose_writer) return pose_writer.error();
  std::unique_ptr<Impl> impl;
  try {
    impl = std::make_unique<Impl>(config_, rig);
  } catch (const std::exception& e) {
    return make_error(dir.string() + ": cannot allocate the recording queues: " + e.what());
  }
  impl->dir = dir;
  impl->writer.emplace(std::move(writer.value()));
  impl->pose_writer.emplace(std::move(pose_writer.value()));
  impl->event_out.open(dir / "events.csv", std::ios::binary | std::ios::trunc);
  impl->event_out << "#timestamp [ns],type,value,text\n";
  if (!impl->event_out) return make_error((dir / "events.csv").string() + ": cannot write");
  impl->active.store(true);
  Impl* p = impl.get();
  try {
    impl->thread = std::thread([p] { p->run(); });
  } catch (const std::system_error& e) {
    return make_error(dir.string() + ": cannot start the recording thread: " + e.what());
  }
  impl_ = std::move(impl);
  return {};
}

bool Recorder::add_frame_set(std::span<const RecorderImage> images) {
  Impl* p = impl_.get();
  if (p == nullptr || !p->active.load(std::memory_order_acquire)) return false;
  uint32_t i = 0;
  FrameSlot* s = p->frames.take_free(i);
  if (s == nullptr) {
    p->sets_dropped.fetch_add(1, std::memory_order_relaxed);
    return false;
  }
  std::fill(s->present.begin(), s->present.end(), 0);
  size_t accepted = 0;
  for (const RecorderImage& im : images) {
    const auto c = static_cast<size_t>(im.camera);
    if (im.camera < 0 || c >= s->image.size() || im.image.size != s->image[c].size ||
        im.image.type() != CV_8UC1 || s->present[c]) {
      p->images_rejected.fetch_add(1, std::memory_order_relaxed);
      continue;
    }
    im.image.copyTo(s->image[c]);  // same size and type: copies into the slot's buffer
    s->t_ns[c] = im.t_ns;
    s->present[c] = 1;
    ++accepted;
  }
  if (accepted == 0) {
    p->frames.give_back(i);
    return false;
  }
  p->frames.publish(i);
  p->work.release();
  return true;
}

bool Recorder::add_pose(const PoseRecord& pose) {
  Impl* p = impl_.get();
  if (p == nullptr || !p->active.load(std::memory_order_acquire)) return false;
  uint32_t i = 0;
  PoseRecord* s = p->poses.take_free(i);
  if (s == nullptr) {
    p->poses_dropped.fetch_add(1, std::memory_order_relaxed);
    return false;
  }
  *s = pose;
  p->poses.publish(i);
  p->work.release();
  return true;
}

bool Recorder::add_event(int64_t t_ns, std::string_view type, double value, std::string_view text) {
  Impl* p = impl_.get();
  if (p == nullptr || !p->active.load(std::memory_order_acquire)) return false;
  uint32_t i = 0;
  EventSlot* s = p->events.take_free(i);
  if (s == nullptr) {
    p->events_dropped.fetch_add(1, std::memory_order_relaxed);
    return false;
  }
  s->t_ns = t_ns;
  s->value = value;
  copy_field(s->type, type);
  copy_field(s->text, text);
  p->events.publish(i);
  p->work.release();
  return true;
}

Result<void> Recorder::stop(const std::string& reason) {
  Impl* p = impl_.get();
  if (p == nullptr) return {};
  if (p->thread.joinable()) {
    p->active.store(false);
    p->stop_requested.store(true, std::memory_order_release);
    p->work.release();
    p->thread.join();
  }
  const std::lock_guard lock(p->mutex);
  if (p->stop_reason.empty()) p->stop_reason = "stopped: " + reason;
  if (p->error) return *p->error;
  return {};
}

RecordingStatus Recorder::status() const {
  RecordingStatus st;
  const Impl* p = impl_.get();
  if (p == nullptr) return st;
  st.active = p->active.load();
  st.dir = p->dir;
  st.frame_sets_written = p->sets_written.load();
  st.images_written = p->images_written.load();
  st.frame_sets_dropped = p->sets_dropped.load();
  st.images_rejected = p->images_rejected.load();
  st.poses_written = p->poses_written.load();
  st.poses_dropped = p->poses_dropped.load();
  st.events_written = p->events_written.load();
  st.events_dropped = p->events_dropped.load();
  st.bytes_written = p->bytes_written.load();
  const std::lock_guard lock(p->mutex);
  st.stop_reason = p->stop_reason;
  return st;
}

}  // namespace headtrack
