// Motion programmes. Angles: yaw about rig y (turning, + towards the subject's left), pitch about
// rig x (+ = chin down), roll about rig z (+ = crown towards the subject's right). Ranges per
// programme are listed in docs/simulator.md.
#include "tools/sim/motion.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <functional>

#include "pipeline/core/rigid.hpp"
#include "tools/sim/rng.hpp"

namespace headtrack::sim {
namespace {

constexpr double kDeg = M_PI / 180.0;

// The six channels of a programme before they become a pose: yaw/pitch/roll (deg), x/y/z (m).
struct Channels {
  double yaw = 0, pitch = 0, roll = 0;
  Eigen::Vector3d t = Eigen::Vector3d::Zero();
};

// Channels are about/along the head's axes at the reference; R_ref turns them into rig axes.
MotionSample to_sample(const Channels& c, const Eigen::Matrix3d& R_ref) {
  const Eigen::Matrix3d R = (Eigen::AngleAxisd(c.yaw * kDeg, Eigen::Vector3d::UnitY()) *
                             Eigen::AngleAxisd(c.pitch * kDeg, Eigen::Vector3d::UnitX()) *
                             Eigen::AngleAxisd(c.roll * kDeg, Eigen::Vector3d::UnitZ()))
                                .toRotationMatrix();
  const Eigen::AngleAxisd aa(R);
  MotionSample s;
  s.rotvec = aa.angle() == 0 ? Eigen::Vector3d::Zero() : Eigen::Vector3d(R_ref * aa.axis() * aa.angle());
  s.translation = R_ref * c.t;
  return s;
}

double smooth01(double x) {  // C1 ease 0 -> 1 on [0, 1]
  x = std::clamp(x, 0.0, 1.0);
  return 0.5 - 0.5 * std::cos(M_PI * x);
}

// A polyline traversed at constant speed over [0, 1].
Eigen::Vector2d along(const std::vector<Eigen::Vector2d>& pts, double s) {
  std::vector<double> cum{0};
  for (size_t i = 1; i < pts.size(); ++i) cum.push_back(cum.back() + (pts[i] - pts[i - 1]).norm());
  const double target = std::clamp(s, 0.0, 1.0) * cum.back();
  for (size_t i = 1; i < pts.size(); ++i) {
    if (target <= cum[i] || i + 1 == pts.size()) {
      const double len = cum[i] - cum[i - 1];
      const double f = len > 0 ? (target - cum[i - 1]) / len : 0;
      return pts[i - 1] + f * (pts[i] - pts[i - 1]);
    }
  }
  return pts.back();
}

// Closed-curve sampler to a polyline (for circles and the fish).
std::vector<Eigen::Vector2d> curve(const std::function<Eigen::Vector2d(double)>& f, int n) {
  std::vector<Eigen::Vector2d> pts;
  for (int i = 0; i <= n; ++i) pts.push_back(f(2 * M_PI * i / n));
  return pts;
}

}  // namespace

struct MotionBuilder {
  static Result<Motion> build(const MotionOptions& o);
  static void laser(Motion& m, const MotionOptions& o);
  static void clinical(Motion& m, const MotionOptions& o);
  static void robot(Motion& m, const MotionOptions& o, const std::vector<MotionSample>& levels);
};

const std::vector<std::string>& Motion::names() {
  static const std::vector<std::string> n = {"laser",          "clinical", "robot-steps-z",
                                             "robot-steps-rot", "robot-poses", "static"};
  return n;
}

MotionSample Motion::sample(double t) const {
  if (table_.empty()) return {};
  double tau = std::max(0.0, time_offset_ + t * time_scale_);
  if (loop_ && duration_ > 0) tau = std::fmod(tau, duration_);
  const double f = tau / dt_;
  const size_t last = table_.size() - 1;
  if (f >= static_cast<double>(last)) return table_[last];
  const size_t i = static_cast<size_t>(f);
  const double a = f - static_cast<double>(i);
  const MotionSample& s0 = table_[i];
  const MotionSample& s1 = table_[i + 1];
  // Exact when both neighbours are equal (held robot poses stay bit-exact).
  MotionSample s;
  s.rotvec = s0.rotvec + a * (s1.rotvec - s0.rotvec);
  s.translation = s0.translation + a * (s1.translation - s0.translation);
  return s;
}

Eigen::Isometry3d Motion::pose(double t) const {
  const MotionSample s = sample(t);
  const double angle = s.rotvec.norm();
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  if (angle > 0) R = Eigen::AngleAxisd(angle, s.rotvec / angle).toRotationMatrix();
  // p_rig = R (T_ref p - c) + c + t
  Eigen::Isometry3d M = Eigen::Isometry3d::Identity();
  M.linear() = R;
  M.translation() = pivot_rig_ - R * pivot_rig_ + s.translation;
  return M * T_rig_head_ref_;
}

void MotionBuilder::laser(Motion& m, const MotionOptions& o) {
  // Laser spot on a wall D in front of the face, in the subject's view: u to their right, v up.
  // The head points at the spot: yaw = atan(-u / D) (their right is -x), pitch = -atan(v / D).
  constexpr double D = 1.5, Au = 0.5, Av = 0.3;  // spot half-ranges (m) at scale 1
  struct Seg {
    const char* label;
    double dur;
    std::function<Channels(double)> f;  // segment-local time in [0, dur]
  };
  auto spot = [](const Eigen::Vector2d& uv) {
    Channels c;
    c.yaw = std::atan2(-uv.x(), D) / kDeg;
    c.pitch = -std::atan2(uv.y(), D) / kDeg;
    return c;
  };
  const Eigen::Vector2d O(0, 0);
  auto path_seg = [&](std::vector<Eigen::Vector2d> pts, double dur) {
    return [pts, dur, spot](double tau) { return spot(along(pts, tau / dur)); };
  };
  std::vector<Seg> segs;
  segs.push_back({"rest", 1.0, [](double) { return Channels{}; }});
  segs.push_back({"a horizontal zig-zag (medium)", 14,
                  path_seg({O, {-Au, Av}, {Au, 0.6 * Av}, {-Au, 0.2 * Av}, {Au, -0.2 * Av},
                            {-Au, -0.6 * Av}, {Au, -Av}, O},
                           14)});
  segs.push_back({"b vertical zig-zag (medium)", 14,
                  path_seg({O, {-Au, Av}, {-0.6 * Au, -Av}, {-0.2 * Au, Av}, {0.2 * Au, -Av},
                            {0.6 * Au, Av}, {Au, -Av}, O},
                           14)});
  // Clockwise as the subject sees the wall: top-left, top-right, bottom-right, bottom-left.
  segs.push_back({"c large rectangle CW then CCW (medium)", 20,
                  path_seg({O, {-Au, Av}, {Au, Av}, {Au, -Av}, {-Au, -Av}, {-Au, Av}, {-Au, -Av},
                            {Au, -Av}, {Au, Av}, {-Au, Av}, O},
                           20)});
  {
    const double ru = 0.7 * Au, rv = Av;
    std::vector<Eigen::Vector2d> pts{O};
    // Counter-clockwise (as seen by the subject) from the right, then clockwise.
    for (const auto& p : curve([&](double a) { return Eigen::Vector2d(ru * std::cos(a), rv * std::sin(a)); }, 72))
      pts.push_back(p);
    for (const auto& p : curve([&](double a) { return Eigen::Vector2d(ru * std::cos(a), -rv * std::sin(a)); }, 72))
      pts.push_back(p);
    pts.push_back(O);
    segs.push_back({"d large circle CCW then CW (medium)", 16, path_seg(pts, 16)});
  }
  {
    // Fish curve (x = cos t - sin^2 t / sqrt 2, y = cos t sin t), nose to the subject's right.
    std::vector<Eigen::Vector2d> pts{O};
    for (const auto& p : curve(
             [&](double a) {
               const double x = std::cos(a) - std::sin(a) * std::sin(a) / std::sqrt(2.0);
               const double y = std::cos(a) * std::sin(a);
               return Eigen::Vector2d(Au * 0.95 * x, Av * 1.8 * y);  // x in [-1, 1], y in +-0.5
             },
             180))
      pts.push_back(p);
    pts.push_back(O);
    segs.push_back({"e large fish-shaped pattern (slow)", 20, path_seg(pts, 20)});
  }
  segs.push_back({"f slow left/right tilt, forward lean and hold", 20, [](double tau) {
                    Channels c;
                    constexpr double R = 12.0, L = 0.04;
                    if (tau < 14) {  // +R, hold, 0, -R, hold, 0 in 3 s moves and 1 s holds
                      const double k[] = {0, 3, 4, 7, 10, 11, 14};
                      const double v[] = {0, R, R, 0, -R, -R, 0};
                      for (int i = 0; i < 6; ++i)
                        if (tau >= k[i] && tau <= k[i + 1])
                          c.roll = v[i] + (v[i + 1] - v[i]) * smooth01((tau - k[i]) / (k[i + 1] - k[i]));
                    } else {  // lean forward (towards the wall, +z) with the chin a little down
                      const double s = tau < 16 ? smooth01((tau - 14) / 2) : tau < 19 ? 1.0
                                                                                  : 1.0 - smooth01(tau - 19);
                      c.t.z() = L * s;
                      c.pitch = 4.0 * s;
                    }
                    return c;
                  }});
  // Fast oscillations; amplitudes are pre-compensated for the follow filter (|H| at 1.5 Hz).
  constexpr double f_osc = 1.5, f_follow = 2.5;
  const double comp = 1 + (f_osc / f_follow) * (f_osc / f_follow);
  auto envelope = [](double tau, double dur) {
    return smooth01(tau / 0.8) * smooth01((dur - tau) / 0.8);
  };
  segs.push_back({"g fast left-right shaking", 8, [=](double tau) {
                    Channels c;
                    c.yaw = comp * 15.0 * std::sin(2 * M_PI * f_osc * tau) * envelope(tau, 8);
                    return c;
                  }});
  segs.push_back({"h fast up-down nodding", 8, [=](double tau) {
                    Channels c;
                    c.pitch = comp * 10.0 * std::sin(2 * M_PI * f_osc * tau) * envelope(tau, 8);
                    return c;
                  }});
  segs.push_back({"rest", 1.0, [](double) { return Channels{}; }});

  double total = 0;
  for (const auto& s : segs) total += s.dur;
  m.duration_ = total;
  m.loop_ = true;
  m.time_scale_ = o.fit && o.sequence_s > 0 ? total / o.sequence_s : o.speed;
  // Follow the targets with a critically damped second-order response (the head lags the spot
  // and rounds its corners), then add the posture that goes with looking around.
  const size_t n = static_cast<size_t>(std::ceil(total / m.dt_)) + 1;
  const double w = 2 * M_PI * f_follow;
  std::array<double, 6> x{}, v{};
  size_t seg = 0;
  double seg_t0 = 0;
  m.table_.reserve(n);
  for (size_t i = 0; i < n; ++i) {
    const double t = static_cast<double>(i) * m.dt_;
    while (seg + 1 < segs.size() && t >= seg_t0 + segs[seg].dur) {
      m.segments_.push_back({segs[seg].label, seg_t0, seg_t0 + segs[seg].dur});
      seg_t0 += segs[seg].dur;
      ++seg;
    }
    const Channels target = segs[seg].f(std::min(t - seg_t0, segs[seg].dur));
    const std::array<double, 6> tg{target.yaw, target.pitch, target.roll,
                                   target.t.x(), target.t.y(), target.t.z()};
    for (size_t k = 0; k < 6; ++k) {
      v[k] += m.dt_ * (w * w * (tg[k] - x[k]) - 2 * w * v[k]);
      x[k] += m.dt_ * v[k];
    }
    Channels c;
    c.yaw = o.scale * x[0];
    c.pitch = o.scale * x[1];
    c.roll = o.scale * x[2];
    // Turning towards a spot shifts the head sideways a little; looking up lifts it.
    c.t = o.scale * (Eigen::Vector3d(x[3], x[4], x[5]) +
                     Eigen::Vector3d(0.0008 * x[0], -0.0005 * x[1], 0.0));
    m.table_.push_back(to_sample(c, o.T_rig_head_ref.linear()));
  }
  m.segments_.push_back({segs[seg].label, seg_t0, seg_t0 + segs[seg].dur});
}

void MotionBuilder::clinical(Motion& m, const MotionOptions& o) {
  Rng rng(stream_seed(o.seed, 0xc11, 1));
  const double dur = std::max(o.sequence_s, 1.0);
  m.duration_ = dur;
  struct Wave {
    double a, f, ph;
  };
  auto waves = [&](int count, double a_lo, double a_hi, double f_lo, double f_hi) {
    std::vector<Wave> ws;
    for (int i = 0; i < count; ++i)
      ws.push_back({rng.uniform(a_lo, a_hi), rng.uniform(f_lo, f_hi), rng.uniform(0, 2 * M_PI)});
    return ws;
  };
  auto eval = [](const std::vector<Wave>& ws, double t) {
    double s = 0;
    for (const auto& w : ws) s += w.a * (std::sin(2 * M_PI * w.f * t + w.ph) - std::sin(w.ph));
    return s;
  };
  // Slow drift: deg for rotations, metres for translations.
  const auto ryaw = waves(3, 0.3, 1.0, 0.004, 0.05), rpitch = waves(3, 0.3, 1.0, 0.004, 0.05),
             rroll = waves(3, 0.2, 0.7, 0.004, 0.05);
  const auto tx = waves(2, 0.0005, 0.0018, 0.003, 0.03), ty = waves(2, 0.0005, 0.0018, 0.003, 0.03),
             tz = waves(2, 0.0003, 0.0012, 0.003, 0.03);
  // Small nods: raised-cosine pitch bumps at random times (mean interval 15 s).
  struct Nod {
    double t0, len, amp;
  };
  std::vector<Nod> nods;
  for (double t = rng.uniform(2, 15); t < dur; t += rng.uniform(5, 25))
    nods.push_back({t, rng.uniform(1.5, 3.0), rng.uniform(0.8, 2.0) * (rng.uniform() < 0.7 ? 1 : -1)});
  auto channels = [&](double t) {
    Channels c;
    c.yaw = eval(ryaw, t);
    c.pitch = eval(rpitch, t);
    c.roll = eval(rroll, t);
    for (const auto& nd : nods)
      if (t >= nd.t0 && t <= nd.t0 + nd.len)
        c.pitch += nd.amp * 0.5 * (1 - std::cos(2 * M_PI * (t - nd.t0) / nd.len));
    // Settling into the headrest (towards -z) over the first minutes.
    c.t = Eigen::Vector3d(eval(tx, t), eval(ty, t), eval(tz, t) - 0.0015 * (1 - std::exp(-t / 60)));
    return c;
  };
  const size_t n = static_cast<size_t>(std::ceil(dur / m.dt_)) + 1;
  std::vector<Channels> raw(n);
  for (size_t i = 0; i < n; ++i) raw[i] = channels(static_cast<double>(i) * m.dt_);
  // Keep within the clinical envelope (seed 000 §4.1: <= 5 deg, <= 7 mm) with a margin: scale
  // all channels together until the pose (rotation angle, head-centre displacement) fits.
  const double max_deg = 4.5 * o.scale, max_m = 0.0065 * o.scale;
  double k = o.scale;
  for (int iter = 0; iter < 6; ++iter) {
    m.table_.clear();
    double worst_deg = 0, worst_m = 0;
    for (const auto& c0 : raw) {
      Channels c = c0;
      c.yaw *= k, c.pitch *= k, c.roll *= k, c.t *= k;
      m.table_.push_back(to_sample(c, o.T_rig_head_ref.linear()));
      const MotionSample& s = m.table_.back();
      worst_deg = std::max(worst_deg, s.rotvec.norm() / kDeg);
      const double angle = s.rotvec.norm();
      Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
      if (angle > 0) R = Eigen::AngleAxisd(angle, s.rotvec / angle).toRotationMatrix();
      // Displacement of the head centre (the reference origin) about the pivot.
      const Eigen::Vector3d c_ref = o.T_rig_head_ref.translation();
      const Eigen::Vector3d moved = R * (c_ref - m.pivot_rig_) + m.pivot_rig_ + s.translation;
      worst_m = std::max(worst_m, (moved - c_ref).norm());
    }
    const double f = std::min({1.0, max_deg / std::max(worst_deg, 1e-12), max_m / std::max(worst_m, 1e-12)});
    if (f >= 0.999) break;
    k *= f * 0.995;
  }
  m.segments_.push_back({"clinical drift and nods", 0, dur});
}

void MotionBuilder::robot(Motion& m, const MotionOptions& o, const std::vector<MotionSample>& levels) {
  // Each level is one block of the sequence: the robot moves during the first quarter (at most
  // 1 s, smooth), then holds the pose exactly. The table keeps the held values bit-exact on both
  // sides of every interpolation interval (the move starts one sample late and ends one early).
  const double dur = std::max(o.sequence_s, 1e-3 * static_cast<double>(levels.size()));
  m.duration_ = dur;
  const double block = dur / static_cast<double>(levels.size());
  const double move = std::min(0.25 * block, 1.0);
  const double dt = m.dt_;
  const size_t n = static_cast<size_t>(std::ceil(dur / dt)) + 1;
  for (size_t i = 0; i < n; ++i) {
    const double t = static_cast<double>(i) * dt;
    const size_t b = std::min(levels.size() - 1, static_cast<size_t>(t / block));
    const double local = t - static_cast<double>(b) * block;
    if (b == 0 || local >= move - dt || move < 3 * dt) {
      m.table_.push_back(levels[b]);
    } else if (local <= dt) {
      m.table_.push_back(levels[b - 1]);
    } else {
      const double s = smooth01((local - dt) / (move - 2 * dt));
      MotionSample ms;
      ms.rotvec = levels[b - 1].rotvec + s * (levels[b].rotvec - levels[b - 1].rotvec);
      ms.translation = levels[b - 1].translation + s * (levels[b].translation - levels[b - 1].translation);
      m.table_.push_back(ms);
    }
  }
  for (size_t b = 0; b < levels.size(); ++b)
    m.segments_.push_back({"hold " + std::to_string(b), static_cast<double>(b) * block + (b ? move : 0),
                           static_cast<double>(b + 1) * block});
}

Result<Motion> MotionBuilder::build(const MotionOptions& o) {
  Motion m;
  m.name_ = o.name;
  m.T_rig_head_ref_ = o.T_rig_head_ref;
  const Eigen::Vector3d centre = o.T_rig_head_ref.translation();
  if (!(o.scale >= 0) || !(o.speed > 0))
    return make_error("--motion-scale must be >= 0 and --motion-speed > 0");
  if (!(o.offset_s >= 0)) return make_error("--motion-offset must be >= 0");
  m.time_offset_ = o.offset_s;
  if (o.name == "laser") {
    m.pivot_rig_ = o.T_rig_head_ref * o.neck_pivot_head;
    laser(m, o);
  } else if (o.name == "clinical") {
    m.pivot_rig_ = o.T_rig_head_ref * o.neck_pivot_head;
    clinical(m, o);
  } else if (o.name == "robot-steps-z" || o.name == "robot-steps-rot") {
    // Unit increments 0..10 along/about the head-feet axis (seed 001 §2.C calls it z; it is
    // the rig's y axis, towards the top of the head).
    m.pivot_rig_ = centre;
    const Eigen::Vector3d axis = o.T_rig_head_ref.linear() * Eigen::Vector3d::UnitY();
    std::vector<MotionSample> levels;
    for (int k = 0; k <= 10; ++k) {
      MotionSample s;
      if (o.name == "robot-steps-z")
        s.translation = axis * (0.001 * k);
      else
        s.rotvec = axis * (k * kDeg);
      levels.push_back(s);
    }
    robot(m, o, levels);
  } else if (o.name == "robot-poses") {
    // The reference, then 19 arbitrary poses within +-10 mm and +-10 deg per axis (seeded;
    // angles as in pipeline/core/rigid.hpp euler_xyz_deg, about the head centre).
    m.pivot_rig_ = centre;
    Rng rng(stream_seed(o.seed, 0x20b07));
    std::vector<MotionSample> levels(1);
    const Eigen::Matrix3d& R_ref = o.T_rig_head_ref.linear();
    for (int k = 0; k < 19; ++k) {
      const Eigen::Vector3d deg(rng.uniform(-10, 10), rng.uniform(-10, 10), rng.uniform(-10, 10));
      const Eigen::AngleAxisd aa(from_euler_xyz_deg(deg));
      MotionSample s;
      s.rotvec = R_ref * aa.axis() * aa.angle();
      s.translation = R_ref * Eigen::Vector3d(rng.uniform(-0.01, 0.01), rng.uniform(-0.01, 0.01),
                                              rng.uniform(-0.01, 0.01));
      levels.push_back(s);
    }
    robot(m, o, levels);
  } else if (o.name == "static") {
    m.pivot_rig_ = centre;
    m.duration_ = std::max(o.sequence_s, 0.0);
    m.table_.push_back({});
    m.segments_.push_back({"static", 0, m.duration_});
  } else {
    std::string list;
    for (const auto& n : Motion::names()) list += (list.empty() ? "" : ", ") + n;
    return make_error("unknown --motion '" + o.name + "' (one of: " + list + ")");
  }
  return m;
}

Result<Motion> make_motion(const MotionOptions& options) { return MotionBuilder::build(options); }

}  // namespace headtrack::sim
