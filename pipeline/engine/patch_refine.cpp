// Template alignment for keypoint refinement (see patch_refine.hpp): inverse-compositional
// Lucas-Kanade (Baker & Matthews 2004) on a translation, with each sample window normalised to
// zero mean and unit variance so exposure changes between frames do not bias it.
#include "pipeline/engine/patch_refine.hpp"

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>

namespace headtrack {

void extract_patches(const cv::Mat& gray, const std::vector<cv::Point2f>& points,
                     const PatchGeometry& g, cv::Mat& out) {
  const int P = g.patch_size();
  out.create(static_cast<int>(points.size()), P * P, CV_8U);
  if (points.empty()) return;
  cv::Mat blurred;  // never into `gray`: the caller's image stays as it was
  if (g.blur_sigma > 0) cv::GaussianBlur(gray, blurred, cv::Size(), g.blur_sigma);
  const cv::Mat& src = g.blur_sigma > 0 ? blurred : gray;
  const float half = 0.5f * static_cast<float>(P) + 1.0f;
  for (size_t i = 0; i < points.size(); ++i) {
    const cv::Point2f p = points[i];
    cv::Mat dst(P, P, CV_8U, out.ptr(static_cast<int>(i)));
    if (p.x < half || p.y < half || p.x > float(src.cols) - half || p.y > float(src.rows) - half) {
      dst.setTo(0);  // replicated border pixels would look like texture
      continue;
    }
    cv::getRectSubPix(src, cv::Size(P, P), p, dst, CV_8U);
  }
}

void extract_warped_patch(const cv::Mat& gray, const Eigen::Vector2d& centre, const Eigen::Matrix2d& A,
                          const PatchGeometry& g, uint8_t* out) {
  const int P = g.patch_size();
  const double c = 0.5 * (P - 1);
  // The patch's corners bound where it samples; one pixel more for the bilinear neighbours.
  double reach_x = 0, reach_y = 0;
  for (const double sx : {-c, c})
    for (const double sy : {-c, c}) {
      const Eigen::Vector2d v = A * Eigen::Vector2d(sx, sy);
      reach_x = std::max(reach_x, std::abs(v.x()));
      reach_y = std::max(reach_y, std::abs(v.y()));
    }
  if (centre.x() - reach_x < 1 || centre.y() - reach_y < 1 || centre.x() + reach_x > gray.cols - 2 ||
      centre.y() + reach_y > gray.rows - 2 || !A.allFinite()) {
    std::fill(out, out + P * P, uint8_t{0});
    return;
  }
  for (int y = 0; y < P; ++y)
    for (int x = 0; x < P; ++x) {
      const Eigen::Vector2d p = centre + A * Eigen::Vector2d(x - c, y - c);
      const int x0 = static_cast<int>(std::floor(p.x())), y0 = static_cast<int>(std::floor(p.y()));
      const double fx = p.x() - x0, fy = p.y() - y0;
      const uint8_t* r0 = gray.ptr<uint8_t>(y0) + x0;
      const uint8_t* r1 = gray.ptr<uint8_t>(y0 + 1) + x0;
      const double v = (1 - fy) * ((1 - fx) * r0[0] + fx * r0[1]) + fy * ((1 - fx) * r1[0] + fx * r1[1]);
      out[y * P + x] = static_cast<uint8_t>(std::clamp(std::lround(v), 0L, 255L));
    }
}

std::vector<float> template_of(const uint8_t* patch_row, const PatchGeometry& g) {
  const int P = g.patch_size(), T = g.template_size(), o = g.search_px;
  std::vector<float> t(size_t(T) * T);
  for (int y = 0; y < T; ++y)
    for (int x = 0; x < T; ++x) t[size_t(y * T + x)] = patch_row[(y + o) * P + (x + o)];
  return t;
}

bool normalise(std::vector<float>& v) {
  double mean = 0;
  for (float x : v) mean += x;
  mean /= double(v.size());
  double var = 0;
  for (float x : v) var += (x - mean) * (x - mean);
  var /= double(v.size());
  if (var < 0.25) return false;  // under half a grey level of contrast
  const float inv = static_cast<float>(1.0 / std::sqrt(var)), m = static_cast<float>(mean);
  for (float& x : v) x = (x - m) * inv;
  return true;
}

namespace {
// Removes the least-squares plane a + b x + c y from a square window (row-major, `side` pixels
// a side). On a square grid the centred x and y are orthogonal to each other and to the
// constant, so the three projections are independent.
void remove_ramp(float* v, int side) {
  const double c = 0.5 * (side - 1);
  double mean = 0, sx = 0, sy = 0;
  for (int y = 0; y < side; ++y)
    for (int x = 0; x < side; ++x) {
      const double f = v[y * side + x];
      mean += f;
      sx += f * (x - c);
      sy += f * (y - c);
    }
  // Sum of (x - c)^2 over the window: side rows of side (side^2 - 1) / 12 (exact in doubles).
  const double s = double(side), xx = s * s * (s * s - 1) / 12;
  mean /= s * s;
  const double bx = sx / xx, by = sy / xx;
  for (int y = 0; y < side; ++y)
    for (int x = 0; x < side; ++x)
      v[y * side + x] = static_cast<float>(v[y * side + x] - mean - bx * (x - c) - by * (y - c));
}
}  // namespace

PatchAlignment align_template(const float* templ, const uint8_t* patch, const PatchGeometry& g,
                              double min_zncc, double max_sigma_px) {
  PatchAlignment result;
  const int T = g.template_size(), P = g.patch_size();
  // The error is summed over the template's interior, where central differences exist.
  const int n_side = T - 2, n = n_side * n_side;
  const size_t count = static_cast<size_t>(n);
  std::vector<float> t(count), gx(count), gy(count);
  {
    std::vector<float> full(size_t(T) * T);
    for (int k = 0; k < T * T; ++k) full[size_t(k)] = templ[k];
    if (!normalise(full)) return result;
    for (int y = 0; y < n_side; ++y)
      for (int x = 0; x < n_side; ++x) {
        const int k = y * n_side + x, c = (y + 1) * T + (x + 1);
        t[size_t(k)] = full[size_t(c)];
        gx[size_t(k)] = 0.5f * (full[size_t(c + 1)] - full[size_t(c - 1)]);
        gy[size_t(k)] = 0.5f * (full[size_t(c + T)] - full[size_t(c - T)]);
      }
    // The interior itself at zero mean (and ramp) and unit variance, as the samples will be. The
    // gradients lose their ramp too: the residual lives where the projection keeps it.
    if (g.illumination_ramp) {
      remove_ramp(t.data(), n_side);
      remove_ramp(gx.data(), n_side);
      remove_ramp(gy.data(), n_side);
    }
    double m = 0, v = 0;
    for (float x : t) m += x;
    m /= n;
    for (float x : t) v += (x - m) * (x - m);
    const double sd = std::sqrt(v / n);
    if (sd < 1e-6) return result;
    for (int k = 0; k < n; ++k) {
      t[size_t(k)] = static_cast<float>((t[size_t(k)] - m) / sd);
      gx[size_t(k)] = static_cast<float>(gx[size_t(k)] / sd);
      gy[size_t(k)] = static_cast<float>(gy[size_t(k)] / sd);
    }
  }
  double hxx = 0, hxy = 0, hyy = 0;
  for (int k = 0; k < n; ++k) {
    hxx += double(gx[size_t(k)]) * gx[size_t(k)];
    hxy += double(gx[size_t(k)]) * gy[size_t(k)];
    hyy += double(gy[size_t(k)]) * gy[size_t(k)];
  }
  const double det = hxx * hyy - hxy * hxy;
  // Both directions must be constrained: an edge slides along itself.
  const double tr = hxx + hyy, min_eig = 0.5 * (tr - std::sqrt(std::max(0.0, tr * tr - 4 * det)));
  result.failure = PatchAlignment::Failure::ill_posed;
  if (min_eig < 1e-3 * n) return result;

  const double centre = 0.5 * (P - 1);
  const double first = centre - 0.5 * (n_side - 1);  // patch coordinate of the interior's (0, 0)
  Eigen::Vector2d d = Eigen::Vector2d::Zero();
  std::vector<float> s(count);
  // The offset is the same for every pixel, so are the bilinear weights: one floor per call.
  auto sample = [&](const Eigen::Vector2d& off) {
    const double px = first + off.x(), py = first + off.y();
    const int x0 = static_cast<int>(std::floor(px)), y0 = static_cast<int>(std::floor(py));
    const float fx = static_cast<float>(px - x0), fy = static_cast<float>(py - y0);
    const float w00 = (1 - fx) * (1 - fy), w01 = fx * (1 - fy), w10 = (1 - fx) * fy, w11 = fx * fy;
    for (int y = 0; y < n_side; ++y) {
      const uint8_t* r0 = patch + (y0 + y) * P + x0;
      const uint8_t* r1 = r0 + P;
      float* out = &s[size_t(y * n_side)];
      for (int x = 0; x < n_side; ++x)
        out[x] = w00 * r0[x] + w01 * r0[x + 1] + w10 * r1[x] + w11 * r1[x + 1];
    }
    if (g.illumination_ramp) remove_ramp(s.data(), n_side);
    return normalise(s);
  };
  const double limit = g.search_px - 0.5;
  double last_step2 = 1e9;
  for (int it = 0; it < 30 && last_step2 > 1e-6; ++it) {
    if (!sample(d)) return result;
    result.failure = PatchAlignment::Failure::diverged;
    double bx = 0, by = 0;
    for (int k = 0; k < n; ++k) {
      const double e = double(s[size_t(k)]) - t[size_t(k)];
      bx += gx[size_t(k)] * e;
      by += gy[size_t(k)] * e;
    }
    const Eigen::Vector2d step((hyy * bx - hxy * by) / det, (hxx * by - hxy * bx) / det);
    d -= step;
    if (std::abs(d.x()) > limit || std::abs(d.y()) > limit) return result;
    last_step2 = step.squaredNorm();
  }
  // Steps of 0.001 px end it; bilinear kinks at pixel crossings can keep it dithering by up to
  // 0.01 px, which is still converged.
  const bool converged = last_step2 < 1e-4;
  result.failure = PatchAlignment::Failure::no_convergence;
  if (!converged || !sample(d)) return result;
  double dot = 0, e2 = 0;
  for (int k = 0; k < n; ++k) {
    dot += double(s[size_t(k)]) * t[size_t(k)];
    e2 += (double(s[size_t(k)]) - t[size_t(k)]) * (double(s[size_t(k)]) - t[size_t(k)]);
  }
  result.zncc = dot / n;
  // Gauss-Newton covariance: residual variance times H^-1; its largest eigenvalue is 1/min_eig.
  // On faint texture much of the template's gradient energy is its own sensor noise, which
  // does not locate anything: the residual gives that noise (e2 ~ 2 n s^2 with s^2 the noise
  // variance per image in the normalised units), central differences carry s^2 / 2 of it per
  // pixel and axis, so e2 / 4 of each diagonal of H is noise. Without that correction the
  // prediction for 2 DN of texture under 2.7 DN of noise was 0.14 px against 0.57 px measured;
  // with it 0.33 px (tests/engine/test_patch_refine.cpp).
  const double signal_eig = min_eig - 0.25 * e2;
  if (signal_eig <= 1e-3 * n) {
    result.failure = PatchAlignment::Failure::low_correlation;
    return result;
  }
  result.sigma_px = std::sqrt(e2 / std::max(1, n - 2) / signal_eig);
  result.offset = d;
  result.ok = result.zncc >= min_zncc && result.sigma_px <= max_sigma_px;
  result.failure = result.ok ? PatchAlignment::Failure::none : PatchAlignment::Failure::low_correlation;
  return result;
}

}  // namespace headtrack
