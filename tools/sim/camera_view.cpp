// Per-camera rendering. The scene is rasterised on a supersampled canvas in ideal pinhole pixels
// that covers the whole distorted image; the distorted image samples the box-filtered canvas
// through a precomputed map (bilinear), so distortion follows CameraModel exactly.
#include "tools/sim/camera_view.hpp"

#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <ctime>
#include <opencv2/imgproc.hpp>

#include "tools/sim/rng.hpp"

namespace headtrack::sim {
namespace {

// Inverse of the standard normal CDF (Acklam's rational approximation, |rel. error| < 1.2e-9).
double inverse_normal_cdf(double p) {
  static const double a[] = {-3.969683028665376e+01, 2.209460984245205e+02, -2.759285104469687e+02,
                             1.383577518672690e+02,  -3.066479806614716e+01, 2.506628277459239e+00};
  static const double b[] = {-5.447609879822406e+01, 1.615858368580409e+02, -1.556989798598866e+02,
                             6.680131188771972e+01,  -1.328068155288572e+01};
  static const double c[] = {-7.784894002430293e-03, -3.223964580411365e-01, -2.400758277161838e+00,
                             -2.549732539343734e+00, 4.374664141464968e+00,  2.938163982698783e+00};
  static const double d[] = {7.784695709041462e-03, 3.224671290700398e-01, 2.445134137142996e+00,
                             3.754408661907416e+00};
  const double lo = 0.02425, hi = 1 - lo;
  if (p < lo) {
    const double q = std::sqrt(-2 * std::log(p));
    return (((((c[0] * q + c[1]) * q + c[2]) * q + c[3]) * q + c[4]) * q + c[5]) /
           ((((d[0] * q + d[1]) * q + d[2]) * q + d[3]) * q + 1);
  }
  if (p > hi) {
    const double q = std::sqrt(-2 * std::log(1 - p));
    return -(((((c[0] * q + c[1]) * q + c[2]) * q + c[3]) * q + c[4]) * q + c[5]) /
           ((((d[0] * q + d[1]) * q + d[2]) * q + d[3]) * q + 1);
  }
  const double q = p - 0.5, r = q * q;
  return (((((a[0] * r + a[1]) * r + a[2]) * r + a[3]) * r + a[4]) * r + a[5]) * q /
         (((((b[0] * r + b[1]) * r + b[2]) * r + b[3]) * r + b[4]) * r + 1);
}

// 2^16 equiprobable standard-normal values: one table lookup per noisy pixel.
const std::array<float, 65536>& gaussian_table() {
  static const std::array<float, 65536> table = [] {
    std::array<float, 65536> t{};
    for (size_t i = 0; i < t.size(); ++i)
      t[i] = static_cast<float>(inverse_normal_cdf((static_cast<double>(i) + 0.5) / 65536.0));
    return t;
  }();
  return table;
}

int floor_div(int a, int b) { return a >= 0 ? a / b : -((-a + b - 1) / b); }

// Stage timers use the thread's CPU time: other processes on a shared machine do not count.
double thread_seconds() {
  timespec ts{};
  ::clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}
double seconds_since(double t0) { return thread_seconds() - t0; }

}  // namespace

Eigen::Vector2d undistort_newton(const CameraModel& cam, const Eigen::Vector2d& xd,
                                 Eigen::Vector2d x) {
  const auto [k1, k2, p1, p2] = cam.distortion;
  for (int it = 0; it < 30; ++it) {
    const double u = x.x(), v = x.y();
    const double r2 = u * u + v * v;
    const double radial = 1 + k1 * r2 + k2 * r2 * r2;
    const double dradial = 2 * k1 + 4 * k2 * r2;  // d(radial)/du = u * dradial, likewise v
    const Eigen::Vector2d f(u * radial + 2 * p1 * u * v + p2 * (r2 + 2 * u * u) - xd.x(),
                            v * radial + p1 * (r2 + 2 * v * v) + 2 * p2 * u * v - xd.y());
    if (f.squaredNorm() < 1e-26) break;
    Eigen::Matrix2d J;
    J(0, 0) = radial + u * dradial * u + 2 * p1 * v + 6 * p2 * u;
    J(0, 1) = u * dradial * v + 2 * p1 * u + 2 * p2 * v;
    J(1, 0) = v * dradial * u + 2 * p1 * u + 2 * p2 * v;
    J(1, 1) = radial + v * dradial * v + 6 * p1 * v + 2 * p2 * u;
    const double det = J(0, 0) * J(1, 1) - J(0, 1) * J(1, 0);
    if (!(std::abs(det) > 1e-12)) return cam.undistort(xd);
    x.x() -= (J(1, 1) * f.x() - J(0, 1) * f.y()) / det;
    x.y() -= (-J(1, 0) * f.x() + J(0, 0) * f.y()) / det;
  }
  if (!x.allFinite() || (cam.distort(x) - xd).norm() > 1e-9) return cam.undistort(xd);
  return x;
}

Result<CameraView> CameraView::create(const CameraModel& cam, int supersample, double vignetting) {
  if (cam.width <= 0 || cam.height <= 0 || !(cam.fu > 0) || !(cam.fv > 0))
    return make_error(cam.name + ": invalid intrinsics (width, height, fu, fv must be positive)");
  if (supersample < 1 || supersample > 4)
    return make_error("supersample must be 1..4, got " + std::to_string(supersample));
  CameraView v;
  v.cam_ = cam;
  v.ss_ = supersample;
  v.vignetting_ = vignetting;
  const Eigen::Isometry3d T_cam_rig = cam.T_rig_cam.inverse();
  v.R_cam_rig_ = T_cam_rig.linear().cast<float>();
  v.t_cam_rig_ = T_cam_rig.translation().cast<float>();

  // Distortion map (ideal pixel of every output pixel), row-wise with warm starts.
  cv::Mat map_x(cam.height, cam.width, CV_32F), map_y(cam.height, cam.width, CV_32F);
  double umin = 1e18, umax = -1e18, vmin = 1e18, vmax = -1e18;
  Eigen::Vector2d row_guess(-cam.cu / cam.fu, -cam.cv / cam.fv);
  for (int y = 0; y < cam.height; ++y) {
    float* mx = map_x.ptr<float>(y);
    float* my = map_y.ptr<float>(y);
    Eigen::Vector2d guess = row_guess;
    for (int x = 0; x < cam.width; ++x) {
      const Eigen::Vector2d xd((x - cam.cu) / cam.fu, (y - cam.cv) / cam.fv);
      const Eigen::Vector2d xn = undistort_newton(cam, xd, x == 0 ? xd : guess);
      guess = xn;
      if (x == 0) row_guess = xn;
      const double ui = cam.fu * xn.x() + cam.cu, vi = cam.fv * xn.y() + cam.cv;
      umin = std::min(umin, ui);
      umax = std::max(umax, ui);
      vmin = std::min(vmin, vi);
      vmax = std::max(vmax, vi);
      mx[x] = static_cast<float>(ui);
      my[x] = static_cast<float>(vi);
    }
  }
  if (!(umax - umin < 4.0 * cam.width) || !(vmax - vmin < 4.0 * cam.height))
    return make_error(cam.name + ": lens distortion too strong to render (the undistorted image "
                                 "would be more than 4x the sensor size)");
  v.u0_ = static_cast<int>(std::floor(umin)) - 3;
  v.v0_ = static_cast<int>(std::floor(vmin)) - 3;
  v.w1_ = static_cast<int>(std::ceil(umax)) + 3 - v.u0_ + 1;
  v.h1_ = static_cast<int>(std::ceil(vmax)) + 3 - v.v0_ + 1;
  map_x -= static_cast<double>(v.u0_);
  map_y -= static_cast<double>(v.v0_);
  // OpenCV's fixed-point maps (1/32 px steps, so at most 1/64 px off) make the per-frame remap
  // fast; the background uses the same maps, so both agree to the bit.
  cv::convertMaps(map_x, map_y, v.map1_, v.map2_, CV_16SC2);

  // Canvas pixel k (supersampled) has its centre at ideal pixel u0 + (k + 0.5) / ss - 0.5, so an
  // ss x ss block average is centred on the 1x canvas pixel.
  const double s = supersample;
  v.hi_.fx = s * cam.fu;
  v.hi_.fy = s * cam.fv;
  v.hi_.cx = s * (cam.cu - v.u0_ + 0.5) - 0.5;
  v.hi_.cy = s * (cam.cv - v.v0_ + 0.5) - 0.5;
  v.hi_.width = v.w1_ * supersample;
  v.hi_.height = v.h1_ * supersample;

  v.vignette_.create(cam.height, cam.width, CV_32F);
  const double rmax2 = std::max({cam.cu * cam.cu + cam.cv * cam.cv,
                                 std::pow(cam.width - 1 - cam.cu, 2) + cam.cv * cam.cv,
                                 cam.cu * cam.cu + std::pow(cam.height - 1 - cam.cv, 2),
                                 std::pow(cam.width - 1 - cam.cu, 2) +
                                     std::pow(cam.height - 1 - cam.cv, 2)});
  for (int y = 0; y < cam.height; ++y) {
    float* g = v.vignette_.ptr<float>(y);
    for (int x = 0; x < cam.width; ++x) {
      const double r2 = ((x - cam.cu) * (x - cam.cu) + (y - cam.cv) * (y - cam.cv)) / rmax2;
      g[x] = static_cast<float>(1.0 - vignetting * r2);
    }
  }
  v.bg_color_hi_ = cv::Mat(v.hi_.height, v.hi_.width, CV_32F, cv::Scalar(0));
  v.bg_invz_hi_ = cv::Mat(v.hi_.height, v.hi_.width, CV_32F, cv::Scalar(0));
  v.bg_1x_ = cv::Mat(v.h1_, v.w1_, CV_32F, cv::Scalar(0));
  v.bg_out_ = cv::Mat(cam.height, cam.width, CV_32F, cv::Scalar(0));
  return v;
}

void CameraView::render_background(const Scene& scene) {
  bg_color_hi_.setTo(0);
  bg_invz_hi_.setTo(0);
  RasterBuffer buf{bg_color_hi_, bg_invz_hi_, 0, 0};
  std::vector<Eigen::Vector3f> p_cam;
  std::vector<float> shade;
  for (const auto& obj : scene.objects) {
    p_cam.resize(obj.mesh.positions.size());
    shade.resize(obj.mesh.positions.size());
    for (size_t i = 0; i < p_cam.size(); ++i) {
      p_cam[i] = R_cam_rig_ * obj.mesh.positions[i] + t_cam_rig_;
      shade[i] = scene.lighting.shade(obj.mesh.normals[i].cast<double>());
    }
    DrawItem item{&p_cam, &shade, &obj.mesh, obj.texture.get(), obj.cull_back_faces};
    rasterize(hi_, item, buf);
  }
  if (ss_ == 1)
    bg_color_hi_.copyTo(bg_1x_);
  else
    cv::resize(bg_color_hi_, bg_1x_, cv::Size(w1_, h1_), 0, 0, cv::INTER_AREA);
  cv::remap(bg_1x_, bg_out_, map1_, map2_, cv::INTER_LINEAR, cv::BORDER_REPLICATE);
  if (vignetting_ > 0) cv::multiply(bg_out_, vignette_, bg_out_);
  static std::atomic<uint64_t> next_id{1};
  bg_id_ = next_id++;
}

HeadPatch CameraView::render_head(const Mesh& head, const Texture& texture,
                                  const std::vector<HeadInstant>& instants,
                                  RenderScratch& sc) const {
  HeadPatch patch;
  if (instants.empty()) return patch;
  const size_t nv = head.positions.size();
  // Bounding box of the head over all instants, in supersampled canvas pixels.
  double bx0 = 1e18, by0 = 1e18, bx1 = -1e18, by1 = -1e18;
  bool behind = false;
  for (const auto& inst : instants) {
    for (size_t i = 0; i < nv; ++i) {
      const Eigen::Vector3f p = R_cam_rig_ * inst.p_rig[i] + t_cam_rig_;
      if (p.z() < hi_.near_z) {
        behind = true;
        continue;
      }
      const double x = hi_.fx * p.x() / p.z() + hi_.cx, y = hi_.fy * p.y() / p.z() + hi_.cy;
      bx0 = std::min(bx0, x);
      bx1 = std::max(bx1, x);
      by0 = std::min(by0, y);
      by1 = std::max(by1, y);
    }
  }
  int x0, y0, x1, y1;
  if (behind) {
    x0 = 0, y0 = 0, x1 = hi_.width, y1 = hi_.height;
  } else {
    if (bx1 < -1 || by1 < -1 || bx0 > hi_.width || by0 > hi_.height) return patch;  // unseen
    const double lim = 1e7;  // keeps the integer conversions below in range
    x0 = floor_div(static_cast<int>(std::floor(std::max(bx0, -lim))) - 2 * ss_, ss_) * ss_;
    y0 = floor_div(static_cast<int>(std::floor(std::max(by0, -lim))) - 2 * ss_, ss_) * ss_;
    x1 = (floor_div(static_cast<int>(std::ceil(std::min(bx1, lim))) + 2 * ss_, ss_) + 1) * ss_;
    y1 = (floor_div(static_cast<int>(std::ceil(std::min(by1, lim))) + 2 * ss_, ss_) + 1) * ss_;
    x0 = std::max(x0, 0), y0 = std::max(y0, 0);
    x1 = std::min(x1, hi_.width), y1 = std::min(y1, hi_.height);
  }
  if (x1 <= x0 || y1 <= y0) return patch;
  const int w = x1 - x0, h = y1 - y0;
  const cv::Rect hi_roi(x0, y0, w, h);
  const cv::Rect r1(x0 / ss_, y0 / ss_, w / ss_, h / ss_);

  // This thread's copy of the 1x canvas: put back the background where the last patch was.
  RenderScratch::Canvas& canvas = sc.canvases[this];
  if (canvas.background_id != bg_id_) {
    bg_1x_.copyTo(canvas.image);
    canvas.background_id = bg_id_;
  } else if (canvas.dirty.area() > 0) {
    bg_1x_(canvas.dirty).copyTo(canvas.image(canvas.dirty));
  }
  canvas.dirty = r1;

  const size_t n = static_cast<size_t>(w) * static_cast<size_t>(h);
  const bool direct = ss_ == 1 && instants.size() == 1;  // draw straight into the canvas
  sc.inv_z.resize(n);
  cv::Mat inv_z(h, w, CV_32F, sc.inv_z.data());
  cv::Mat color;
  if (direct) {
    color = canvas.image(r1);
  } else {
    sc.color.resize(n);
    color = cv::Mat(h, w, CV_32F, sc.color.data());
  }
  cv::Mat accum;
  if (instants.size() > 1) {
    sc.accum.assign(n, 0.0f);
    accum = cv::Mat(h, w, CV_32F, sc.accum.data());
  }
  RasterBuffer buf{color, inv_z, x0, y0};
  sc.p_cam.resize(nv);
  double clock = thread_seconds();
  for (const auto& inst : instants) {
    if (!direct) bg_color_hi_(hi_roi).copyTo(color);
    bg_invz_hi_(hi_roi).copyTo(inv_z);
    for (size_t i = 0; i < nv; ++i) sc.p_cam[i] = R_cam_rig_ * inst.p_rig[i] + t_cam_rig_;
    DrawItem item{&sc.p_cam, &inst.shade, &head, &texture, true};
    rasterize(hi_, item, buf);
    if (instants.size() > 1) accum += color;
  }
  sc.raster_s += seconds_since(clock);
  clock = thread_seconds();
  if (!direct) {
    // Box filter down to the 1x canvas, averaged over the instants.
    const cv::Mat& sum = instants.size() > 1 ? accum : color;
    cv::Mat dst = canvas.image(r1);
    if (ss_ == 1)
      sum.copyTo(dst);
    else
      cv::resize(sum, dst, dst.size(), 0, 0, cv::INTER_AREA);
    if (instants.size() > 1) dst *= 1.0 / static_cast<double>(instants.size());
  }
  sc.filter_s += seconds_since(clock);
  clock = thread_seconds();
  // Output pixels that can see this canvas patch: distort its boundary.
  double ox0 = 1e18, oy0 = 1e18, ox1 = -1e18, oy1 = -1e18;
  auto visit = [&](double cx, double cy) {
    const Eigen::Vector2d xn((cx + u0_ - cam_.cu) / cam_.fu, (cy + v0_ - cam_.cv) / cam_.fv);
    const Eigen::Vector2d xd = cam_.distort(xn);
    const double px = cam_.fu * xd.x() + cam_.cu, py = cam_.fv * xd.y() + cam_.cv;
    ox0 = std::min(ox0, px), ox1 = std::max(ox1, px);
    oy0 = std::min(oy0, py), oy1 = std::max(oy1, py);
  };
  const int steps = 32;
  for (int k = 0; k <= steps; ++k) {
    const double fx = r1.x + (r1.width - 1) * static_cast<double>(k) / steps;
    const double fy = r1.y + (r1.height - 1) * static_cast<double>(k) / steps;
    const double xl = r1.x, xr = r1.x + r1.width - 1, yt = r1.y, yb = r1.y + r1.height - 1;
    visit(fx, yt), visit(fx, yb), visit(xl, fy), visit(xr, fy);
  }
  const int qx0 = std::max(0, static_cast<int>(std::floor(std::max(ox0, -1e7))) - 2);
  const int qy0 = std::max(0, static_cast<int>(std::floor(std::max(oy0, -1e7))) - 2);
  const int qx1 = std::min(cam_.width, static_cast<int>(std::ceil(std::min(ox1, 1e7))) + 3);
  const int qy1 = std::min(cam_.height, static_cast<int>(std::ceil(std::min(oy1, 1e7))) + 3);
  if (qx1 <= qx0 || qy1 <= qy0) return patch;
  patch.out_roi = cv::Rect(qx0, qy0, qx1 - qx0, qy1 - qy0);
  // Pixels of the output box that map outside the patch read the restored background, which is
  // exactly what the cached background image shows there.
  cv::remap(canvas.image, sc.patch, map1_(patch.out_roi), map2_(patch.out_roi), cv::INTER_LINEAR,
            cv::BORDER_REPLICATE);
  if (vignetting_ > 0) cv::multiply(sc.patch, vignette_(patch.out_roi), sc.patch);
  patch.radiance = sc.patch;
  sc.distort_s += seconds_since(clock);
  return patch;
}

cv::Mat CameraView::expose(const HeadPatch& patch, const SensorModel& sensor,
                           uint64_t noise_seed, RenderScratch* scratch) const {
  const double clock = thread_seconds();
  cv::Mat img(cam_.height, cam_.width, CV_8U);
  const auto& table = gaussian_table();
  // Noise sigma per DN level: read noise and photon shot noise added in quadrature.
  std::array<float, 257> sigma{};
  for (int i = 0; i <= 256; ++i) {
    double var = sensor.read_noise_dn * sensor.read_noise_dn;
    if (sensor.electrons_per_dn > 0) var += i / sensor.electrons_per_dn;
    sigma[static_cast<size_t>(i)] = sensor.noise ? static_cast<float>(std::sqrt(var)) : 0.0f;
  }
  Rng rng(noise_seed);
  uint64_t bits = 0;
  int left = 0;
  const float gain = static_cast<float>(sensor.gain_dn);
  // One span of a row: radiance -> DN, noise, rounding.
  auto span = [&](const float* src, uint8_t* out, int count) {
    for (int x = 0; x < count; ++x) {
      float dn = gain * src[x];
      if (sensor.noise) {
        if (left == 0) {
          bits = rng.next();
          left = 4;
        }
        const float g = table[bits & 0xFFFF];
        bits >>= 16;
        --left;
        const int level = std::clamp(static_cast<int>(dn), 0, 256);
        dn += sigma[static_cast<size_t>(level)] * g;
      }
      out[x] = static_cast<uint8_t>(std::clamp(dn, 0.0f, 255.0f) + 0.5f);
    }
  };
  const cv::Rect roi = patch.out_roi;
  for (int y = 0; y < cam_.height; ++y) {
    const float* bg = bg_out_.ptr<float>(y);
    uint8_t* out = img.ptr<uint8_t>(y);
    if (roi.area() > 0 && y >= roi.y && y < roi.y + roi.height) {
      span(bg, out, roi.x);
      span(patch.radiance.ptr<float>(y - roi.y), out + roi.x, roi.width);
      span(bg + roi.x + roi.width, out + roi.x + roi.width, cam_.width - roi.x - roi.width);
    } else {
      span(bg, out, cam_.width);
    }
  }
  if (scratch) scratch->expose_s += seconds_since(clock);
  return img;
}

}  // namespace headtrack::sim
