// Simulation set-up, per-frame rendering (exposure blur, non-rigid events, drops) and the
// threaded dataset writer loop with sim.yaml and progress reporting.
#include "tools/sim/simulator.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <fstream>
#include <iomanip>
#include <mutex>
#include <ostream>
#include <sstream>
#include <thread>
#include <unistd.h>
#include <yaml-cpp/yaml.h>

#include "io/dataset.hpp"
#include "pipeline/core/rigid.hpp"
#include "tools/eval/brain_cloud.hpp"
#include "tools/sim/rng.hpp"

namespace headtrack::sim {
namespace {

constexpr double kDeg = M_PI / 180.0;

double smooth01(double x) {
  x = std::clamp(x, 0.0, 1.0);
  return x * x * (3 - 2 * x);
}

// Event envelope over [f0, f1] (frame units): eases in over the first quarter, holds, eases out
// over the last quarter; 0 outside.
double envelope(double frame, int f0, int f1) {
  if (frame < f0 || frame > f1) return 0;
  const double len = std::max(1.0, static_cast<double>(f1 - f0));
  const double u = (frame - f0) / len;
  return smooth01(u / 0.25) * smooth01((1 - u) / 0.25);
}

bool parse_range(const std::string& s, int& f0, int& f1) {
  const auto dash = s.find('-');
  if (dash == std::string::npos) return false;
  try {
    size_t p0 = 0, p1 = 0;
    f0 = std::stoi(s.substr(0, dash), &p0);
    f1 = std::stoi(s.substr(dash + 1), &p1);
    return p0 == dash && p1 == s.size() - dash - 1 && f0 >= 0 && f1 >= f0;
  } catch (const std::exception&) {
    return false;
  }
}

// Rotation by s * rotvec about the centre c, then translation by s * translation.
Eigen::Isometry3d offset_about(const Eigen::Vector3d& c, const Eigen::Vector3d& rotvec,
                               const Eigen::Vector3d& translation, double s) {
  Eigen::Isometry3d E = Eigen::Isometry3d::Identity();
  const double a = rotvec.norm() * s;
  if (a > 0) E.linear() = Eigen::AngleAxisd(a, rotvec.normalized()).toRotationMatrix();
  E.translation() = c - E.linear() * c + s * translation;
  return E;
}

Eigen::Isometry3d apply_offset(const Eigen::Isometry3d& T, const Eigen::Vector3d& rotvec,
                               const Eigen::Vector3d& translation, double s) {
  return offset_about(T.translation(), rotvec, translation, s) * T;
}

void emit_vec(YAML::Emitter& y, const Eigen::Vector3d& v) {
  y << YAML::Flow << YAML::BeginSeq << v.x() << v.y() << v.z() << YAML::EndSeq;
}

void emit_matrix(YAML::Emitter& y, const Eigen::Matrix4d& m) {
  y << YAML::Flow << YAML::BeginSeq;
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) y << m(r, c);
  y << YAML::EndSeq;
}

}  // namespace

Result<SimEvent> parse_event(const std::string& spec) {
  SimEvent e;
  e.spec = spec;
  std::vector<std::string> parts;
  std::stringstream ss(spec);
  for (std::string p; std::getline(ss, p, ':');) parts.push_back(p);
  const std::string usage =
      "--event '" + spec +
      "': expected eyebrow:F0-F1, smile:F0-F1, talk:F0-F1, leave-pair:P:F0-F1 or drop:C:F0-F1";
  if (parts.empty()) return make_error(usage);
  e.kind = parts[0];
  if (e.kind == "eyebrow" || e.kind == "smile" || e.kind == "talk") {
    if (parts.size() != 2 || !parse_range(parts[1], e.f0, e.f1)) return make_error(usage);
    return e;
  }
  if (e.kind == "leave-pair" || e.kind == "drop") {
    if (parts.size() != 3 || !parse_range(parts[2], e.f0, e.f1)) return make_error(usage);
    try {
      size_t pos = 0;
      e.index = std::stoi(parts[1], &pos);
      if (pos != parts[1].size() || e.index < 0) return make_error(usage);
    } catch (const std::exception&) {
      return make_error(usage);
    }
    return e;
  }
  return make_error(usage);
}

Result<std::unique_ptr<Simulator>> Simulator::create(const SimConfig& c) {
  std::unique_ptr<Simulator> sim(new Simulator());
  sim->config_ = c;
  if (c.frames < 1) return make_error("--frames must be >= 1");
  if (!(c.drop_rate >= 0 && c.drop_rate <= 1)) return make_error("--drop-rate must be in [0, 1]");
  if (c.supersample < 0 || c.supersample > 4) return make_error("--supersample must be 0..4");
  if (c.blur_subframes < 0 || c.max_subframes < 1 || c.max_subframes > 64)
    return make_error("--blur-subframes must be >= 0 and --max-subframes 1..64");
  if (!(c.vignetting >= 0 && c.vignetting < 1)) return make_error("--vignetting must be in [0, 1)");

  auto rig = make_rig(c.rig, c.hires);
  if (!rig) return rig.error();
  sim->rig_ = std::move(*rig);
  if (c.head_pose) {
    const auto& h = *c.head_pose;
    sim->rig_.T_rig_head_ref = Eigen::Isometry3d::Identity();
    sim->rig_.T_rig_head_ref.linear() = from_euler_xyz_deg(Eigen::Vector3d(h[3], h[4], h[5]));
    sim->rig_.T_rig_head_ref.translation() = Eigen::Vector3d(h[0], h[1], h[2]) * 1e-3;
    sim->rig_.head_placement = "--head-pose";
  }
  // Anti-aliasing by default where it is cheap: the small mri2 images. pet4's four 1.2 MP views
  // at 2x would cost ~3x the raster time (docs/simulator.md, "Speed").
  if (c.supersample == 0) sim->config_.supersample = sim->rig_.name.rfind("mri2", 0) == 0 ? 2 : 1;
  sim->exposure_s_ = c.exposure_ms >= 0 ? c.exposure_ms * 1e-3 : sim->rig_.exposure_s;
  if (sim->exposure_s_ * sim->rig_.rate_hz > 1.0)
    return make_error("--exposure-ms is longer than the frame period");

  HeadModelOptions ho;
  const auto assets = default_asset_dir() / "head" / "lee_perry_smith";
  ho.mesh_file = c.head_file.empty() ? assets / "LeePerrySmith.glb" : c.head_file;
  ho.texture_file = c.texture_file.empty() ? assets / "color.jpg" : c.texture_file;
  ho.skin_detail = c.skin_detail;
  ho.seed = c.seed;
  ho.mark_landmarks = c.mark_landmarks;
  auto head = load_head_model(ho);
  if (!head) return head.error();
  sim->head_ = std::move(*head);

  bool body_moves = false;
  for (const auto& spec : c.events) body_moves = body_moves || spec.rfind("leave-pair", 0) == 0;
  SceneOptions so = sim->rig_.scene_options;
  so.kind = sim->rig_.scene;
  so.include_body = !body_moves;
  // The per-frame mesh: head (with its neck blend), plus the shoulders when they can move.
  sim->subject_ = sim->head_.head;
  sim->subject_weight_ = sim->head_.weight;
  if (body_moves) {
    const Mesh& b = sim->head_.body;
    const uint32_t base = static_cast<uint32_t>(sim->subject_.positions.size());
    sim->subject_.positions.insert(sim->subject_.positions.end(), b.positions.begin(), b.positions.end());
    sim->subject_.normals.insert(sim->subject_.normals.end(), b.normals.begin(), b.normals.end());
    sim->subject_.uvs.insert(sim->subject_.uvs.end(), b.uvs.begin(), b.uvs.end());
    for (const auto& t : b.triangles) sim->subject_.triangles.push_back({t[0] + base, t[1] + base, t[2] + base});
    sim->subject_weight_.resize(sim->subject_.positions.size(), 0.0f);
  }
  so.seed = c.seed;
  so.T_rig_head_ref = sim->rig_.T_rig_head_ref;
  sim->scene_ = build_scene(sim->head_, so);

  MotionOptions mo;
  mo.name = c.motion;
  mo.scale = c.motion_scale;
  mo.speed = c.motion_speed;
  mo.fit = c.motion_fit;
  mo.offset_s = c.motion_offset_s;
  mo.sequence_s = c.frames / sim->rig_.rate_hz;
  mo.seed = c.seed;
  mo.T_rig_head_ref = sim->rig_.T_rig_head_ref;
  mo.neck_pivot_head = sim->head_.neck_pivot_head;
  auto motion = make_motion(mo);
  if (!motion) return motion.error();
  sim->motion_ = std::move(*motion);

  const int ncam = static_cast<int>(sim->rig_.rig.cameras.size());
  for (const auto& spec : c.events) {
    auto e = parse_event(spec);
    if (!e) return e.error();
    if (e->f1 >= c.frames)
      return make_error("--event '" + spec + "': frame " + std::to_string(e->f1) +
                        " is past the last frame (" + std::to_string(c.frames - 1) + ")");
    if (e->kind == "drop" && e->index >= ncam)
      return make_error("--event '" + spec + "': camera " + std::to_string(e->index) +
                        " does not exist (rig has " + std::to_string(ncam) + ")");
    if (e->kind == "leave-pair" && e->index >= static_cast<int>(sim->rig_.pairs.size()))
      return make_error("--event '" + spec + "': pair " + std::to_string(e->index) +
                        " does not exist (rig has " + std::to_string(sim->rig_.pairs.size()) +
                        ")");
    sim->events_.push_back(*e);
  }
  for (auto& e : sim->events_) {
    if (e.kind == "leave-pair") {
      auto r = sim->resolve_leave_pair(e);
      if (!r) return r.error();
    }
  }

  // Camera views: distortion maps and cached backgrounds, one thread per camera.
  std::vector<std::optional<CameraView>> views(static_cast<size_t>(ncam));
  std::vector<std::string> errors(static_cast<size_t>(ncam));
  {
    std::vector<std::thread> pool;
    const int nthreads = c.threads > 0 ? c.threads : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
    std::atomic<int> next{0};
    for (int t = 0; t < std::min(nthreads, ncam); ++t) {
      pool.emplace_back([&] {
        for (int i = next++; i < ncam; i = next++) {
          auto v = CameraView::create(sim->rig_.rig.cameras[static_cast<size_t>(i)],
                                      sim->config_.supersample, c.vignetting);
          if (!v) {
            errors[static_cast<size_t>(i)] = v.error().message;
            continue;
          }
          v->render_background(sim->scene_);
          views[static_cast<size_t>(i)] = std::move(*v);
        }
      });
    }
    for (auto& t : pool) t.join();
  }
  for (int i = 0; i < ncam; ++i) {
    if (!errors[static_cast<size_t>(i)].empty()) return make_error(errors[static_cast<size_t>(i)]);
    sim->views_.push_back(std::move(*views[static_cast<size_t>(i)]));
  }
  return sim;
}

int64_t Simulator::frame_time_ns(int frame) const {
  return config_.t0_ns + std::llround(frame * 1e9 / rig_.rate_hz);
}

Simulator::Offsets Simulator::event_offsets(double t, const Eigen::Isometry3d& T) const {
  Offsets o;
  const double frame = t * rig_.rate_hz;
  for (const auto& e : events_) {
    if (e.kind != "leave-pair") continue;
    const double s = envelope(frame, e.f0, e.f1);
    if (s <= 0) continue;
    const Eigen::Isometry3d shift = offset_about(Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(), e.translation, s);
    o.body = shift * o.body;
    // The turn is about the head centre after the shift; the neck blend absorbs it.
    o.head = offset_about((shift * o.head * T).translation(), e.rotvec, Eigen::Vector3d::Zero(), s) *
             shift * o.head;
  }
  return o;
}

Eigen::Isometry3d Simulator::head_pose(double t) const {
  const Eigen::Isometry3d T = motion_.pose(t);
  return event_offsets(t, T).head * T;
}

Eigen::Isometry3d Simulator::body_pose(double t) const {
  return event_offsets(t, motion_.pose(t)).body * rig_.T_rig_head_ref;
}

std::array<float, 3> Simulator::face_actions(double t) const {
  std::array<float, 3> a{0, 0, 0};
  const double frame = t * rig_.rate_hz;
  for (const auto& e : events_) {
    const double s = envelope(frame, e.f0, e.f1);
    if (s <= 0) continue;
    if (e.kind == "eyebrow") a[0] = static_cast<float>(std::max<double>(a[0], s));
    if (e.kind == "smile") a[1] = static_cast<float>(std::max<double>(a[1], s));
    if (e.kind == "talk") {
      // Syllable-rate jaw motion (~3.5 Hz), always opening from closed.
      const double t0 = e.f0 / rig_.rate_hz;
      const double open = 0.5 - 0.5 * std::cos(2 * M_PI * 3.5 * (t - t0));
      a[2] = static_cast<float>(std::max(static_cast<double>(a[2]), s * open));
    }
  }
  return a;
}

bool Simulator::dropped(int frame, int cam) const {
  for (const auto& e : events_)
    if (e.kind == "drop" && e.index == cam && frame >= e.f0 && frame <= e.f1) return true;
  if (config_.drop_rate > 0) {
    Rng rng(stream_seed(config_.seed, static_cast<uint64_t>(frame), static_cast<uint64_t>(cam), 0xd509));
    return rng.uniform() < config_.drop_rate;
  }
  return false;
}

int Simulator::subframes_for(double t) const {
  if (exposure_s_ <= 0) return 1;
  if (config_.blur_subframes > 0) return config_.blur_subframes;
  // Largest image displacement of a landmark over the exposure, over all cameras; sub-frames
  // at most 0.75 px apart keep the averaged blur smooth.
  const Eigen::Isometry3d a = head_pose(t - 0.5 * exposure_s_), b = head_pose(t + 0.5 * exposure_s_);
  double worst = 0;
  for (const auto& cam : rig_.rig.cameras) {
    for (const auto& l : head_.landmarks) {
      const auto pa = cam.project_rig(a * l.p_head), pb = cam.project_rig(b * l.p_head);
      if (pa && pb) worst = std::max(worst, (*pa - *pb).norm());
    }
  }
  return std::clamp(static_cast<int>(std::ceil(worst / 0.75)), 1, config_.max_subframes);
}

std::vector<cv::Mat> Simulator::render_frame(int frame, RenderScratch& scratch, int* subframes) const {
  const double t = frame / rig_.rate_hz;
  const int K = subframes_for(t);
  if (subframes) *subframes = K;
  std::vector<HeadInstant> instants(static_cast<size_t>(K));
  std::vector<Eigen::Vector3f> deformed;
  const size_t nv = subject_.positions.size();
  for (int k = 0; k < K; ++k) {
    const double tk = K == 1 ? t : t + exposure_s_ * ((k + 0.5) / K - 0.5);
    const Eigen::Isometry3d M = motion_.pose(tk);
    const Offsets E = event_offsets(tk, M);
    const Eigen::Isometry3d T = E.head * M, B = E.body * rig_.T_rig_head_ref;
    deform_head(head_, face_actions(tk), deformed);
    deformed.insert(deformed.end(), subject_.positions.begin() + static_cast<long>(deformed.size()),
                    subject_.positions.end());  // the body does not deform
    const Eigen::Matrix3f R = T.linear().cast<float>(), Rr = B.linear().cast<float>();
    const Eigen::Vector3f tt = T.translation().cast<float>(), tr = B.translation().cast<float>();
    HeadInstant& inst = instants[static_cast<size_t>(k)];
    inst.p_rig.resize(nv);
    inst.shade.resize(nv);
    for (size_t i = 0; i < nv; ++i) {
      const float w = subject_weight_[i];
      const Eigen::Vector3f& p = deformed[i];
      const Eigen::Vector3f& n = subject_.normals[i];
      if (w >= 1.0f) {
        inst.p_rig[i] = R * p + tt;
        inst.shade[i] = scene_.lighting.shade((R * n).cast<double>());
      } else {
        // Neck: blend between moving with the head and staying with the body.
        inst.p_rig[i] = w * (R * p + tt) + (1 - w) * (Rr * p + tr);
        inst.shade[i] = scene_.lighting.shade((w * (R * n) + (1 - w) * (Rr * n)).normalized().cast<double>());
      }
    }
  }
  std::vector<cv::Mat> images(views_.size());
  for (size_t c = 0; c < views_.size(); ++c) {
    if (dropped(frame, static_cast<int>(c))) continue;
    const HeadPatch patch = views_[c].render_head(subject_, head_.texture, instants, scratch);
    images[c] = views_[c].expose(patch, config_.sensor,
                                 stream_seed(config_.seed, static_cast<uint64_t>(frame), c, 0x9015e),
                                 &scratch);
  }
  return images;
}

Result<void> Simulator::resolve_leave_pair(SimEvent& e) {
  // Search the smallest shift of the subject (head and shoulders together, like seed 000's S11
  // lying off-centre), with a turn of the head about its long axis, that takes the face out of
  // pair P's images while at least one other camera still sees most of it.
  const auto& pair = rig_.pairs[static_cast<size_t>(e.index)];
  const double tm = 0.5 * (e.f0 + e.f1) / rig_.rate_hz;
  const Eigen::Isometry3d T = motion_.pose(tm);
  auto visible_fraction = [&](const Eigen::Isometry3d& Th, int cam_index) {
    const CameraModel& cam = rig_.rig.cameras[static_cast<size_t>(cam_index)];
    int n = 0;
    for (const auto& l : head_.landmarks) {
      const Eigen::Vector3d p = Th * l.p_head;
      // Facing the camera: the landmark's direction from the head centre approximates the
      // skin normal well enough to tell the face from the back of the head.
      const Eigen::Vector3d outward = Th.linear() * l.p_head.normalized();
      if (outward.dot((cam.center_rig() - p).normalized()) <= 0.15) continue;
      const auto px = cam.project_rig(p);
      if (px && cam.in_image(*px, 5)) ++n;
    }
    return static_cast<double>(n) / static_cast<double>(head_.landmarks.size());
  };
  const Eigen::Vector3d up = T.linear() * Eigen::Vector3d::UnitY();
  double best_cost = 1e18;
  // Shifts stay in the bed's plane (the head frame's x-y plane at the reference): a subject lies
  // off-centre sideways or along the bed, not in the air.
  const Eigen::Matrix3d R_ref = rig_.T_rig_head_ref.linear();
  for (int dx = -2; dx <= 2; ++dx) {
    for (int dy = -2; dy <= 2; ++dy) {
      {
        const bool still = dx == 0 && dy == 0;
        const Eigen::Vector3d dir = still ? Eigen::Vector3d::Zero()
                                          : Eigen::Vector3d(R_ref * Eigen::Vector3d(dx, dy, 0).normalized());
        for (int yaw = -45; yaw <= 45; yaw += 15) {
          for (int mm = 0; mm <= (still ? 0 : 300); mm += 10) {
            const double cost = mm + 2.0 * std::abs(yaw);  // prefer shifting to turning
            if (cost >= best_cost) break;
            const Eigen::Vector3d rv = up * (yaw * kDeg);
            const Eigen::Vector3d tr = dir * (mm * 1e-3);
            const Eigen::Isometry3d shifted = offset_about(Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(), tr, 1.0) * T;
            const Eigen::Isometry3d Th = apply_offset(shifted, rv, Eigen::Vector3d::Zero(), 1.0);
            const double in_pair = std::max(visible_fraction(Th, pair[0]), visible_fraction(Th, pair[1]));
            double others = 0;
            int n_others = 0;
            for (int c = 0; c < static_cast<int>(rig_.rig.cameras.size()); ++c) {
              if (c == pair[0] || c == pair[1]) continue;
              others = std::max(others, visible_fraction(Th, c));
              ++n_others;
            }
            if (in_pair <= 0.25 && (n_others == 0 || others >= 0.75)) {
              best_cost = cost;
              e.rotvec = rv;
              e.translation = tr;
            }
          }
        }
      }
    }
  }
  if (best_cost >= 1e18)
    return make_error("--event '" + e.spec + "': found no shift (<= 30 cm) and turn (<= 45 deg) "
                      "that leaves pair " + std::to_string(e.index) + " while another camera keeps the face");
  return {};
}

namespace {

Result<void> write_sim_yaml(const Simulator& sim, const SimSummary& summary,
                            const std::vector<std::vector<int>>& drops,
                            const std::filesystem::path& file) {
  const SimConfig& c = sim.config();
  YAML::Emitter y;
  y << YAML::BeginMap;
  y << YAML::Key << "generator" << YAML::Value << "headtrack-sim";
  y << YAML::Key << "command" << YAML::Value << c.command_line;
  y << YAML::Key << "seed" << YAML::Value << c.seed;
  y << YAML::Key << "frames" << YAML::Value << c.frames;
  y << YAML::Key << "rate_hz" << YAML::Value << sim.rig().rate_hz;
  y << YAML::Key << "t0_ns" << YAML::Value << c.t0_ns;
  y << YAML::Key << "timestamps" << YAML::Value
    << "t_ns = t0_ns + round(frame * 1e9 / rate_hz), the middle of the exposure; "
       "head_groundtruth is T_rig_head at that time";

  y << YAML::Key << "rig" << YAML::Value << YAML::BeginMap;
  y << YAML::Key << "name" << YAML::Value << sim.rig().name;
  y << YAML::Key << "pairs" << YAML::Value << YAML::Flow << YAML::BeginSeq;
  for (const auto& p : sim.rig().pairs) y << YAML::Flow << YAML::BeginSeq << p[0] << p[1] << YAML::EndSeq;
  y << YAML::EndSeq;
  y << YAML::Key << "head_placement" << YAML::Value << sim.rig().head_placement;
  y << YAML::Key << "T_rig_head_ref" << YAML::Value;
  emit_matrix(y, sim.rig().T_rig_head_ref.matrix());
  y << YAML::Key << "cameras" << YAML::Value << YAML::BeginSeq;
  for (const auto& cam : sim.rig().rig.cameras) {
    y << YAML::BeginMap;
    y << YAML::Key << "name" << YAML::Value << cam.name;
    y << YAML::Key << "resolution" << YAML::Value << YAML::Flow << YAML::BeginSeq << cam.width
      << cam.height << YAML::EndSeq;
    y << YAML::Key << "intrinsics" << YAML::Value << YAML::Flow << YAML::BeginSeq << cam.fu
      << cam.fv << cam.cu << cam.cv << YAML::EndSeq;
    y << YAML::Key << "distortion" << YAML::Value << YAML::Flow << YAML::BeginSeq
      << cam.distortion[0] << cam.distortion[1] << cam.distortion[2] << cam.distortion[3]
      << YAML::EndSeq;
    y << YAML::Key << "T_rig_cam" << YAML::Value;
    emit_matrix(y, cam.T_rig_cam.matrix());
    y << YAML::EndMap;
  }
  y << YAML::EndSeq << YAML::EndMap;

  const HeadModel& h = sim.head();
  y << YAML::Key << "head" << YAML::Value << YAML::BeginMap;
  y << YAML::Key << "mesh" << YAML::Value << h.mesh_file.string();
  y << YAML::Key << "texture" << YAML::Value << h.texture_file.string();
  y << YAML::Key << "metres_per_mesh_unit" << YAML::Value << h.metres_per_unit;
  y << YAML::Key << "origin_mesh_units" << YAML::Value;
  emit_vec(y, h.origin_mesh);
  y << YAML::Key << "neck_pivot_head" << YAML::Value;
  emit_vec(y, h.neck_pivot_head);
  y << YAML::Key << "skin_detail" << YAML::Value << c.skin_detail;
  y << YAML::Key << "landmarks" << YAML::Value << YAML::BeginMap;
  for (const auto& l : h.landmarks) {
    y << YAML::Key << l.name << YAML::Value;
    emit_vec(y, l.p_head);
  }
  y << YAML::EndMap << YAML::EndMap;

  const Motion& m = sim.motion();
  y << YAML::Key << "motion" << YAML::Value << YAML::BeginMap;
  y << YAML::Key << "name" << YAML::Value << m.name();
  y << YAML::Key << "scale" << YAML::Value << c.motion_scale;
  y << YAML::Key << "speed" << YAML::Value << c.motion_speed;
  y << YAML::Key << "fit" << YAML::Value << c.motion_fit;
  y << YAML::Key << "time_scale" << YAML::Value << m.time_scale();
  y << YAML::Key << "time_offset_s" << YAML::Value << m.time_offset();
  y << YAML::Key << "programme_duration_s" << YAML::Value << m.duration();
  y << YAML::Key << "loops" << YAML::Value << m.loops();
  y << YAML::Key << "pivot_rig" << YAML::Value;
  emit_vec(y, m.pivot_rig());
  y << YAML::Key << "segments" << YAML::Value << YAML::BeginSeq;
  for (const auto& s : m.segments())
    y << YAML::Flow << YAML::BeginMap << YAML::Key << "label" << YAML::Value << s.label
      << YAML::Key << "t0_s" << YAML::Value << s.t0 << YAML::Key << "t1_s" << YAML::Value << s.t1
      << YAML::EndMap;
  y << YAML::EndSeq << YAML::EndMap;

  y << YAML::Key << "render" << YAML::Value << YAML::BeginMap;
  y << YAML::Key << "supersample" << YAML::Value << c.supersample;
  y << YAML::Key << "exposure_s" << YAML::Value << sim.exposure_s();
  y << YAML::Key << "blur_subframes" << YAML::Value
    << (c.blur_subframes > 0 ? std::to_string(c.blur_subframes) : std::string("adaptive"));
  y << YAML::Key << "max_subframes" << YAML::Value << c.max_subframes;
  y << YAML::Key << "mean_subframes" << YAML::Value << summary.mean_subframes;
  y << YAML::Key << "vignetting" << YAML::Value << c.vignetting;
  y << YAML::Key << "png_compression" << YAML::Value << c.png_compression;
  y << YAML::EndMap;

  y << YAML::Key << "sensor" << YAML::Value << YAML::BeginMap;
  y << YAML::Key << "noise" << YAML::Value << c.sensor.noise;
  y << YAML::Key << "gain_dn" << YAML::Value << c.sensor.gain_dn;
  y << YAML::Key << "read_noise_dn" << YAML::Value << c.sensor.read_noise_dn;
  y << YAML::Key << "electrons_per_dn" << YAML::Value << c.sensor.electrons_per_dn;
  y << YAML::EndMap;

  y << YAML::Key << "events" << YAML::Value << YAML::BeginSeq;
  for (const auto& e : sim.events()) {
    y << YAML::BeginMap;
    y << YAML::Key << "spec" << YAML::Value << e.spec;
    y << YAML::Key << "kind" << YAML::Value << e.kind;
    y << YAML::Key << "frames" << YAML::Value << YAML::Flow << YAML::BeginSeq << e.f0 << e.f1 << YAML::EndSeq;
    if (e.kind == "leave-pair" || e.kind == "drop")
      y << YAML::Key << (e.kind == "drop" ? "camera" : "pair") << YAML::Value << e.index;
    if (e.kind == "leave-pair") {
      y << YAML::Key << "offset_translation_m" << YAML::Value;
      emit_vec(y, e.translation);
      y << YAML::Key << "offset_rotvec_deg" << YAML::Value;
      emit_vec(y, e.rotvec / kDeg);
    }
    y << YAML::EndMap;
  }
  y << YAML::EndSeq;

  y << YAML::Key << "drops" << YAML::Value << YAML::BeginMap;
  y << YAML::Key << "rate" << YAML::Value << c.drop_rate;
  y << YAML::Key << "dropped_frames" << YAML::Value << YAML::BeginMap;
  for (size_t cam = 0; cam < drops.size(); ++cam) {
    y << YAML::Key << ("cam" + std::to_string(cam)) << YAML::Value << YAML::Flow << YAML::BeginSeq;
    for (int f : drops[cam]) y << f;
    y << YAML::EndSeq;
  }
  y << YAML::EndMap << YAML::EndMap;

  y << YAML::Key << "stats" << YAML::Value << YAML::BeginMap;
  y << YAML::Key << "images_written" << YAML::Value << summary.images_written;
  y << YAML::Key << "images_dropped" << YAML::Value << summary.images_dropped;
  y << YAML::Key << "wall_s" << YAML::Value << summary.wall_s;
  y << YAML::Key << "setup_s" << YAML::Value << summary.setup_s;
  y << YAML::Key << "frame_sets_per_s" << YAML::Value << summary.frame_sets_per_s;
  y << YAML::EndMap;
  y << YAML::EndMap;

  std::ofstream out(file);
  out << "# headtrack-sim parameters and events (docs/simulator.md)\n" << y.c_str() << "\n";
  if (!out) return make_error(file.string() + ": cannot write");
  return {};
}

}  // namespace

Result<SimSummary> run_simulation(const SimConfig& config, std::ostream* log) {
  const auto start = std::chrono::steady_clock::now();
  // Refuse to mix with unrelated files: the folder must be new/empty, or an earlier output.
  if (std::filesystem::exists(config.out) && !std::filesystem::is_empty(config.out)) {
    if (!config.overwrite)
      return make_error("--out " + config.out.string() + ": folder is not empty (use --overwrite to "
                        "replace an earlier headtrack-sim output)");
    if (!std::filesystem::exists(config.out / "sim.yaml"))
      return make_error("--out " + config.out.string() +
                        ": --overwrite only replaces folders written by headtrack-sim (no sim.yaml)");
    std::error_code ec;
    for (const auto& entry : std::filesystem::directory_iterator(config.out))
      std::filesystem::remove_all(entry.path(), ec);
    if (ec) return make_error("--out " + config.out.string() + ": " + ec.message());
  }
  auto sim_r = Simulator::create(config);
  if (!sim_r) return sim_r.error();
  const Simulator& sim = **sim_r;
  const auto render_start = std::chrono::steady_clock::now();

  auto writer_r = DatasetWriter::create(config.out, sim.rig().rig);
  if (!writer_r) return writer_r.error();
  DatasetWriter& writer = *writer_r;
  writer.set_brain_points(eval::make_brain_cloud(sim.head().eval_landmarks));
  std::vector<NamedPoint> named;
  for (const auto& l : sim.head().landmarks) named.push_back({l.name, l.p_head});
  writer.set_face_landmarks(named);

  const int frames = config.frames;
  const int ncam = sim.camera_count();
  const int nthreads = config.threads > 0 ? config.threads
                                          : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  std::atomic<int> next{0}, done{0}, written{0}, dropped{0};
  std::atomic<long> subframes{0};
  std::atomic<bool> failed{false};
  std::mutex mu;
  std::condition_variable cv;
  std::string error;
  std::vector<std::vector<int>> drops(static_cast<size_t>(ncam));
  auto worker = [&] {
    RenderScratch scratch;
    for (int f = next++; f < frames && !failed; f = next++) {
      int k = 1;
      const std::vector<cv::Mat> images = sim.render_frame(f, scratch, &k);
      subframes += k;
      const int64_t t_ns = sim.frame_time_ns(f);
      for (int c = 0; c < ncam; ++c) {
        if (images[static_cast<size_t>(c)].empty()) {
          ++dropped;
          std::lock_guard<std::mutex> lock(mu);
          drops[static_cast<size_t>(c)].push_back(f);
          continue;
        }
        auto r = writer.add_image(c, t_ns, images[static_cast<size_t>(c)], config.png_compression);
        if (!r) {
          std::lock_guard<std::mutex> lock(mu);
          if (!failed.exchange(true)) error = r.error().message;
          break;
        }
        ++written;
      }
      auto g = writer.add_groundtruth({t_ns, sim.head_pose(f / sim.rig().rate_hz)});
      if (!g) {
        std::lock_guard<std::mutex> lock(mu);
        if (!failed.exchange(true)) error = g.error().message;
      }
      ++done;
      cv.notify_one();
    }
  };
  std::vector<std::thread> pool;
  for (int t = 0; t < std::min(nthreads, frames); ++t) pool.emplace_back(worker);

  // Progress: a bar redrawn in place on a terminal, otherwise a line every ~10 %.
  const bool tty = log != nullptr && config.progress && ::isatty(STDERR_FILENO);
  int last_reported = -1;
  auto report = [&](int n, bool final) {
    if (log == nullptr || !config.progress) return;
    const double el =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - render_start).count();
    const double fps = el > 0 ? n / el : 0;
    if (tty) {
      const int width = 30, fill = frames > 0 ? width * n / frames : width;
      *log << "\r[" << std::string(static_cast<size_t>(fill), '#')
           << std::string(static_cast<size_t>(width - fill), ' ') << "] " << n << "/" << frames
           << " frame sets, " << std::fixed << std::setprecision(1) << fps << "/s   "
           << (final ? "\n" : "") << std::flush;
    } else {
      const int decile = frames > 0 ? 10 * n / frames : 10;
      if (decile != last_reported || final) {
        last_reported = decile;
        *log << "headtrack-sim: " << n << "/" << frames << " frame sets (" << std::fixed
             << std::setprecision(1) << fps << "/s)\n" << std::flush;
      }
    }
  };
  {
    std::unique_lock<std::mutex> lock(mu);
    while (done < frames && !failed) {
      cv.wait_for(lock, std::chrono::milliseconds(250));
      lock.unlock();
      if (done < frames) report(done, false);
      lock.lock();
    }
  }
  for (auto& t : pool) t.join();
  if (failed) return make_error(error);
  auto fin = writer.finish();
  if (!fin) return fin.error();

  SimSummary s;
  s.frames = frames;
  s.images_written = written;
  s.images_dropped = dropped;
  const auto end = std::chrono::steady_clock::now();
  s.wall_s = std::chrono::duration<double>(end - start).count();
  s.setup_s = std::chrono::duration<double>(render_start - start).count();
  const double render_s = std::chrono::duration<double>(end - render_start).count();
  s.frame_sets_per_s = render_s > 0 ? frames / render_s : 0;
  s.mean_subframes = static_cast<double>(subframes) / frames;
  report(frames, true);
  for (auto& d : drops) std::sort(d.begin(), d.end());
  auto y = write_sim_yaml(sim, s, drops, config.out / "sim.yaml");
  if (!y) return y.error();
  return s;
}

}  // namespace headtrack::sim
