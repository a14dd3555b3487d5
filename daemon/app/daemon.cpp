// Daemon: composition, main loop, reload, control commands. See daemon.hpp.
#include "daemon/app/daemon.hpp"

#include <poll.h>
#include <signal.h>
#include <sys/signalfd.h>
#include <unistd.h>

#include <array>
#include <cmath>
#include <ctime>
#include <set>
#include <thread>

#include "daemon/app/output_factory.hpp"
#include "io/pose_log/pose_log_output.hpp"

namespace headtrack {
namespace {

using Clock = std::chrono::steady_clock;
using json = nlohmann::json;

// Forwards what the pipeline sees to the Recorder (copies; never blocks).
class RecorderSink final : public RecordingSink {
 public:
  // Shares the recorder: a frame-set call in flight on the detect thread keeps it alive.
  explicit RecorderSink(std::shared_ptr<Recorder> recorder) : recorder_(std::move(recorder)) {}
  void frame_set(int64_t /*frame_set*/, const CameraFrame* const* frames, size_t cameras) override {
    std::array<RecorderImage, 16> images;
    size_t n = 0;
    int64_t t_ns = -1;
    for (size_t c = 0; c < cameras && c < images.size(); ++c)
      if (frames[c] && (t_ns < 0 || frames[c]->t_dataset_ns < t_ns)) t_ns = frames[c]->t_dataset_ns;
    for (size_t c = 0; c < cameras && n < images.size(); ++c) {
      if (!frames[c]) continue;
      // One timestamp for the whole set, so the recording groups back into the same sets.
      images[n++] = RecorderImage{static_cast<int>(c), t_ns, frames[c]->image};
    }
    if (n) recorder_->add_frame_set(std::span<const RecorderImage>(images.data(), n));
  }
  void pose(const PublishedPose& p) override {
    if (p.frame_set < 0) return;  // a lost heartbeat: no frame set to go with it
    recorder_->add_pose(to_pose_record(p));  // the pose log's row, timestamps as the images'
  }
  void event(const TrackerEvent& e) override {
    recorder_->add_event(e.t_realtime_ns, to_string(e.type), double(e.value), e.text);
  }

 private:
  std::shared_ptr<Recorder> recorder_;
};

json histogram_json(const TimingHistogram& h) {
  return {{"count", h.count()}, {"p50_ms", h.quantile_ms(0.5)}, {"p99_ms", h.quantile_ms(0.99)},
          {"mean_ms", h.mean_ms()}, {"max_ms", h.max_ms()}};
}

std::string utc_stamp() {
  const std::time_t t = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y%m%d-%H%M%S", &tm);
  return buf;
}

bool starts_with_any(const std::string& key, std::initializer_list<const char*> prefixes) {
  for (const char* p : prefixes)
    if (key.rfind(p, 0) == 0) return true;
  return false;
}

}  // namespace

Daemon::Daemon(DaemonOptions options, LoadedConfig config, std::shared_ptr<spdlog::logger> log)
    : options_(std::move(options)), loaded_(std::move(config)), config_(*loaded_.config),
      log_(std::move(log)) {}

Daemon::~Daemon() { shutdown(); }

void Daemon::note_error(const std::string& message) {
  log_->error("{}", message);
  std::lock_guard lock(error_mutex_);
  last_error_ = message;
}

Result<void> Daemon::start() {
  auto driver = make_driver(config_.camera);
  if (!driver) return make_error("camera: " + driver.error().message);
  driver_ = std::move(*driver);
  log_->info("camera driver {}: {} camera(s)", driver_->name(), driver_->rig().cameras.size());

  tracker_ = std::make_unique<Tracker>(driver_->rig(), config_.engine);
  if (config_.engine.masks.facial) {
    if (config_.engine.masks.face_landmarks.empty())
      return make_error("configuration: masks.facial needs masks.face_landmarks (a CSV of facial landmarks)");
    auto pts = load_named_points_csv(config_.engine.masks.face_landmarks);
    if (!pts) return make_error("configuration: masks.face_landmarks: " + pts.error().message);
    std::vector<FaceLandmark> face;
    for (const auto& p : *pts) face.push_back({p.name, p.p_head});
    tracker_->set_face_landmarks(std::move(face));
  }
  if (!config_.daemon.database.empty()) {
    if (auto r = tracker_->load_database(config_.daemon.database); !r)
      return make_error("daemon.database: " + r.error().message);
    log_->info("landmark database {}: {} landmarks", config_.daemon.database,
               tracker_->database_size());
  }

  auto outputs = make_outputs(config_.outputs, config_.daemon.state_dir, this);
  if (!outputs) return outputs.error();
  for (const auto& o : (*outputs)->outputs) log_->info("output {} ready", o->name());

  pipeline_ = std::make_unique<TrackingPipeline>(*tracker_, config_.pipeline, config_.realtime);
  pipeline_->set_outputs(*outputs);

  daemon::ControlServerOptions co;
  co.socket_path = config_.daemon.control_socket;
  std::error_code ec;
  std::filesystem::create_directories(co.socket_path.parent_path(), ec);  // by hand: no systemd
  auto control = daemon::ControlServer::start(co, *this);
  if (!control) return make_error("control socket: " + control.error().message);
  control_ = std::move(*control);
  log_->info("control socket {}", co.socket_path.string());

  if (auto r = pipeline_->start(*driver_); !r) return make_error("pipeline: " + r.error().message);
  for (const auto& w : pipeline_->warnings()) log_->warn("{}", w);
  pipeline_->post_event(EventType::daemon_started, 0, driver_->name());

  watchdog_ = std::make_unique<daemon::WatchdogKeeper>(notifier_);
  if (auto r = watchdog_->start(); !r) log_->warn("watchdog: {}", r.error().message);
  camera_errors_seen_.assign(driver_->rig().cameras.size(), 0);
  return {};
}

void Daemon::shutdown() {
  if (stopping_.exchange(true)) return;
  (void)notifier_.stopping();
  if (pipeline_) pipeline_->post_event(EventType::daemon_stopping, 0, {});
  {
    std::lock_guard lock(recording_mutex_);
    if (pipeline_) pipeline_->set_recording_sink(nullptr);
    if (recorder_) (void)recorder_->stop("daemon stopping");
  }
  if (control_) control_->stop();
  if (pipeline_) pipeline_->stop();  // stops the driver first, drains, joins
  watchdog_.reset();
  if (pipeline_) {
    const auto& c = pipeline_->counters();
    const auto& t = pipeline_->timings();
    const double run_s = std::chrono::duration<double>(Clock::now() - started_).count();
    log_->info("stopped after {:.1f} s: {} frame sets in, {} poses out ({} ok, {} suspect, {} lost, {} heartbeats), "
               "{} skipped behind, {} dropped without a slot, {} abandoned at stop",
               run_s, c.sets_in.load(), c.poses_out.load(), c.ok.load(), c.suspect.load(),
               c.lost.load(), c.heartbeats.load(), c.dropped_behind.load(), c.dropped_no_slot.load(), c.abandoned_at_stop.load());
    log_->info("tracked-frame rate {:.2f}/s; latency mid-exposure -> published p50 {:.1f} ms, p99 {:.1f} ms, max {:.1f} ms; "
               "stage p50 [ms] detect {:.1f}, match {:.1f}, pose {:.1f}, publish {:.3f}, map {:.1f}",
               double(t.latency.count()) / std::max(1e-9, run_s), t.latency.quantile_ms(0.5),
               t.latency.quantile_ms(0.99), t.latency.max_ms(), t.detect.quantile_ms(0.5),
               t.match.quantile_ms(0.5), t.pose.quantile_ms(0.5), t.publish.quantile_ms(0.5),
               t.map.quantile_ms(0.5));
  }
}

int Daemon::run() {
  sigset_t mask;
  sigemptyset(&mask);
  sigaddset(&mask, SIGTERM);
  sigaddset(&mask, SIGINT);
  sigaddset(&mask, SIGHUP);
  const int sfd = signalfd(-1, &mask, SFD_CLOEXEC | SFD_NONBLOCK);
  if (sfd < 0) {
    note_error("signalfd failed");
    return 1;
  }
  if (auto r = start(); !r) {
    note_error(r.error().message);
    (void)notifier_.status("failed: " + r.error().message);
    close(sfd);
    shutdown();
    // Configuration that only start-up could judge (files it names) is a config error too.
    return r.error().message.rfind("configuration: ", 0) == 0 ? kExitConfig : kExitUnavailable;
  }
  (void)notifier_.status("starting: waiting for the cameras");
  int exit_code = 0;
  for (;;) {
    pollfd p{sfd, POLLIN, 0};
    const int n = poll(&p, 1, 100);
    if (n > 0 && (p.revents & POLLIN)) {
      signalfd_siginfo si{};
      bool stop = false;
      while (read(sfd, &si, sizeof si) == static_cast<ssize_t>(sizeof si)) {
        if (si.ssi_signo == SIGHUP) {
          reload();
        } else {
          log_->info("{} received: stopping", si.ssi_signo == SIGTERM ? "SIGTERM" : "SIGINT");
          stop = true;
        }
      }
      if (stop) break;
    }
    tick();
    if (pipeline_->finished() && config_.daemon.exit_at_end_of_stream) {
      log_->info("end of the replay: stopping");
      break;
    }
  }
  close(sfd);
  shutdown();
  return exit_code;
}

void Daemon::tick() {
  const auto now = Clock::now();
  const auto& c = pipeline_->counters();
  const uint64_t poses = c.poses_out, heartbeats = c.heartbeats, sets = c.sets_in;
  // Camera frames the driver produced (delivered or dropped): the cameras are alive.
  const auto dc = driver_->counters();
  const uint64_t frames = dc.frames + dc.dropped;
  const uint64_t tracked = c.ok + c.suspect;
  {
    std::lock_guard lock(window_mutex_);
    window_.push_back({now, poses, tracked, poses - heartbeats});
    while (window_.size() > 2 && now - window_.front().t > std::chrono::seconds(5)) window_.pop_front();
  }
  if (!ready_ && sets > 0) {
    // READY=1 only once frames stream through and the outputs are bound (they were at start).
    (void)notifier_.ready();
    ready_ = true;
    log_->info("ready: cameras streaming, outputs bound");
  }
  // Watchdog: progress means a frame set became a pose; with no frames at all, the publish
  // thread's lost heartbeats show the loop is alive. Frames arriving while nothing but
  // heartbeats leave is a stalled pipeline: no ping, systemd restarts us.
  const bool real_poses = poses - heartbeats > last_watchdog_poses_ - last_watchdog_heartbeats_;
  const bool frames_arriving = frames > last_watchdog_frames_;
  const bool alive_idle = !frames_arriving && heartbeats > last_watchdog_heartbeats_;
  if (ready_ && (real_poses || alive_idle)) watchdog_->progress();
  if (real_poses || alive_idle) {
    last_watchdog_poses_ = poses;
    last_watchdog_heartbeats_ = heartbeats;
  }
  last_watchdog_frames_ = frames;

  // Camera problems reported since the last tick.
  const auto health = pipeline_->camera_health();
  for (size_t i = 0; i < health.size() && i < camera_errors_seen_.size(); ++i) {
    if (health[i].errors > camera_errors_seen_[i]) {
      log_->warn("camera {}: {} unusable frame(s): {}", driver_->rig().cameras[i].name,
                 health[i].errors - camera_errors_seen_[i], health[i].last_error);
      std::lock_guard lock(error_mutex_);
      last_error_ = health[i].last_error;
    }
    camera_errors_seen_[i] = health[i].errors;
  }
  {
    std::lock_guard lock(recording_mutex_);
    if (recorder_ && recording_sink_ && !recorder_->status().active) {
      const auto st = recorder_->status();
      log_->warn("recording {} {}", st.dir.string(), st.stop_reason);
      pipeline_->set_recording_sink(nullptr);
      recording_sink_.reset();
      pipeline_->post_event(EventType::recording_stopped, 0, st.stop_reason);
    }
  }
  if (now - last_status_ >= std::chrono::duration<double>(config_.daemon.status_interval_s)) {
    (void)notifier_.status(status_line());
    last_status_ = now;
  }
  if (config_.daemon.log_status_every_s > 0 &&
      now - last_log_status_ >= std::chrono::duration<double>(config_.daemon.log_status_every_s)) {
    if (ready_) log_->info("{}", status_line());
    last_log_status_ = now;
  }
}

void Daemon::reload() {
  reloading_ = true;
  (void)notifier_.reloading();
  log_->info("SIGHUP: reloading {}", options_.config_file.empty() ? "(no file: defaults)"
                                                                   : options_.config_file.string());
  auto fresh = load_config(options_.config_file, options_.overrides);
  if (!fresh) {
    note_error("reload rejected, the running configuration is kept: " + fresh.error().message);
  } else {
    const auto before = loaded_.schema->values();
    const auto after = fresh->schema->values();
    std::vector<std::string> changed, rejected;
    bool outputs_changed = false, masks_changed = false;
    for (size_t i = 0; i < before.size() && i < after.size(); ++i) {
      if (before[i].second == after[i].second) continue;
      const std::string& key = before[i].first;
      changed.push_back(key);
      if (starts_with_any(key, {"udp.", "shm.", "igtl.", "rtmoco.", "pose_log.", "outputs."}))
        outputs_changed = true;
      else if (key == "masks.strip_px" || key == "masks.image_dir")
        masks_changed = true;
      else if (key == "logging.level" || key == "daemon.status_interval_s" ||
               key == "daemon.log_status_every_s")
        ;
      else
        rejected.push_back(key);
    }
    for (const auto& k : rejected)
      log_->warn("reload: {} changed but cannot change while running (restart the service); kept the running value", k);
    if (outputs_changed) {
      // Release the old outputs first: they hold ports and the shared-memory name.
      auto old = pipeline_->outputs();
      pipeline_->set_outputs(nullptr);
      // The publish thread may still hold the old set for the pose in hand (microseconds).
      for (int i = 0; i < 200 && old && old.use_count() > 1; ++i)
        std::this_thread::sleep_for(std::chrono::milliseconds(5));
      old.reset();
      auto outputs = make_outputs(fresh->config->outputs, config_.daemon.state_dir, this);
      if (!outputs) {
        note_error("reload: outputs: " + outputs.error().message + "; restoring the previous outputs");
        auto back = make_outputs(config_.outputs, config_.daemon.state_dir, this);
        if (back) pipeline_->set_outputs(*back);
        else note_error("reload: previous outputs could not be restored: " + back.error().message);
      } else {
        pipeline_->set_outputs(*outputs);
        config_.outputs = fresh->config->outputs;
        log_->info("reload: outputs rebuilt ({} output(s))", (*outputs)->outputs.size());
      }
    }
    if (masks_changed) {
      tracker_->update_static_masks(fresh->config->engine.masks.strip_px,
                                    fresh->config->engine.masks.image_dir);
      log_->info("reload: masks updated");
    }
    config_.daemon.log_level = fresh->config->daemon.log_level;
    config_.daemon.status_interval_s = fresh->config->daemon.status_interval_s;
    config_.daemon.log_status_every_s = fresh->config->daemon.log_status_every_s;
    log_->set_level(spdlog::level::from_str(config_.daemon.log_level));
    // Keep the schema's view in step with what runs: changes applied live, others not.
    for (const auto& key : changed) {
      if (std::find(rejected.begin(), rejected.end(), key) != rejected.end()) continue;
      for (const auto& [k, v] : after)
        if (k == key) (void)loaded_.schema->apply_override(k + "=" + v);
    }
    log_->info("reload done: {} key(s) changed, {} applied", changed.size(), changed.size() - rejected.size());
  }
  (void)notifier_.ready();
  reloading_ = false;
}

Daemon::Rates Daemon::recent_rates() const {
  Rates r;
  std::lock_guard lock(window_mutex_);
  if (window_.size() < 2) return r;
  const auto& a = window_.front();
  const auto& b = window_.back();
  const double dt = std::chrono::duration<double>(b.t - a.t).count();
  if (dt > 0) r.poses_per_s = double(b.real_poses - a.real_poses) / dt;
  const double n = double(b.poses - a.poses);
  if (n > 0) r.tracked_percent = 100.0 * double(b.tracked - a.tracked) / n;
  return r;
}

std::string Daemon::state_name() const {
  if (stopping_) return "stopping";
  if (reloading_) return "reloading";
  if (!ready_) return "starting";
  const auto p = pipeline_->last_pose();
  return p.status == PoseStatus::lost ? "lost" : "tracking";
}

std::string Daemon::status_line() const {
  const auto [fps, tracked_pct] = recent_rates();
  const auto& lat = pipeline_->timings().latency;
  std::string err;
  {
    std::lock_guard lock(error_mutex_);
    err = last_error_.empty() ? "none" : last_error_;
  }
  char buf[512];
  std::snprintf(buf, sizeof buf,
                "%s: %.1f poses/s, tracked %.1f %%, latency p50 %.1f ms p99 %.1f ms, database %zu, last error: %s",
                state_name().c_str(), fps, tracked_pct, lat.quantile_ms(0.5), lat.quantile_ms(0.99),
                tracker_ ? tracker_->database_size() : size_t(0), err.c_str());
  return buf;
}

// ---- control --------------------------------------------------------------------------------

json Daemon::status() {
  json j;
  j["state"] = state_name();
  j["uptime_s"] = std::chrono::duration<double>(Clock::now() - started_).count();
  const auto [fps, tracked_pct] = recent_rates();
  j["fps"] = fps;
  j["tracked_percent"] = tracked_pct;
  const auto& t = pipeline_->timings();
  j["latency_ms"] = {{"p50", t.latency.quantile_ms(0.5)}, {"p99", t.latency.quantile_ms(0.99)}};
  const auto& c = pipeline_->counters();
  j["frames_in"] = c.sets_in.load();
  j["poses_out"] = c.poses_out.load();
  const auto dc = driver_->counters();
  j["dropped"] = {{"capture", dc.dropped}, {"acquire", c.dropped_no_slot.load()},
                  {"detect", c.dropped_behind.load()}, {"map", c.map_skipped.load()}};
  json cams = json::array();
  const auto health = pipeline_->camera_health();
  const double uptime = std::max(1e-3, j["uptime_s"].get<double>());
  for (size_t i = 0; i < health.size(); ++i)
    cams.push_back({{"name", driver_->rig().cameras[i].name},
                    {"fps", double(health[i].frames) / uptime},
                    {"errors", health[i].errors},
                    {"state", health[i].failed ? "failed" : "ok"}});
  j["cameras"] = cams;
  j["reference_id"] = tracker_->reference_id();
  j["database_size"] = tracker_->database_size();
  {
    std::lock_guard lock(recording_mutex_);
    if (recorder_) {
      const auto st = recorder_->status();
      j["recording"] = {{"active", st.active}, {"dir", st.dir.string()},
                        {"frames", st.frame_sets_written}, {"dropped", st.frame_sets_dropped},
                        {"bytes", st.bytes_written}, {"stop_reason", st.stop_reason}};
    } else {
      j["recording"] = {{"active", false}};
    }
  }
  {
    std::lock_guard lock(error_mutex_);
    j["last_error"] = last_error_.empty() ? json(nullptr) : json(last_error_);
  }
  const auto p = pipeline_->last_pose();
  j["last_pose"] = {{"sequence", p.sequence}, {"frame_set", p.frame_set},
                    {"status", to_string(p.status)}, {"flags", describe_flags(p.flags)},
                    {"q", {p.q.w(), p.q.x(), p.q.y(), p.q.z()}},
                    {"t_mm", {p.t_mm.x(), p.t_mm.y(), p.t_mm.z()}}};
  return j;
}

json Daemon::stats() {
  json j;
  const auto& c = pipeline_->counters();
  j["pipeline"] = {{"frames_in", c.frames_in.load()}, {"frame_errors", c.frame_errors.load()},
                   {"frames_late", c.frames_late.load()}, {"sets_in", c.sets_in.load()},
                   {"sets_incomplete", c.sets_incomplete.load()},
                   {"dropped_no_slot", c.dropped_no_slot.load()},
                   {"dropped_behind", c.dropped_behind.load()},
                   {"map_updates", c.map_updates.load()}, {"map_skipped", c.map_skipped.load()},
                   {"poses_out", c.poses_out.load()}, {"ok", c.ok.load()},
                   {"suspect", c.suspect.load()}, {"lost", c.lost.load()},
                   {"heartbeats", c.heartbeats.load()}, {"events_out", c.events_out.load()},
                   {"events_dropped", c.events_dropped.load()}};
  const auto& t = pipeline_->timings();
  j["timing"] = {{"detect", histogram_json(t.detect)}, {"match", histogram_json(t.match)},
                 {"pose", histogram_json(t.pose)}, {"publish", histogram_json(t.publish)},
                 {"map", histogram_json(t.map)}, {"latency", histogram_json(t.latency)},
                 {"exposure_to_detect", histogram_json(t.exposure_to_detect_start)}};
  const auto pc = pipeline_->pool_counters();
  j["frame_pool"] = {{"in_use", pc.in_use}, {"high_water", pc.high_water},
                     {"exhausted", pc.exhausted}};
  const auto dc = driver_->counters();
  j["driver"] = {{"name", driver_->name()}, {"frames", dc.frames}, {"dropped", dc.dropped},
                 {"errors", dc.errors}, {"loops", dc.loops}};
  json outs = json::object();
  if (auto set = pipeline_->outputs())
    for (const auto& o : set->outputs) {
      const auto oc = o->counters();
      outs[o->name()] = {{"sent", oc.sent}, {"dropped", oc.dropped}, {"errors", oc.errors},
                         {"bad_input", oc.bad_input}, {"clients", oc.clients},
                         {"last_error", oc.last_error}};
    }
  j["outputs"] = outs;
  if (control_) {
    const auto cs = control_->stats();
    j["control"] = {{"accepted", cs.accepted}, {"requests", cs.requests},
                    {"request_errors", cs.request_errors}, {"timed_out", cs.timed_out},
                    {"dropped_slow", cs.dropped_slow}, {"connected", cs.connected}};
  }
  return j;
}

Result<json> Daemon::reset_reference() {
  request_reference_reset("reset-reference from headtrackctl");
  return json{{"reference_reset", true}, {"note", "the next tracked frame defines the new reference"}};
}

void Daemon::request_reference_reset(const std::string& reason) {
  log_->info("reference reset: {}", reason);
  pipeline_->request_reference_reset(reason);
}

Result<json> Daemon::db_save(const std::filesystem::path& file) {
  if (auto r = tracker_->save_database(file); !r) return r.error();
  log_->info("landmark database saved to {}", file.string());
  return json{{"file", file.string()}, {"landmarks", tracker_->database_size()}};
}

Result<json> Daemon::db_load(const std::filesystem::path& file) {
  if (auto r = tracker_->load_database(file); !r) return r.error();
  log_->info("landmark database loaded from {}", file.string());
  pipeline_->post_event(EventType::reference_reset, tracker_->reference_id(), "database loaded: " + file.string());
  return json{{"file", file.string()}, {"landmarks", tracker_->database_size()},
              {"reference_id", tracker_->reference_id()}};
}

Result<json> Daemon::record_start(const std::optional<std::filesystem::path>& dir) {
  std::lock_guard lock(recording_mutex_);
  if (recorder_ && recorder_->status().active)
    return make_error("already recording into " + recorder_->status().dir.string());
  const std::filesystem::path target =
      dir ? *dir : std::filesystem::path(config_.daemon.state_dir) / "recordings" / ("rec-" + utc_stamp());
  pipeline_->set_recording_sink(nullptr);
  recording_sink_.reset();
  auto rec = std::make_shared<Recorder>(config_.recording);
  if (auto r = rec->start(target, driver_->rig()); !r) return r.error();
  recorder_ = std::move(rec);
  recording_sink_ = std::make_shared<RecorderSink>(recorder_);
  pipeline_->set_recording_sink(recording_sink_);
  pipeline_->post_event(EventType::recording_started, 0, target.string());
  log_->info("recording into {}", target.string());
  return json{{"dir", target.string()}};
}

Result<json> Daemon::record_stop() {
  std::lock_guard lock(recording_mutex_);
  if (!recorder_) return make_error("not recording");
  pipeline_->set_recording_sink(nullptr);
  recording_sink_.reset();
  const bool was_active = recorder_->status().active;
  auto r = recorder_->stop("stopped by headtrackctl");
  const auto st = recorder_->status();
  if (was_active) pipeline_->post_event(EventType::recording_stopped, 0, st.stop_reason);
  log_->info("recording {} stopped: {} frame sets, {} dropped, {} bytes", st.dir.string(),
             st.frame_sets_written, st.frame_sets_dropped, st.bytes_written);
  if (!r) return r.error();
  return json{{"dir", st.dir.string()}, {"frames", st.frame_sets_written},
              {"dropped", st.frame_sets_dropped}, {"bytes", st.bytes_written}};
}

}  // namespace headtrack
