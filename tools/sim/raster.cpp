// Scanline rasteriser: per-triangle plane equations for 1/Z and attribute/Z, exact row spans.
#include "tools/sim/raster.hpp"

#include <algorithm>
#include <array>
#include <cmath>

namespace headtrack::sim {
namespace {

struct ClipVertex {
  Eigen::Vector3d p;  // camera frame
  double u, v, s;     // texture coordinates and shade
};

struct ScreenVertex {
  double x, y;      // canvas pixels
  double iz;        // 1 / Z
  double uz, vz, sz;  // attributes divided by Z
};

inline ScreenVertex to_screen(const PinholeCanvas& c, const ClipVertex& cv) {
  const double iz = 1.0 / cv.p.z();
  return {c.fx * cv.p.x() * iz + c.cx, c.fy * cv.p.y() * iz + c.cy, iz, cv.u * iz, cv.v * iz,
          cv.s * iz};
}

// Texture view for the inner loop: texel-space lookups without per-pixel scaling; returns the
// raw 0..255 value (the 1/255 is folded into the shade).
struct TexelView {
  const uint8_t* data;
  size_t stride;  // floats per row
  float max_x, max_y;  // last texel coordinate
  int last_x0, last_y0;  // largest valid top-left texel of a 2x2 footprint
  bool mirrored;

  explicit TexelView(const Texture& t)
      : data(t.image.ptr<uint8_t>(0)),
        stride(t.image.step1()),
        max_x(static_cast<float>(t.image.cols - 1)),
        max_y(static_cast<float>(t.image.rows - 1)),
        last_x0(std::max(0, t.image.cols - 2)),
        last_y0(std::max(0, t.image.rows - 2)),
        mirrored(t.mirrored_repeat) {}

  // Folds a texel coordinate into [0, last] by reflecting about the first and last texel
  // centres: continuous across tile borders, so tiling shows no seams.
  static float reflect(float x, float last) {
    const float period = 2 * last;
    x = std::fmod(std::abs(x), period);
    return x > last ? period - x : x;
  }

  // Bilinear at texel coordinates (texel centres at integers), clamped to the edge.
  template <bool kMirrored>
  inline float sample(float tx, float ty) const {
    if constexpr (kMirrored) {
      tx = reflect(tx, max_x);
      ty = reflect(ty, max_y);
    }
    tx = std::clamp(tx, 0.0f, max_x);
    ty = std::clamp(ty, 0.0f, max_y);
    const int x0 = std::min(static_cast<int>(tx), last_x0);
    const int y0 = std::min(static_cast<int>(ty), last_y0);
    const float fx = tx - static_cast<float>(x0), fy = ty - static_cast<float>(y0);
    const uint8_t* r0 = data + static_cast<size_t>(y0) * stride + static_cast<size_t>(x0);
    const uint8_t* r1 = r0 + stride;
    const float a = r0[0], b = r0[1], c = r1[0], d = r1[1];
    const float top = a + fx * (b - a);
    const float bot = c + fx * (d - c);
    return top + fy * (bot - top);
  }
};

// Rasterises one screen-space triangle (either winding) into buf. Texture coordinates are in
// texel units. Row spans and row-start values are computed in double; the per-pixel steps
// along a row are float (errors stay far below a texel or a depth ulp over one row).
template <bool kMirrored>
long draw_triangle(const ScreenVertex& a, const ScreenVertex& b, const ScreenVertex& c,
                   const TexelView& tex, RasterBuffer& buf) {
  const double area = (b.x - a.x) * (c.y - a.y) - (b.y - a.y) * (c.x - a.x);
  if (!(std::abs(area) > 1e-12)) return 0;
  // Pixel-centre bounding box, clipped to the buffer.
  const double min_x = std::min({a.x, b.x, c.x}), max_x = std::max({a.x, b.x, c.x});
  const double min_y = std::min({a.y, b.y, c.y}), max_y = std::max({a.y, b.y, c.y});
  const int x_lo = std::max(buf.ox, static_cast<int>(std::ceil(min_x)));
  const int x_hi = std::min(buf.ox + buf.color.cols - 1, static_cast<int>(std::floor(max_x)));
  const int y_lo = std::max(buf.oy, static_cast<int>(std::ceil(min_y)));
  const int y_hi = std::min(buf.oy + buf.color.rows - 1, static_cast<int>(std::floor(max_y)));
  if (x_lo > x_hi || y_lo > y_hi) return 0;

  // Edge functions oriented so the interior is positive: e_i(x, y) = ex*x + ey*y + e0 >= 0.
  const std::array<const ScreenVertex*, 3> v{&a, &b, &c};
  const double sign = area > 0 ? 1.0 : -1.0;
  std::array<double, 3> ex{}, ey{}, e0{};
  for (size_t i = 0; i < 3; ++i) {
    const ScreenVertex& p = *v[i];
    const ScreenVertex& q = *v[(i + 1) % 3];
    ex[i] = -(q.y - p.y) * sign;
    ey[i] = (q.x - p.x) * sign;
    e0[i] = ((q.y - p.y) * p.x - (q.x - p.x) * p.y) * sign;
  }
  // Plane equations of the interpolated quantities: f(x, y) = fx*x + fy*y + f0, solved from the
  // three vertices (screen-space linear because they are pre-divided by Z).
  const double inv_area = 1.0 / area;
  auto plane = [&](double fa, double fb, double fc, double& gx, double& gy, double& g0) {
    gx = ((fb - fa) * (c.y - a.y) - (fc - fa) * (b.y - a.y)) * inv_area;
    gy = ((fc - fa) * (b.x - a.x) - (fb - fa) * (c.x - a.x)) * inv_area;
    g0 = fa - gx * a.x - gy * a.y;
  };
  double izx, izy, iz0, uzx, uzy, uz0, vzx, vzy, vz0, szx, szy, sz0;
  plane(a.iz, b.iz, c.iz, izx, izy, iz0);
  plane(a.uz, b.uz, c.uz, uzx, uzy, uz0);
  plane(a.vz, b.vz, c.vz, vzx, vzy, vz0);
  plane(a.sz, b.sz, c.sz, szx, szy, sz0);
  const float dizx = static_cast<float>(izx), duzx = static_cast<float>(uzx),
              dvzx = static_cast<float>(vzx), dszx = static_cast<float>(szx);

  // Per edge: the row's crossing is x = -(ey*y + e0) / ex = sy*y + s0; edges with ex > 0 bound the
  // span from the left, ex < 0 from the right, ex == 0 either admit or reject whole rows.
  std::array<double, 3> sy{}, s0{};
  for (size_t i = 0; i < 3; ++i) {
    if (ex[i] != 0) {
      sy[i] = -ey[i] / ex[i];
      s0[i] = -e0[i] / ex[i];
    }
  }
  long written = 0;
  for (int y = y_lo; y <= y_hi; ++y) {
    // Span of pixel centres inside all three edges on this row.
    double span_lo = x_lo, span_hi = x_hi;
    bool empty = false;
    for (size_t i = 0; i < 3; ++i) {
      if (ex[i] > 0) {
        span_lo = std::max(span_lo, sy[i] * y + s0[i]);
      } else if (ex[i] < 0) {
        span_hi = std::min(span_hi, sy[i] * y + s0[i]);
      } else if (ey[i] * y + e0[i] < 0) {
        empty = true;
      }
    }
    if (empty) continue;
    const int xs = static_cast<int>(std::ceil(span_lo));
    const int xe = static_cast<int>(std::floor(span_hi));
    if (xs > xe) continue;
    float* col = buf.color.ptr<float>(y - buf.oy) - buf.ox;
    float* dep = buf.inv_z.ptr<float>(y - buf.oy) - buf.ox;
    float iz = static_cast<float>(izx * xs + izy * y + iz0);
    float uz = static_cast<float>(uzx * xs + uzy * y + uz0);
    float vz = static_cast<float>(vzx * xs + vzy * y + vz0);
    float sz = static_cast<float>(szx * xs + szy * y + sz0);
    for (int x = xs; x <= xe; ++x) {
      if (iz > dep[x]) {
        const float z = 1.0f / iz;
        dep[x] = iz;
        col[x] = sz * z * tex.sample<kMirrored>(uz * z, vz * z);
        ++written;
      }
      iz += dizx;
      uz += duzx;
      vz += dvzx;
      sz += dszx;
    }
  }
  return written;
}

// Clips a triangle against Z >= near (Sutherland-Hodgman); up to 4 vertices remain.
int clip_near(const std::array<ClipVertex, 3>& in, double near_z, std::array<ClipVertex, 4>& out) {
  int n = 0;
  for (size_t i = 0; i < 3; ++i) {
    const ClipVertex& p = in[i];
    const ClipVertex& q = in[(i + 1) % 3];
    const bool p_in = p.p.z() >= near_z, q_in = q.p.z() >= near_z;
    if (p_in) out[static_cast<size_t>(n++)] = p;
    if (p_in != q_in) {
      const double t = (near_z - p.p.z()) / (q.p.z() - p.p.z());
      out[static_cast<size_t>(n++)] = {p.p + t * (q.p - p.p), p.u + t * (q.u - p.u),
                                       p.v + t * (q.v - p.v), p.s + t * (q.s - p.s)};
    }
  }
  return n;
}

}  // namespace

float sample_texture(const Texture& tex, float u, float v) {
  const TexelView view(tex);
  const float tx = u * static_cast<float>(tex.image.cols) - 0.5f;
  const float ty = v * static_cast<float>(tex.image.rows) - 0.5f;
  return (view.mirrored ? view.sample<true>(tx, ty) : view.sample<false>(tx, ty)) / 255.0f;
}

RasterStats rasterize(const PinholeCanvas& canvas, const DrawItem& item, RasterBuffer& buf) {
  RasterStats stats;
  const auto& P = *item.p_cam;
  const auto& S = *item.shade;
  const Mesh& mesh = *item.mesh;
  const size_t nv = P.size();
  const TexelView tex(*item.texture);
  // The per-frame head texture clamps (fast path); tiled background textures reflect.
  auto draw = tex.mirrored ? &draw_triangle<true> : &draw_triangle<false>;
  const double tw = item.texture->image.cols, th = item.texture->image.rows;
  // Texture coordinates in texels (affine in uv, so still perspective-correct).
  auto clip_vertex = [&](size_t i) {
    return ClipVertex{P[i].cast<double>(), mesh.uvs[i].x() * tw - 0.5, mesh.uvs[i].y() * th - 0.5,
                      S[i] / 255.0};
  };
  // Project every vertex once; vertices in front of the near plane take the fast path.
  std::vector<ScreenVertex> sv(nv);
  for (size_t i = 0; i < nv; ++i)
    if (P[i].z() >= canvas.near_z) sv[i] = to_screen(canvas, clip_vertex(i));
  const double bx0 = buf.ox - 1.0, by0 = buf.oy - 1.0;
  const double bx1 = buf.ox + buf.color.cols, by1 = buf.oy + buf.color.rows;
  for (const auto& t : mesh.triangles) {
    const Eigen::Vector3f& p0 = P[t[0]];
    const Eigen::Vector3f& p1 = P[t[1]];
    const Eigen::Vector3f& p2 = P[t[2]];
    if (item.cull_back_faces) {
      // Counter-clockwise front faces: the outward normal must point towards the camera.
      const Eigen::Vector3f n = (p1 - p0).cross(p2 - p0);
      if (n.dot(p0) >= 0) continue;
    }
    const bool all_front =
        p0.z() >= canvas.near_z && p1.z() >= canvas.near_z && p2.z() >= canvas.near_z;
    if (all_front) {
      const ScreenVertex& a = sv[t[0]];
      const ScreenVertex& b = sv[t[1]];
      const ScreenVertex& c = sv[t[2]];
      if (std::max({a.x, b.x, c.x}) < bx0 || std::min({a.x, b.x, c.x}) > bx1 ||
          std::max({a.y, b.y, c.y}) < by0 || std::min({a.y, b.y, c.y}) > by1)
        continue;  // outside the buffer
      const long w = draw(a, b, c, tex, buf);
      stats.pixels_written += w;
      ++stats.triangles_drawn;
      continue;
    }
    if (p0.z() < canvas.near_z && p1.z() < canvas.near_z && p2.z() < canvas.near_z) continue;
    std::array<ClipVertex, 3> in;
    for (size_t k = 0; k < 3; ++k) in[k] = clip_vertex(t[k]);
    std::array<ClipVertex, 4> poly;
    const int n = clip_near(in, canvas.near_z, poly);
    for (int k = 1; k + 1 < n; ++k) {
      const long w = draw(to_screen(canvas, poly[0]),
                                   to_screen(canvas, poly[static_cast<size_t>(k)]),
                                   to_screen(canvas, poly[static_cast<size_t>(k + 1)]),
                                   tex, buf);
      stats.pixels_written += w;
      ++stats.triangles_drawn;
    }
  }
  return stats;
}

}  // namespace headtrack::sim
