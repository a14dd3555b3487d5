// Static scene construction: parametric surfaces with seeded procedural textures. Geometry is
// laid out in the head frame at the reference pose (x left, y superior, z anterior; supine
// subject, so the bed is at -z), then moved into the rig frame.
#include "tools/sim/scene.hpp"

#include <cmath>
#include <functional>
#include <opencv2/imgproc.hpp>
#include <string>

#include "tools/sim/rng.hpp"

namespace headtrack::sim {
namespace {

using SurfaceFn = std::function<Eigen::Vector3d(double s, double t)>;

// Texture tiles per unit of the parameters for a surface of the given size (m) and tile (m).
Eigen::Vector2d tiles(double size_s, double size_t, double tile) {
  return {size_s / tile, size_t / tile};
}

// A (ns x nt)-quad grid over the parameter square [0,1]^2 with uv = (s, t) * uv_scale (textures
// repeat mirrored beyond 1). Faces are wound so their normal is (dP/ds x dP/dt) when flip is
// false.
Mesh make_grid(const SurfaceFn& f, int ns, int nt, const Eigen::Vector2d& uv_scale,
               bool flip = false, const std::function<bool(double, double)>& keep = {}) {
  Mesh m;
  for (int j = 0; j <= nt; ++j) {
    for (int i = 0; i <= ns; ++i) {
      const double s = static_cast<double>(i) / ns, t = static_cast<double>(j) / nt;
      m.positions.push_back(f(s, t).cast<float>());
      m.uvs.emplace_back(static_cast<float>(s * uv_scale.x()), static_cast<float>(t * uv_scale.y()));
    }
  }
  auto idx = [ns](int i, int j) { return static_cast<uint32_t>(j * (ns + 1) + i); };
  for (int j = 0; j < nt; ++j) {
    for (int i = 0; i < ns; ++i) {
      if (keep && !keep((i + 0.5) / ns, (j + 0.5) / nt)) continue;
      const uint32_t a = idx(i, j), b = idx(i + 1, j), c = idx(i + 1, j + 1), d = idx(i, j + 1);
      if (!flip) {
        m.triangles.push_back({a, b, c});
        m.triangles.push_back({a, c, d});
      } else {
        m.triangles.push_back({a, c, b});
        m.triangles.push_back({a, d, c});
      }
    }
  }
  compute_normals(m);
  return m;
}

Mesh make_plane(const Eigen::Vector3d& origin, const Eigen::Vector3d& ds, const Eigen::Vector3d& dt,
                double tile, int n = 8) {
  return make_grid([=](double s, double t) { return origin + s * ds + t * dt; }, n, n,
                   tiles(ds.norm(), dt.norm(), tile));
}

void transform_mesh(Mesh& m, const Eigen::Isometry3d& T) {
  for (auto& p : m.positions) p = (T * p.cast<double>()).cast<float>();
  for (auto& n : m.normals) n = (T.linear() * n.cast<double>()).cast<float>();
}

// Multi-octave value noise in [-0.5, 0.5]-ish, built coarse to fine with pyrUp (cost ~ one
// pass over the final size). Each octave has `falloff` times the amplitude of the coarser one.
cv::Mat octave_noise(Rng& rng, int size, int coarsest, double falloff) {
  auto white = [&](int n) {
    cv::Mat m(n, n, CV_32F);
    for (int y = 0; y < n; ++y) {
      float* r = m.ptr<float>(y);
      for (int x = 0; x < n; ++x) r[x] = static_cast<float>(rng.uniform() - 0.5);
    }
    return m;
  };
  int n = coarsest;
  cv::Mat acc = white(n);
  double amp = 1, total = 1;
  while (n * 2 <= size) {
    cv::pyrUp(acc, acc);
    n *= 2;
    amp *= falloff;
    total += amp;
    cv::scaleAdd(white(n), amp, acc, acc);
  }
  if (n != size) cv::resize(acc, acc, cv::Size(size, size), 0, 0, cv::INTER_LINEAR);
  return acc * (1.0 / total);
}

std::string random_label(Rng& rng) {
  static const char* kWords[] = {"PET", "CT", "MR", "SCAN", "HEAD", "COIL", "CH", "REF",
                                 "0.5T", "LOT", "S/N", "ISO", "RF", "+", "A1", "B7", "TX"};
  std::string s = kWords[rng.uniform_int(0, 16)];
  s += '-';  // (two appends: GCC 12 -O3 warns falsely on "-" + std::string)
  s += std::to_string(rng.uniform_int(10, 9999));
  return s;
}

}  // namespace

float Lighting::shade(const Eigen::Vector3d& n_rig) const {
  double s = ambient;
  for (size_t k = 0; k < to_light.size(); ++k) s += intensity[k] * std::max(0.0, n_rig.dot(to_light[k]));
  return static_cast<float>(s);
}

std::shared_ptr<Texture> procedural_texture(uint64_t seed, int size, double mean, double contrast,
                                            int style) {
  Rng rng(stream_seed(seed, 0x7e47, static_cast<uint64_t>(style)));
  // Base: multi-octave value noise (blotches at every scale give SIFT blobs at every octave).
  cv::Mat img = octave_noise(rng, size, 4, 0.75);
  img *= 2.0;
  auto rnd_pt = [&] { return cv::Point(rng.uniform_int(0, size - 1), rng.uniform_int(0, size - 1)); };
  auto rnd_val = [&] { return cv::Scalar(rng.uniform(-0.6, 0.6)); };
  switch (style) {
    case 0:  // foam: dense speckle of soft dots
      for (int i = 0; i < size * size / 120; ++i)
        cv::circle(img, rnd_pt(), rng.uniform_int(1, 4), rnd_val(), cv::FILLED, cv::LINE_AA);
      break;
    case 1:  // fabric: weave lines plus stains and folds
      for (int y = 0; y < size; y += 6)
        cv::line(img, {0, y}, {size - 1, y}, cv::Scalar(-0.08), 1, cv::LINE_AA);
      for (int x = 0; x < size; x += 6)
        cv::line(img, {x, 0}, {x, size - 1}, cv::Scalar(0.06), 1, cv::LINE_AA);
      for (int i = 0; i < 60; ++i)
        cv::ellipse(img, rnd_pt(), cv::Size(rng.uniform_int(5, 40), rng.uniform_int(3, 20)),
                    rng.uniform(0, 180), 0, 360, rnd_val(), cv::FILLED, cv::LINE_AA);
      break;
    case 2:  // panels: rectangles, labels, screws
    case 4:  // coil plastic: the same vocabulary, more labels and holes
      for (int i = 0; i < (style == 2 ? 40 : 25); ++i) {
        const cv::Point a = rnd_pt();
        const cv::Point b = a + cv::Point(rng.uniform_int(20, size / 4), rng.uniform_int(20, size / 4));
        cv::rectangle(img, a, b, rnd_val(), rng.uniform() < 0.5 ? cv::FILLED : 2, cv::LINE_AA);
      }
      for (int i = 0; i < (style == 2 ? 40 : 60); ++i)
        cv::putText(img, random_label(rng), rnd_pt(), cv::FONT_HERSHEY_SIMPLEX,
                    rng.uniform(0.6, 2.0), cv::Scalar(rng.uniform() < 0.5 ? -0.7 : 0.7),
                    rng.uniform_int(1, 3), cv::LINE_AA);
      for (int i = 0; i < 120; ++i)
        cv::circle(img, rnd_pt(), rng.uniform_int(3, 9), rnd_val(), cv::FILLED, cv::LINE_AA);
      break;
    default:  // tiles with grout, scuffs
      for (int y = 0; y < size; y += size / 8)
        cv::line(img, {0, y}, {size - 1, y}, cv::Scalar(-0.5), 3, cv::LINE_AA);
      for (int x = 0; x < size; x += size / 8)
        cv::line(img, {x, 0}, {x, size - 1}, cv::Scalar(-0.5), 3, cv::LINE_AA);
      for (int i = 0; i < 200; ++i)
        cv::line(img, rnd_pt(), rnd_pt() + cv::Point(rng.uniform_int(-30, 30), rng.uniform_int(-30, 30)),
                 rnd_val(), 1, cv::LINE_AA);
      break;
  }
  cv::GaussianBlur(img, img, cv::Size(0, 0), 0.7);
  img.convertTo(img, CV_32F, contrast, mean);
  cv::max(img, 0.02, img);
  auto tex = std::make_shared<Texture>(Texture::from_albedo(img));
  tex->mirrored_repeat = true;
  return tex;
}

Scene build_scene(const HeadModel& head, const SceneOptions& o) {
  Scene scene;
  const uint64_t seed = stream_seed(o.seed, 0x5ce7e);
  // Head-frame reference quantities.
  double back_z = 0, crown_y = 0, chin_y = 0;
  for (const auto& p : head.head.positions) {
    back_z = std::min(back_z, static_cast<double>(p.z()));
    crown_y = std::max(crown_y, static_cast<double>(p.y()));
  }
  chin_y = find_landmark(head, "chin_centre")->p_head.y();
  const double bed_z = back_z - 0.03;  // the headrest foam under the occiput is 3 cm thick

  auto add = [&](std::string name, Mesh mesh, std::shared_ptr<const Texture> tex, bool cull) {
    transform_mesh(mesh, o.T_rig_head_ref);
    scene.objects.push_back({std::move(name), std::move(mesh), std::move(tex), cull});
  };

  // The scan's shoulders and chest: static skin below the neck blend.
  if (o.include_body) {
    auto skin = std::make_shared<Texture>(head.texture);
    add("body", head.body, skin, true);
  }
  // Headrest: a foam cradle (cylinder segment along y) under and beside the back of the head.
  {
    const double r = 0.115, axis_z = back_z - 0.008 + r;
    const double a0 = -70 * M_PI / 180, a1 = 70 * M_PI / 180;
    Mesh m = make_grid(
        [=](double s, double t) {
          const double a = a0 + s * (a1 - a0);
          return Eigen::Vector3d(r * std::sin(a), chin_y - 0.01 + t * (crown_y + 0.09 - chin_y),
                                 axis_z - r * std::cos(a));
        },
        48, 24, tiles(r * (a1 - a0), crown_y + 0.09 - chin_y, 0.20));
    add("headrest", m, procedural_texture(seed, 1024, 0.45, 0.5, 0), false);
  }
  // Bed: the patient pallet under the body and headrest.
  add("bed",
      make_plane(Eigen::Vector3d(-0.30, -1.6, bed_z), Eigen::Vector3d(0.6, 0, 0),
                 Eigen::Vector3d(0, 2.0, 0), 0.35),
      procedural_texture(seed + 1, 1024, 0.35, 0.5, 1), true);
  // Gown over the chest: half an elliptic cylinder along y, up to the bust's lower chest.
  {
    double top_y = -1e9;
    for (const auto& p : head.body.positions) top_y = std::max(top_y, static_cast<double>(p.y()));
    double bottom_y = 1e9;
    for (const auto& p : head.body.positions) bottom_y = std::min(bottom_y, static_cast<double>(p.y()));
    const double y_top = bottom_y + 0.06, y_end = -1.3;
    Mesh m = make_grid(
        [=](double s, double t) {
          const double a = M_PI * s;  // 0 .. pi over the top
          return Eigen::Vector3d(0.215 * std::cos(a), y_end + t * (y_top - y_end),
                                 bed_z + 0.19 * std::sin(a));
        },
        40, 60, tiles(M_PI * 0.2, y_top - y_end, 0.30), true);
    add("gown", m, procedural_texture(seed + 2, 1024, 0.55, 0.55, 1), true);
    // Collar: a rolled towel around the gown's neckline.
    Mesh c = make_grid(
        [=](double s, double t) {
          const double a = M_PI * s, b = 2 * M_PI * t;
          const Eigen::Vector3d centre(0.215 * std::cos(a), y_top, bed_z + 0.19 * std::sin(a));
          const Eigen::Vector3d out(std::cos(a) / 0.215, 0, std::sin(a) / 0.19);
          const Eigen::Vector3d radial = out.normalized();
          return Eigen::Vector3d(centre + 0.022 * (std::cos(b) * radial +
                                                   std::sin(b) * Eigen::Vector3d::UnitY()));
        },
        40, 12, tiles(M_PI * 0.2, 2 * M_PI * 0.022, 0.12), true);
    add("collar", c, procedural_texture(seed + 3, 1024, 0.7, 0.4, 1), true);
  }
  // Room: floor under the bed, the gantry face beyond the crown, side walls, ceiling.
  const double floor_z = bed_z - 0.7;
  add("floor",
      make_plane(Eigen::Vector3d(-2, -3, floor_z), Eigen::Vector3d(4, 0, 0), Eigen::Vector3d(0, 4, 0), 0.8),
      procedural_texture(seed + 4, 1024, 0.4, 0.6, 3), true);
  {
    // The plane's v runs up (+z) and the cameras look up at it: flip so its labels read upright.
    auto tex = procedural_texture(seed + 5, 1024, 0.6, 0.6, 2);
    cv::flip(tex->image, tex->image, 0);
    add("gantry",
        make_plane(Eigen::Vector3d(-2, crown_y + 0.30, floor_z), Eigen::Vector3d(4, 0, 0),
                   Eigen::Vector3d(0, 0, 3.5), 0.7),
        tex, true);
  }
  add("wall_left",
      make_plane(Eigen::Vector3d(1.5, -3, floor_z), Eigen::Vector3d(0, 0, 3.5), Eigen::Vector3d(0, 4, 0), 1.0),
      procedural_texture(seed + 6, 1024, 0.5, 0.6, 2), true);
  add("wall_right",
      make_plane(Eigen::Vector3d(-1.5, -3, floor_z), Eigen::Vector3d(0, 4, 0), Eigen::Vector3d(0, 0, 3.5), 1.0),
      procedural_texture(seed + 7, 1024, 0.5, 0.6, 2), true);
  add("ceiling",
      make_plane(Eigen::Vector3d(-2, -3, floor_z + 3.5), Eigen::Vector3d(0, 4, 0), Eigen::Vector3d(4, 0, 0), 1.0),
      procedural_texture(seed + 8, 512, 0.7, 0.3, 3), true);
  add("wall_feet",
      make_plane(Eigen::Vector3d(-2, -3, floor_z), Eigen::Vector3d(0, 0, 3.5), Eigen::Vector3d(4, 0, 0), 1.0),
      procedural_texture(seed + 9, 512, 0.5, 0.5, 2), true);

  if (o.kind == SceneKind::kMriCoil) {
    // Head coil: a shell of radius coil_radius around the head's long axis over the front of the
    // head, with a rectangular channel opening in front of the forehead (seed 001 §2.B, fig. 2).
    const double r = o.coil_radius;
    const double a0 = -100 * M_PI / 180, a1 = 100 * M_PI / 180;
    const double y0 = chin_y - 0.06, y1 = crown_y + 0.04;
    const Eigen::Vector3d wc = o.window_centre_head;
    const double wa = std::atan2(wc.x(), wc.z());
    const double half_a = o.window_half_width / r;
    // Tessellate so the window edges fall on grid lines: 2 deg and 4 mm cells, window aligned.
    const int ns = 200, nt = static_cast<int>((y1 - y0) / 0.004);
    Mesh shell = make_grid(
        [=](double s, double t) {
          const double a = a0 + s * (a1 - a0);
          return Eigen::Vector3d(r * std::sin(a), y0 + t * (y1 - y0), r * std::cos(a));
        },
        ns, nt, tiles(r * (a1 - a0), y1 - y0, 0.10), false, [=](double s, double t) {
          const double a = a0 + s * (a1 - a0), y = y0 + t * (y1 - y0);
          return !(std::abs(a - wa) < half_a && std::abs(y - wc.y()) < o.window_half_height);
        });
    add("coil", shell, procedural_texture(seed + 10, 1024, 0.75, 0.45, 4), false);
    // Bore: cylinder of 30 cm radius around everything.
    Mesh bore = make_grid(
        [=](double s, double t) {
          const double a = 2 * M_PI * s;
          return Eigen::Vector3d(0.30 * std::sin(a), -1.5 + 3.0 * t, 0.30 * std::cos(a));
        },
        72, 30, tiles(2 * M_PI * 0.30, 3.0, 0.5), true);
    add("bore", bore, procedural_texture(seed + 11, 1024, 0.65, 0.4, 2), false);
  }
  scene.lighting = Lighting{};
  if (o.kind == SceneKind::kPet) {
    scene.lighting.ambient = 0.28;
    scene.lighting.to_light = {Eigen::Vector3d(0.25, -0.35, 1.0).normalized(),
                               Eigen::Vector3d(-0.7, 0.2, 0.5).normalized()};
    scene.lighting.intensity = {0.62, 0.22};
  } else {
    scene.lighting.ambient = 0.32;
    scene.lighting.to_light = {Eigen::Vector3d(0.0, 0.35, 1.0).normalized(),
                               Eigen::Vector3d(0.5, -0.2, 0.8).normalized()};
    scene.lighting.intensity = {0.55, 0.2};
  }
  // Lights are fixed in the rig frame; the vectors above are for the reference head frame.
  for (auto& l : scene.lighting.to_light) l = o.T_rig_head_ref.linear() * l;
  return scene;
}

}  // namespace headtrack::sim
