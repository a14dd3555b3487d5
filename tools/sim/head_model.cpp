// Head model construction. The constants below are measurements of LeePerrySmith.glb in its own
// units ("mesh units", MU): the scan stands upright (+y up) and faces +z, +x is the subject's
// left; we keep those axes and only scale and shift. Documented in docs/simulator.md.
#include "tools/sim/head_model.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <opencv2/imgproc.hpp>
#include <unistd.h>

#include "tools/sim/rng.hpp"

#ifndef HEADTRACK_ASSET_DIR
#define HEADTRACK_ASSET_DIR ""
#endif

namespace headtrack::sim {
namespace {

// Face width (bizygomatic breadth) of an adult: the scan's cheek breadth is scaled to this.
constexpr double kFaceWidthM = 0.140;
// Cheek band used to measure the face width: vertices with y in [0.9, 1.4] MU and z > 0.7 MU
// (in front of the ears), i.e. the zygomatic arches below the eyes.
constexpr double kCheekBandY0 = 0.9, kCheekBandY1 = 1.4, kCheekMinZ = 0.7;
// Neck blend, metres below the chin landmark: vertices above kNeckTop move rigidly with the
// head, below kNeckBottom they belong to the static body (the bust's shoulders); in between the
// weight follows a smoothstep, i.e. the neck stretches and twists.
constexpr double kNeckTop = 0.01, kNeckBottom = 0.06;
// Height of the head centre between the ear centres (0) and the crown (1): about the centre of
// the brain, 4-5 cm above the ear canals.
constexpr double kCentreHeight = 0.4;

// Texture pixel coordinates (1024 x 1024 color.jpg, x right, y down) of features that are
// visible in the albedo; a landmark is the surface point with that texture coordinate.
struct UvLandmark {
  const char* name;
  double px, py;
};
constexpr UvLandmark kUvLandmarks[] = {
    {"left_eye", 583, 296},          {"right_eye", 438, 296},
    {"left_mouth_corner", 569, 478}, {"right_mouth_corner", 456, 478},
    {"upper_lip_top", 512, 460},     {"left_earlobe", 780, 428},
    {"right_earlobe", 250, 428},     {"left_temple", 684, 240},
    {"right_temple", 340, 240},      {"left_hairline", 590, 128},
    {"right_hairline", 434, 128},    {"left_eyebrow", 586, 265},
    {"right_eyebrow", 441, 265},     {"forehead_centre", 512, 196},
};
// Centres of the ears (concha, in front of the ear canal) in the texture: define the ear
// landmarks for the brain cloud and the height of the head centre.
constexpr double kLeftEarPx = 785, kRightEarPx = 245, kEarPy = 370;

double smoothstep(double e0, double e1, double x) {
  const double t = std::clamp((x - e0) / (e1 - e0), 0.0, 1.0);
  return t * t * (3 - 2 * t);
}

struct SurfacePoint {
  Eigen::Vector3d p;
  Eigen::Vector2f uv;
};

// The surface point with texture coordinate uv: the triangle containing uv, or the nearest one
// when uv falls in a seam/slit of the UV layout (the closed eyelids).
SurfacePoint surface_at_uv(const Mesh& m, const Eigen::Vector2f& uv) {
  double best = std::numeric_limits<double>::max();
  SurfacePoint out{Eigen::Vector3d::Zero(), uv};
  for (const auto& t : m.triangles) {
    const Eigen::Vector2d a = m.uvs[t[0]].cast<double>(), b = m.uvs[t[1]].cast<double>(),
                          c = m.uvs[t[2]].cast<double>(), q = uv.cast<double>();
    const double d = (b - a).x() * (c - a).y() - (b - a).y() * (c - a).x();
    if (std::abs(d) < 1e-14) continue;
    double l1 = ((q - a).x() * (c - a).y() - (q - a).y() * (c - a).x()) / d;
    double l2 = ((b - a).x() * (q - a).y() - (b - a).y() * (q - a).x()) / d;
    double l0 = 1 - l1 - l2;
    // Distance outside the triangle in barycentric terms (0 inside), enough to pick the nearest.
    const double outside = std::max({0.0, -l0, -l1, -l2});
    if (outside < best) {
      best = outside;
      l0 = std::max(l0, 0.0);
      l1 = std::max(l1, 0.0);
      l2 = std::max(l2, 0.0);
      const double s = l0 + l1 + l2;
      out.p = (l0 * m.positions[t[0]].cast<double>() + l1 * m.positions[t[1]].cast<double>() +
               l2 * m.positions[t[2]].cast<double>()) /
              s;
      out.uv = ((l0 * a + l1 * b + l2 * c) / s).cast<float>();
      if (outside == 0) break;
    }
  }
  return out;
}

// First intersection of the ray origin + t * dir (t > 0) with the mesh (Moller-Trumbore).
std::optional<SurfacePoint> ray_hit(const Mesh& m, const Eigen::Vector3d& origin,
                                    const Eigen::Vector3d& dir) {
  double best_t = std::numeric_limits<double>::max();
  std::optional<SurfacePoint> out;
  for (const auto& t : m.triangles) {
    const Eigen::Vector3d a = m.positions[t[0]].cast<double>(),
                          b = m.positions[t[1]].cast<double>(),
                          c = m.positions[t[2]].cast<double>();
    const Eigen::Vector3d e1 = b - a, e2 = c - a, pv = dir.cross(e2);
    const double det = e1.dot(pv);
    if (std::abs(det) < 1e-15) continue;
    const Eigen::Vector3d tv = origin - a;
    const double u = tv.dot(pv) / det;
    if (u < 0 || u > 1) continue;
    const Eigen::Vector3d qv = tv.cross(e1);
    const double v = dir.dot(qv) / det;
    if (v < 0 || u + v > 1) continue;
    const double tt = e2.dot(qv) / det;
    if (tt > 1e-9 && tt < best_t) {
      best_t = tt;
      const Eigen::Vector2f uv = (1 - u - v) * m.uvs[t[0]] + static_cast<float>(u) * m.uvs[t[1]] +
                                 static_cast<float>(v) * m.uvs[t[2]];
      out = SurfacePoint{origin + tt * dir, uv};
    }
  }
  return out;
}

// Fine skin detail: band-limited noise from 1/128 of the texture down to 2 texels, plus sparse
// dark spots (pores, blemishes); mean ~0, roughly in [-1, 1].
cv::Mat skin_detail_noise(int size, uint64_t seed) {
  Rng rng(stream_seed(seed, 0x5111));
  int n = std::max(2, size / 128);
  cv::Mat acc(n, n, CV_32F, cv::Scalar(0));
  double amp = 1, total = 0;
  while (n < size) {
    cv::pyrUp(acc, acc);
    n *= 2;
    cv::Mat white(n, n, CV_32F);
    for (int y = 0; y < n; ++y) {
      float* r = white.ptr<float>(y);
      for (int x = 0; x < n; ++x) r[x] = static_cast<float>(rng.uniform() - 0.5);
    }
    acc += amp * white;
    total += amp;
    amp *= 0.85;
  }
  if (n != size) cv::resize(acc, acc, cv::Size(size, size), 0, 0, cv::INTER_AREA);
  acc *= 2.5 / total;
  const int spots = size * size / 1000;
  for (int i = 0; i < spots; ++i) {
    const cv::Point c(rng.uniform_int(0, size - 1), rng.uniform_int(0, size - 1));
    const int r = rng.uniform() < 0.9 ? 1 : 2;
    cv::circle(acc, c, r, cv::Scalar(-0.7 - 0.6 * rng.uniform()), cv::FILLED, cv::LINE_AA);
  }
  return acc;
}

}  // namespace

std::filesystem::path default_asset_dir() {
  // Prefer the source tree's assets (compile definition); otherwise look beside the executable
  // (<prefix>/bin/../share/headtrack/assets or <build>/bin/../assets).
  const std::filesystem::path configured = HEADTRACK_ASSET_DIR;
  if (!configured.empty() && std::filesystem::exists(configured)) return configured;
  char buf[4096];
  const ssize_t n = ::readlink("/proc/self/exe", buf, sizeof(buf) - 1);
  if (n > 0) {
    buf[n] = 0;
    const std::filesystem::path exe_dir = std::filesystem::path(buf).parent_path();
    for (const auto& cand : {exe_dir / "../share/headtrack/assets", exe_dir / "../assets",
                             exe_dir / "../../assets"}) {
      if (std::filesystem::exists(cand)) return std::filesystem::weakly_canonical(cand);
    }
  }
  return configured;
}

const Landmark* find_landmark(const HeadModel& model, const std::string& name) {
  for (const auto& l : model.landmarks)
    if (l.name == name) return &l;
  return nullptr;
}

Result<HeadModel> load_head_model(const HeadModelOptions& options) {
  auto mesh = load_glb(options.mesh_file);
  if (!mesh) return mesh.error();
  auto tex = load_texture(options.texture_file);
  if (!tex) return tex.error();
  Mesh& m = *mesh;
  // The scan's UVs follow the OpenGL convention (v up; three.js loads color.jpg with flipY);
  // flip once so v = 0 is the top row of the image like glTF.
  for (auto& uv : m.uvs) uv.y() = 1.0f - uv.y();

  auto uv_of_px = [](double px, double py) {
    return Eigen::Vector2f(static_cast<float>(px / 1024.0), static_cast<float>(py / 1024.0));
  };
  // Scale: cheek breadth -> kFaceWidthM.
  double cheek = 0;
  for (const auto& p : m.positions)
    if (p.y() > kCheekBandY0 && p.y() < kCheekBandY1 && p.z() > kCheekMinZ)
      cheek = std::max(cheek, static_cast<double>(std::abs(p.x())));
  if (cheek <= 0)
    return make_error(options.mesh_file.string() +
                      ": not the Lee Perry-Smith layout (no cheek vertices found)");
  const double s = kFaceWidthM / (2 * cheek);

  // Head centre, in mesh units: x midway between the ear centres (mid-sagittal), y at
  // kCentreHeight between ear height and the crown (top of the cranium), z midway between the
  // front and back of the skull at that height.
  const SurfacePoint ear_l = surface_at_uv(m, uv_of_px(kLeftEarPx, kEarPy));
  const SurfacePoint ear_r = surface_at_uv(m, uv_of_px(kRightEarPx, kEarPy));
  double crown = -1e9;
  for (const auto& p : m.positions) crown = std::max(crown, static_cast<double>(p.y()));
  const double cx = 0.5 * (ear_l.p.x() + ear_r.p.x());
  const double ear_y = 0.5 * (ear_l.p.y() + ear_r.p.y());
  const double cy = ear_y + kCentreHeight * (crown - ear_y);
  double zmin = 1e9, zmax = -1e9;
  for (const auto& p : m.positions) {
    if (std::abs(p.y() - cy) < 0.25 && std::abs(p.x() - cx) < 0.5) {
      zmin = std::min(zmin, static_cast<double>(p.z()));
      zmax = std::max(zmax, static_cast<double>(p.z()));
    }
  }
  const Eigen::Vector3d origin(cx, cy, 0.5 * (zmin + zmax));

  for (auto& p : m.positions) p = ((p.cast<double>() - origin) * s).cast<float>();

  HeadModel model;
  model.metres_per_unit = s;
  model.origin_mesh = origin;
  model.mesh_file = options.mesh_file;
  model.texture_file = options.texture_file;

  // Landmarks.
  for (const auto& l : kUvLandmarks) {
    const SurfacePoint sp = surface_at_uv(m, uv_of_px(l.px, l.py));
    model.landmarks.push_back({l.name, sp.p, sp.uv});
  }
  {
    // Nose tip: the most anterior vertex of the face.
    size_t best = 0;
    for (size_t i = 0; i < m.positions.size(); ++i)
      if (std::abs(m.positions[i].x()) < 0.03 && m.positions[i].y() > -0.1 &&
          m.positions[i].z() > m.positions[best].z())
        best = i;
    model.landmarks.push_back(
        {"nose_tip", m.positions[best].cast<double>(), m.uvs[best]});
  }
  {
    // Chin centre (pogonion): the most anterior point of the mid-sagittal profile between 1.5
    // and 5.5 cm below the mouth corners.
    double mouth_y = 0;
    for (const auto& l : model.landmarks)
      if (l.name.find("mouth_corner") != std::string::npos) mouth_y += 0.5 * l.p_head.y();
    double best_z = -1e9, best_y = 0;
    for (double y = mouth_y - 0.055; y <= mouth_y - 0.015; y += 0.0005) {
      auto hit = ray_hit(m, Eigen::Vector3d(0, y, 0.3), -Eigen::Vector3d::UnitZ());
      if (hit && hit->p.z() > best_z) {
        best_z = hit->p.z();
        best_y = y;
      }
    }
    auto hit = ray_hit(m, Eigen::Vector3d(0, best_y, 0.3), -Eigen::Vector3d::UnitZ());
    if (!hit) return make_error(options.mesh_file.string() + ": chin not found on the mesh");
    model.landmarks.push_back({"chin_centre", hit->p, hit->uv});
  }
  // Order as listed in seed 000 §2.3.1.2.
  const std::vector<std::string> order = {
      "left_eye",       "right_eye",       "left_mouth_corner", "right_mouth_corner",
      "upper_lip_top",  "nose_tip",        "chin_centre",       "left_earlobe",
      "right_earlobe",  "left_temple",     "right_temple",      "left_hairline",
      "right_hairline", "left_eyebrow",    "right_eyebrow",     "forehead_centre"};
  std::vector<Landmark> sorted;
  for (const auto& n : order) sorted.push_back(*find_landmark(model, n));
  model.landmarks = sorted;

  // Landmarks for the brain cloud (tools/eval): orbit centres ~12 mm (an eyeball radius)
  // behind the closed eyelids, ears at the ear centres, vertex where the paper's cap marker sat
  // (top-back of the skull, 40 deg behind the crown seen from the head centre).
  auto& el = model.eval_landmarks;
  el.forehead = find_landmark(model, "forehead_centre")->p_head;
  el.orbit_left = find_landmark(model, "left_eye")->p_head - Eigen::Vector3d(0, 0, 0.012);
  el.orbit_right = find_landmark(model, "right_eye")->p_head - Eigen::Vector3d(0, 0, 0.012);
  el.ear_left = (ear_l.p - origin) * s;
  el.ear_right = (ear_r.p - origin) * s;
  {
    const double a = 40.0 * M_PI / 180.0;
    auto hit = ray_hit(m, Eigen::Vector3d::Zero(), Eigen::Vector3d(0, std::cos(a), -std::sin(a)));
    if (!hit) return make_error(options.mesh_file.string() + ": skull vertex not found");
    el.vertex = hit->p;
  }
  const Eigen::Vector3d ear_mid = 0.5 * (el.ear_left + el.ear_right);
  // Jaw hinge (temporomandibular joint): ~1.2 cm in front of and 0.5 cm below the ear centres.
  model.tmj_head = ear_mid + Eigen::Vector3d(0, -0.005, 0.012);
  // Pivot for natural head motion: upper cervical spine, ~ 8 cm below and 1 cm behind the
  // head centre (between the atlanto-occipital joint and C2).
  model.neck_pivot_head = Eigen::Vector3d(0, -0.08, -0.01);

  // Split head (dynamic) and body (static) parts.
  const double chin_y = find_landmark(model, "chin_centre")->p_head.y();
  std::vector<float> w(m.positions.size());
  for (size_t i = 0; i < w.size(); ++i)
    w[i] = static_cast<float>(
        smoothstep(chin_y - kNeckBottom, chin_y - kNeckTop, m.positions[i].y()));
  std::vector<int> head_index(m.positions.size(), -1), body_index(m.positions.size(), -1);
  auto add_vertex = [&](Mesh& dst, std::vector<int>& index, uint32_t i) {
    if (index[i] < 0) {
      index[i] = static_cast<int>(dst.positions.size());
      dst.positions.push_back(m.positions[i]);
      dst.normals.push_back(m.normals[i]);
      dst.uvs.push_back(m.uvs[i]);
      if (&dst == &model.head) model.weight.push_back(w[i]);
    }
    return static_cast<uint32_t>(index[i]);
  };
  for (const auto& t : m.triangles) {
    const bool is_body = w[t[0]] == 0 && w[t[1]] == 0 && w[t[2]] == 0;
    Mesh& dst = is_body ? model.body : model.head;
    auto& idx = is_body ? body_index : head_index;
    dst.triangles.push_back({add_vertex(dst, idx, t[0]), add_vertex(dst, idx, t[1]),
                             add_vertex(dst, idx, t[2])});
  }

  // Albedo: resample, add skin detail, optionally mark the landmarks.
  cv::Mat albedo, source;
  tex->image.convertTo(source, CV_32F, 1.0 / 255.0);
  cv::resize(source, albedo, cv::Size(options.texture_size, options.texture_size), 0, 0,
             cv::INTER_CUBIC);
  if (options.skin_detail > 0) {
    const cv::Mat noise = skin_detail_noise(options.texture_size, options.seed);
    albedo = albedo.mul(1.0 + options.skin_detail * noise);
  }
  if (options.mark_landmarks) {
    for (const auto& l : model.landmarks) {
      const cv::Point c(static_cast<int>(l.uv.x() * static_cast<float>(options.texture_size)),
                        static_cast<int>(l.uv.y() * static_cast<float>(options.texture_size)));
      cv::circle(albedo, c, options.texture_size / 256, cv::Scalar(0.02), cv::FILLED);
    }
  }
  model.texture = Texture::from_albedo(albedo);

  // Facial actions (full amplitude, metres), Gaussian falloff over distance to a centre.
  auto gauss = [](const Eigen::Vector3d& p, const Eigen::Vector3d& c, double sigma) {
    return std::exp(-(p - c).squaredNorm() / (2 * sigma * sigma));
  };
  const Landmark& brow_l = *find_landmark(model, "left_eyebrow");
  const Landmark& brow_r = *find_landmark(model, "right_eyebrow");
  const Landmark& mouth_l = *find_landmark(model, "left_mouth_corner");
  const Landmark& mouth_r = *find_landmark(model, "right_mouth_corner");
  const Landmark& lip = *find_landmark(model, "upper_lip_top");
  const size_t nh = model.head.positions.size();
  model.action_displacement.assign(3, std::vector<Eigen::Vector3f>(nh, Eigen::Vector3f::Zero()));
  for (size_t i = 0; i < nh; ++i) {
    const Eigen::Vector3d p = model.head.positions[i].cast<double>();
    if (p.z() < 0.0) continue;  // face actions only touch the front of the head
    // Eyebrow raise (frontalis): brows and the skin above them slide up by up to 4 mm.
    const double wb = std::max(gauss(p, brow_l.p_head + Eigen::Vector3d(0, 0.008, 0), 0.017),
                               gauss(p, brow_r.p_head + Eigen::Vector3d(0, 0.008, 0), 0.017));
    model.action_displacement[0][i] = Eigen::Vector3f(0, 0.004f, 0.0005f) * static_cast<float>(wb);
    // Smile (zygomaticus): corners of the mouth move up, out and back by up to 5 mm; the
    // cheeks bulge forward by up to 2 mm.
    Eigen::Vector3d ds = Eigen::Vector3d::Zero();
    for (const Landmark* mc : {&mouth_l, &mouth_r}) {
      const double side = mc->p_head.x() > 0 ? 1.0 : -1.0;
      ds += gauss(p, mc->p_head, 0.013) * Eigen::Vector3d(0.0028 * side, 0.0035, -0.0015);
      ds += gauss(p, mc->p_head + Eigen::Vector3d(0.015 * side, 0.022, -0.005), 0.016) *
            Eigen::Vector3d(0.0005 * side, 0.0008, 0.002);
    }
    model.action_displacement[1][i] = ds.cast<float>();
    // Talk: the jaw opens by up to 3 deg about the TMJ axis (chin ~7 mm down); the lower face below the mouth
    // follows (weight from the lip line down), fading out behind the jaw angle.
    const double below = smoothstep(lip.p_head.y() - 0.012, lip.p_head.y() - 0.024, p.y());
    const double front = smoothstep(model.tmj_head.z() - 0.01, model.tmj_head.z() + 0.03, p.z());
    const double neck = smoothstep(lip.p_head.y() - 0.09, lip.p_head.y() - 0.06, p.y());
    const double wt = below * front * neck;
    if (wt > 0) {
      const double ang = 3.0 * M_PI / 180.0;
      const Eigen::Vector3d r = p - model.tmj_head;
      // A positive turn about +x moves the chin (below and in front of the hinge) down and back.
      const Eigen::Vector3d rotated = Eigen::AngleAxisd(ang, Eigen::Vector3d::UnitX()) * r;
      model.action_displacement[2][i] = ((rotated - r) * wt).cast<float>();
    }
  }
  return model;
}

void deform_head(const HeadModel& model, const std::array<float, 3>& amp,
                 std::vector<Eigen::Vector3f>& out) {
  out = model.head.positions;
  for (size_t a = 0; a < 3; ++a) {
    if (amp[a] == 0) continue;
    const auto& d = model.action_displacement[a];
    for (size_t i = 0; i < out.size(); ++i) out[i] += amp[a] * d[i];
  }
}

}  // namespace headtrack::sim
