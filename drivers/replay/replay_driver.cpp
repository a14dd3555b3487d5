// ReplayDriver: a decode thread fills a bounded read-ahead ring of preallocated frame sets; an
// emission thread sleeps to absolute CLOCK_MONOTONIC deadlines and copies each set into the
// sink's buffers, stamping it with the host clock as a camera's driver would.
#include "drivers/replay/replay_driver.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <opencv2/imgcodecs.hpp>

#include "io/png_check.hpp"

namespace headtrack {
namespace {

constexpr int64_t kLateToleranceNs = 1'000'000;      // "late": emitted > 1 ms after the deadline
constexpr int64_t kSleepChunkNs = 10'000'000;        // longest uninterrupted sleep: stop latency
constexpr int64_t kAcquireRetryNs = 200'000;         // speed 0: wait before asking for a buffer again
constexpr int64_t kStartLeadNs = 2'000'000;          // first deadline after start(), room for setup

int64_t now_ns(clockid_t clock) {
  timespec ts{};
  clock_gettime(clock, &ts);
  return int64_t{ts.tv_sec} * 1'000'000'000 + ts.tv_nsec;
}

timespec to_timespec(int64_t t_ns) {
  timespec ts{};
  ts.tv_sec = static_cast<time_t>(t_ns / 1'000'000'000);
  ts.tv_nsec = static_cast<long>(t_ns % 1'000'000'000);
  return ts;
}

void sleep_for_ns(int64_t ns) {
  timespec ts = to_timespec(ns);
  while (clock_nanosleep(CLOCK_MONOTONIC, 0, &ts, &ts) == EINTR) {
  }
}

// Reads a whole file into bytes (reused: it only grows), with POSIX calls so that the decode
// thread does not allocate a stream buffer per image.
Result<void> read_file_into(const std::filesystem::path& file, std::vector<unsigned char>& bytes) {
  const int fd = ::open(file.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) return make_error(file.string() + ": cannot open image: " + std::strerror(errno));
  struct stat st{};
  if (::fstat(fd, &st) != 0) {
    const int err = errno;
    ::close(fd);
    return make_error(file.string() + ": cannot stat image: " + std::strerror(err));
  }
  const size_t size = static_cast<size_t>(st.st_size);
  if (bytes.size() < size) bytes.resize(size);
  size_t got = 0;
  while (got < size) {
    const ssize_t r = ::read(fd, bytes.data() + got, size - got);
    if (r < 0 && errno == EINTR) continue;
    if (r <= 0) {
      const int err = errno;
      ::close(fd);
      return make_error(file.string() + ": read error" +
                        (r < 0 ? std::string(": ") + std::strerror(err) : " (file shrank)"));
    }
    got += static_cast<size_t>(r);
  }
  ::close(fd);
  bytes.resize(size);  // shrinking keeps the capacity
  return {};
}

}  // namespace

void ReplayConfig::register_into(ConfigSchema& s) {
  s.add("replay.dataset", &dataset, {}, "dataset folder to replay (camN/ or mav0/camN/, docs/datasets.md)");
  s.add("replay.speed", &speed, 0, 1000, "x", "playback speed: 1 = real time, 4 = 4x faster; 0 = as fast as the pipeline takes frames (none dropped)");
  s.add("replay.loop", &loop, "restart at replay.start_s after the last frame set (timestamps keep increasing)");
  s.add("replay.start_s", &start_s, 0, 1e7, "s", "start this far after the dataset's first frame set");
  s.add("replay.exposure_us", &exposure_us, 0, 1e6, "us", "exposure duration reported with each frame");
  s.add("replay.readout_us", &readout_us, 0, 1e6, "us", "delay from exposure end to frame arrival, as a camera's readout and link");
  s.add("replay.read_ahead", &read_ahead, 1, 1024, "frame sets", "frame sets decoded ahead of emission");
}

struct ReplayDriver::Slot {
  std::vector<unsigned char> present;  // per camera: the set has an image of this camera
  std::vector<int64_t> t_dataset_ns;   // per camera, with the loop offset added
  std::vector<cv::Mat> image;          // per camera, allocated once at the camera's resolution
  std::vector<std::string> error;      // per camera: non-empty when the image is unusable
};

Result<std::unique_ptr<ReplayDriver>> ReplayDriver::open(const ReplayConfig& config) {
  if (config.dataset.empty()) return make_error("replay.dataset is not set (the folder to replay)");
  if (!std::isfinite(config.speed) || config.speed < 0) {
    return make_error("replay.speed must be >= 0 (0 = as fast as possible), got " +
                      std::to_string(config.speed));
  }
  if (!std::isfinite(config.start_s) || config.start_s < 0) {
    return make_error("replay.start_s must be >= 0, got " + std::to_string(config.start_s));
  }
  if (!std::isfinite(config.exposure_us) || config.exposure_us < 0 ||
      !std::isfinite(config.readout_us) || config.readout_us < 0) {
    return make_error("replay.exposure_us and replay.readout_us must be >= 0");
  }
  if (config.read_ahead < 1 || config.read_ahead > 1024) {
    return make_error("replay.read_ahead must be 1..1024, got " + std::to_string(config.read_ahead));
  }
  auto data = load_dataset(config.dataset);
  if (!data) return make_error("replay: " + data.error().message);

  std::unique_ptr<ReplayDriver> d(new ReplayDriver());
  d->config_ = config;
  d->dataset_ = std::move(data.value());
  d->rig_ = d->dataset_.rig();
  const auto& sets = d->dataset_.frame_sets;
  if (sets.empty()) return make_error("replay: " + config.dataset + ": dataset has no frame sets");

  const int64_t t_first = sets.front().t_ns;
  const int64_t t_start = t_first + static_cast<int64_t>(std::llround(config.start_s * 1e9));
  const auto it = std::lower_bound(sets.begin(), sets.end(), t_start,
                                   [](const FrameSet& s, int64_t t) { return s.t_ns < t; });
  if (it == sets.end()) {
    return make_error("replay.start_s " + std::to_string(config.start_s) + " s is past the end of " +
                      config.dataset + " (" + std::to_string((sets.back().t_ns - t_first) * 1e-9) +
                      " s long)");
  }
  d->first_set_ = static_cast<size_t>(it - sets.begin());

  // One frame period (median spacing of the sets) separates the last set of a pass from the first
  // of the next, so a loop looks like an uninterrupted stream.
  int64_t period = 0;
  std::vector<int64_t> gaps;
  for (size_t i = 1; i < sets.size(); ++i) gaps.push_back(sets[i].t_ns - sets[i - 1].t_ns);
  if (!gaps.empty()) {
    std::nth_element(gaps.begin(), gaps.begin() + static_cast<long>(gaps.size() / 2), gaps.end());
    period = gaps[gaps.size() / 2];
  }
  if (period <= 0) {
    const double rate = d->rig_.cameras.front().rate_hz;
    period = rate > 0 ? static_cast<int64_t>(1e9 / rate) : 33'333'333;
  }
  d->loop_span_ns_ = sets.back().t_ns - sets[d->first_set_].t_ns + period;

  const size_t ncam = d->rig_.cameras.size();
  try {
    for (int i = 0; i < config.read_ahead; ++i) {
      auto slot = std::make_unique<Slot>();
      slot->present.assign(ncam, 0);
      slot->t_dataset_ns.assign(ncam, 0);
      slot->error.resize(ncam);
      for (const CameraModel& cam : d->rig_.cameras) {
        slot->image.emplace_back(cam.height, cam.width, CV_8UC1, cv::Scalar(0));
      }
      for (auto& e : slot->error) e.reserve(512);
      d->slots_.push_back(std::move(slot));
    }
  } catch (const std::exception& e) {
    return make_error("replay: " + config.dataset + ": cannot allocate the read-ahead buffers: " +
                      e.what());
  }
  d->lateness_ = std::make_unique<std::atomic<int64_t>[]>(kLatenessSamples);
  return d;
}

ReplayDriver::~ReplayDriver() { stop(); }

std::string ReplayDriver::name() const { return "replay " + config_.dataset; }

Result<void> ReplayDriver::start(FrameSink& sink) {
  if (running_.load()) return make_error(name() + ": already started");
  stop_.store(false);
  finished_.store(false);
  produced_ = consumed_ = 0;
  lateness_count_.store(0);
  running_.store(true);
  try {
    decoder_ = std::thread([this] { decode_loop(); });
    emitter_ = std::thread([this, s = &sink] { emit_loop(s); });
  } catch (const std::system_error& e) {
    stop();
    return make_error(name() + ": cannot start threads: " + e.what());
  }
  return {};
}

void ReplayDriver::stop() {
  {
    // Setting the flag under the mutex: a thread between its predicate check and its wait
    // cannot miss the wake-up.
    const std::lock_guard lock(mutex_);
    stop_.store(true);
  }
  slot_filled_.notify_all();
  slot_freed_.notify_all();
  if (emitter_.joinable()) emitter_.join();
  if (decoder_.joinable()) decoder_.join();
  running_.store(false);
}

DriverCounters ReplayDriver::counters() const {
  DriverCounters c;
  c.frames = frames_.load(std::memory_order_relaxed);
  c.dropped = dropped_.load(std::memory_order_relaxed);
  c.errors = errors_.load(std::memory_order_relaxed);
  c.loops = loops_.load(std::memory_order_relaxed);
  c.late = late_.load(std::memory_order_relaxed);
  return c;
}

PacingStats ReplayDriver::pacing() const {
  PacingStats p;
  const uint64_t n = lateness_count_.load(std::memory_order_acquire);
  p.samples = n;
  const size_t m = static_cast<size_t>(std::min<uint64_t>(n, kLatenessSamples));
  if (m == 0) return p;
  std::vector<int64_t> v(m);
  for (size_t i = 0; i < m; ++i) v[i] = lateness_[i].load(std::memory_order_relaxed);
  std::sort(v.begin(), v.end());
  p.p50_ns = v[m / 2];
  p.p99_ns = v[std::min(m - 1, static_cast<size_t>(std::ceil(0.99 * static_cast<double>(m))) - 1)];
  p.max_ns = v.back();
  return p;
}

void ReplayDriver::record_lateness(int64_t late_ns) {
  const uint64_t i = lateness_count_.load(std::memory_order_relaxed);
  lateness_[i % kLatenessSamples].store(late_ns, std::memory_order_relaxed);
  lateness_count_.store(i + 1, std::memory_order_release);  // one writer: the emission thread
}

void ReplayDriver::decode_set(Slot& slot, size_t set_index, uint64_t loop) {
  const FrameSet& set = dataset_.frame_sets[set_index];
  for (size_t c = 0; c < rig_.cameras.size(); ++c) {
    slot.error[c].clear();
    const int idx = set.image[c];
    slot.present[c] = idx >= 0;
    if (idx < 0) continue;  // the dataset dropped this camera's frame: so does the replay
    const CameraModel& cam = rig_.cameras[c];
    const ImageRecord& rec = dataset_.cams[c].images[static_cast<size_t>(idx)];
    slot.t_dataset_ns[c] = rec.t_ns + static_cast<int64_t>(loop) * loop_span_ns_;
    const std::string what = cam.name + " frame " + std::to_string(rec.t_ns) + ": ";
    // OpenCV returns a silently partial image for a truncated PNG, so check its structure first.
    if (auto r = check_png_file(rec.path, cam.width, cam.height); !r) {
      slot.error[c] = what + r.error().message;
      continue;
    }
    if (auto r = read_file_into(rec.path, file_bytes_); !r) {
      slot.error[c] = what + r.error().message;
      continue;
    }
    // Decoding into a header of the slot's buffer reuses it (same size and type); if OpenCV had
    // to reallocate, the image did not match the camera and the slot keeps its own buffer.
    cv::Mat decoded = slot.image[c];
    try {
      cv::imdecode(file_bytes_, cv::IMREAD_GRAYSCALE, &decoded);
    } catch (const cv::Exception& e) {
      slot.error[c] = what + rec.path.string() + ": cannot decode image: " + e.what();
      continue;
    }
    if (decoded.empty()) {
      slot.error[c] = what + rec.path.string() + ": cannot decode image (corrupt PNG data)";
    } else if (decoded.data != slot.image[c].data) {
      slot.error[c] = what + rec.path.string() + ": decoded image is " +
                      std::to_string(decoded.cols) + "x" + std::to_string(decoded.rows) +
                      " 8-bit gray, expected " + std::to_string(cam.width) + "x" +
                      std::to_string(cam.height);
    }
  }
}

void ReplayDriver::decode_loop() {
  const size_t nsets = dataset_.frame_sets.size();
  const size_t nslots = slots_.size();
  size_t k = first_set_;
  uint64_t loop = 0;
  for (;;) {
    if (k == nsets) {
      if (!config_.loop) return;  // the emission thread knows the end too
      k = first_set_;
      ++loop;
    }
    Slot* slot = nullptr;
    {
      std::unique_lock lock(mutex_);
      slot_freed_.wait(lock, [&] { return stop_.load() || produced_ - consumed_ < nslots; });
      if (stop_.load()) return;
      slot = slots_[produced_ % nslots].get();
    }
    // The emission thread never touches this slot until produced_ passes it.
    decode_set(*slot, k, loop);
    {
      const std::lock_guard lock(mutex_);
      ++produced_;
    }
    slot_filled_.notify_one();
    ++k;
  }
}

bool ReplayDriver::sleep_until(int64_t deadline_ns) const {
  // Absolute deadlines (TIMER_ABSTIME) do not accumulate drift; the sleep is cut into chunks so
  // that stop() is seen within kSleepChunkNs even at low speeds or across long dataset gaps.
  for (;;) {
    if (stop_.load(std::memory_order_relaxed)) return false;
    const int64_t now = now_ns(CLOCK_MONOTONIC);
    if (now >= deadline_ns) return true;
    const timespec ts = to_timespec(std::min(deadline_ns, now + kSleepChunkNs));
    clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr);  // EINTR: loop re-checks
  }
}

void ReplayDriver::emit_loop(FrameSink* sink) {
  const auto& sets = dataset_.frame_sets;
  const size_t nsets = sets.size();
  const size_t ncam = rig_.cameras.size();
  const size_t nslots = slots_.size();
  const bool realtime = config_.speed > 0;
  const int64_t exposure_ns = static_cast<int64_t>(std::llround(config_.exposure_us * 1e3));
  const int64_t readout_ns = static_cast<int64_t>(std::llround(config_.readout_us * 1e3));
  const int64_t t_first = sets[first_set_].t_ns;
  {
    // Fill the read-ahead ring before the clock starts, so the first sets are not late merely
    // because decoding began with them (a camera, too, streams only once it is set up).
    const uint64_t prime = config_.loop ? nslots : std::min<uint64_t>(nslots, nsets - first_set_);
    std::unique_lock lock(mutex_);
    slot_filled_.wait(lock, [&] { return stop_.load() || produced_ >= prime; });
    if (stop_.load()) return;
  }
  const int64_t t0 = now_ns(CLOCK_MONOTONIC) + kStartLeadNs;
  std::vector<uint64_t> sequence(ncam, 0);
  size_t k = first_set_;
  uint64_t loop = 0;

  while (!stop_.load(std::memory_order_relaxed)) {
    if (k == nsets) {
      if (!config_.loop) {
        finished_.store(true, std::memory_order_release);
        sink->end_of_stream();
        return;
      }
      k = first_set_;
      ++loop;
      loops_.fetch_add(1, std::memory_order_relaxed);
    }
    int64_t deadline = 0;
    if (realtime) {
      const int64_t t_set = sets[k].t_ns + static_cast<int64_t>(loop) * loop_span_ns_;
      deadline = t0 + static_cast<int64_t>(std::llround(static_cast<double>(t_set - t_first) /
                                                        config_.speed));
      if (!sleep_until(deadline)) return;
    }
    Slot* slot = nullptr;
    {
      // Waiting here past the deadline means decoding fell behind: the set goes out late.
      std::unique_lock lock(mutex_);
      slot_filled_.wait(lock, [&] { return stop_.load() || produced_ > consumed_; });
      if (stop_.load()) return;
      slot = slots_[consumed_ % nslots].get();
    }
    // All cameras of a set are stamped with one instant, as hardware-triggered cameras are:
    // complete at emission, exposure ended readout_ns before it.
    const int64_t t_mono = now_ns(CLOCK_MONOTONIC);
    const int64_t t_real = now_ns(CLOCK_REALTIME);
    bool late = false;
    if (realtime) {
      record_lateness(t_mono - deadline);
      late = t_mono - deadline > kLateToleranceNs;
    }
    const uint64_t trigger = static_cast<uint64_t>(k) + loop * static_cast<uint64_t>(nsets);
    for (size_t c = 0; c < ncam; ++c) {
      const uint64_t seq = sequence[c]++;  // advances on gaps too: the sink sees the lost frame
      if (!slot->present[c]) continue;
      CameraFrame* f = sink->acquire(static_cast<int>(c));
      if (f == nullptr && !realtime) {
        // Speed 0 promises every frame: wait for the pipeline instead of dropping.
        while (f == nullptr && !stop_.load(std::memory_order_relaxed)) {
          sleep_for_ns(kAcquireRetryNs);
          f = sink->acquire(static_cast<int>(c));
        }
      }
      if (f == nullptr) {
        if (stop_.load()) return;
        dropped_.fetch_add(1, std::memory_order_relaxed);  // a live camera drops too
        continue;
      }
      f->camera = static_cast<int>(c);
      f->sequence = seq;
      f->trigger = trigger;
      f->exposure_ns = exposure_ns;
      f->t_exposure_start_ns = t_mono - readout_ns - exposure_ns;
      f->t_dataset_ns = slot->t_dataset_ns[c];
      f->t_arrival_monotonic_ns = t_mono;
      f->t_arrival_realtime_ns = t_real;
      if (!slot->error[c].empty()) {
        f->error = slot->error[c];
      } else if (f->image.cols != slot->image[c].cols || f->image.rows != slot->image[c].rows ||
                 f->image.type() != CV_8UC1) {
        // copyTo would reallocate the sink's buffer: refuse instead (a sink configuration bug).
        f->error = rig_.cameras[c].name + " frame " + std::to_string(slot->t_dataset_ns[c]) +
                   ": sink buffer is " + std::to_string(f->image.cols) + "x" +
                   std::to_string(f->image.rows) + ", camera is " +
                   std::to_string(slot->image[c].cols) + "x" + std::to_string(slot->image[c].rows) +
                   " 8-bit gray";
      } else {
        slot->image[c].copyTo(f->image);
        f->error.clear();
      }
      if (!f->error.empty()) errors_.fetch_add(1, std::memory_order_relaxed);
      if (late) late_.fetch_add(1, std::memory_order_relaxed);
      frames_.fetch_add(1, std::memory_order_relaxed);
      sink->deliver(f);
    }
    {
      const std::lock_guard lock(mutex_);
      ++consumed_;
    }
    slot_freed_.notify_one();
    ++k;
  }
}

}  // namespace headtrack
