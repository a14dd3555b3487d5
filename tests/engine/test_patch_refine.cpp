// Template alignment (pipeline/engine/patch_refine.hpp): recovers known sub-pixel shifts of a
// low-contrast texture, is more precise than the sensor noise would let a detection be, and
// refuses what it cannot align (flat patches, a different texture, shifts beyond its window).
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>
#include <random>

#include "pipeline/engine/patch_refine.hpp"

namespace headtrack {
namespace {

// Skin-like texture that can be moved by any sub-pixel amount exactly: a sum of random
// sinusoids (wavelengths 4-16 px) of `contrast_dn` standard deviation around grey 128, rendered
// shifted by (dx, dy) with Gaussian sensor noise, as 8-bit.
struct Texture {
  std::vector<double> kx, ky, phase;
  explicit Texture(uint32_t seed) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> wavelength(4.0, 16.0), angle(0, 2 * M_PI);
    for (int i = 0; i < 40; ++i) {
      const double k = 2 * M_PI / wavelength(rng), th = angle(rng);
      kx.push_back(k * std::cos(th));
      ky.push_back(k * std::sin(th));
      phase.push_back(angle(rng));
    }
  }
  cv::Mat render(double dx, double dy, double contrast_dn, double noise_dn = 0, uint32_t noise_seed = 0) const {
    return render_warped(Eigen::Matrix2d::Identity(), {64, 64}, {dx, dy}, contrast_dn, noise_dn, noise_seed);
  }
  // The texture seen through an affine map about `centre`: pixel centre + d + A v shows what the
  // unwarped texture has at centre + v (a surface patch turned, foreshortened and moved).
  cv::Mat render_warped(const Eigen::Matrix2d& A, const Eigen::Vector2d& centre, const Eigen::Vector2d& d,
                        double contrast_dn, double noise_dn = 0, uint32_t noise_seed = 0) const {
    cv::Mat m(128, 128, CV_32F);
    const double amplitude = contrast_dn * std::sqrt(2.0 / double(kx.size()));
    const Eigen::Matrix2d A_inv = A.inverse();
    for (int y = 0; y < m.rows; ++y)
      for (int x = 0; x < m.cols; ++x) {
        const Eigen::Vector2d u = centre + A_inv * (Eigen::Vector2d(x, y) - centre - d);
        double v = 0;
        for (size_t i = 0; i < kx.size(); ++i) v += std::sin(kx[i] * u.x() + ky[i] * u.y() + phase[i]);
        m.at<float>(y, x) = static_cast<float>(128 + amplitude * v);
      }
    if (noise_dn > 0) {
      cv::Mat n(m.size(), CV_32F);
      cv::RNG rng(noise_seed);
      rng.fill(n, cv::RNG::NORMAL, 0, noise_dn);
      m += n;
    }
    cv::Mat u8;
    m.convertTo(u8, CV_8U);
    return u8;
  }
};

PatchAlignment align(const cv::Mat& ref, const cv::Mat& cur, cv::Point2f at, const PatchGeometry& g,
                     double min_zncc = 0.5, double max_sigma = 0.3) {
  cv::Mat ref_patch, cur_patch;
  extract_patches(ref, {at}, g, ref_patch);
  extract_patches(cur, {at}, g, cur_patch);
  const auto templ = template_of(ref_patch.ptr(0), g);
  return align_template(templ.data(), cur_patch.ptr(0), g, min_zncc, max_sigma);
}

TEST(PatchRefine, RecoversSubPixelShiftsOfLowContrastTexture) {
  const PatchGeometry g;  // 15 x 15 template, +-3 px
  const Texture tex(1);
  const cv::Mat ref = tex.render(0, 0, 8.0);
  for (const auto& [dx, dy] : std::vector<std::pair<double, double>>{{0.3, -0.2}, {1.7, 0.4}, {-2.2, -1.1}, {0, 0}}) {
    const cv::Mat cur = tex.render(dx, dy, 8.0);
    const PatchAlignment a = align(ref, cur, {64.3f, 63.6f}, g);
    ASSERT_TRUE(a.ok) << dx << "," << dy << " failure " << int(a.failure);
    // Bilinear resampling of 8-bit pixels leaves a few hundredths of a pixel.
    EXPECT_NEAR(a.offset.x(), dx, 0.05) << dy;
    EXPECT_NEAR(a.offset.y(), dy, 0.05) << dx;
    EXPECT_GT(a.zncc, 0.95);
  }
}

// Aligns noisy renders of the same texture shifted by (0.5, -0.25) px, both template and patch
// with fresh noise, as in tracking: the RMS error per axis and the RMS predicted sigma of the
// alignments accepted.
struct NoisyTrials {
  double rms = 0, predicted = 0;
  int aligned = 0;
};
NoisyTrials noisy_trials(const Texture& tex, double contrast_dn, int trials, uint32_t seed,
                         double min_zncc = 0.5, double max_sigma = 0.3) {
  const PatchGeometry g;
  const Eigen::Vector2d shift(0.5, -0.25);
  double sum2 = 0, predicted2 = 0;
  NoisyTrials out;
  for (int trial = 0; trial < trials; ++trial) {
    const cv::Mat ref = tex.render(0, 0, contrast_dn, 2.7, seed + uint32_t(trial));
    const cv::Mat cur = tex.render(shift.x(), shift.y(), contrast_dn, 2.7, seed + 100 + uint32_t(trial));
    const PatchAlignment a = align(ref, cur, {64.f, 64.f}, g, min_zncc, max_sigma);
    if (!a.ok) continue;
    sum2 += (a.offset - shift).squaredNorm() / 2;
    predicted2 += a.sigma_px * a.sigma_px;
    ++out.aligned;
  }
  if (out.aligned > 0) {
    out.rms = std::sqrt(sum2 / out.aligned);
    out.predicted = std::sqrt(predicted2 / out.aligned);
  }
  return out;
}

TEST(PatchRefine, NoiseCostsAFractionOfAPixelAndTheUncertaintyIsPredicted) {
  // 6 DN of texture under the simulator's sensor noise (about 2.7 DN at mid grey).
  const NoisyTrials t = noisy_trials(Texture(2), 6.0, 40, 100);
  ASSERT_GE(t.aligned, 36);
  EXPECT_LT(t.rms, 0.2);  // the detector's own positions scatter by ~0.5-1 px on such texture
  // sigma_px (larger axis, from the residual) tracks the error within a factor of 2-3: the
  // interpolation correlates neighbouring residuals, so it reads low.
  EXPECT_GT(t.predicted, 0.4 * t.rms);
  EXPECT_LT(t.predicted, 3.0 * t.rms);
  std::printf("noisy alignment: %.3f px rms per axis, predicted %.3f px (%d trials)\n", t.rms, t.predicted,
              t.aligned);
}

TEST(PatchRefine, FaintTextureUnderNoiseIsNotTrustedMoreThanItDeserves) {
  // 2 DN of texture under 2.7 DN of noise (mri2's bare forehead): much of each template's
  // gradient energy is noise. Measured: 0.57 px rms per axis, predicted 0.33 px; before the
  // noise correction in align_template the prediction was 0.14 px (4x low), so such alignments
  // passed the 0.3 px gate and outweighed detector positions in the solve.
  const NoisyTrials t = noisy_trials(Texture(2), 2.0, 60, 300, 0.0, 10.0);
  ASSERT_GE(t.aligned, 10);
  std::printf("faint texture: %.3f px rms per axis, predicted %.3f px (%d of 60 aligned)\n", t.rms,
              t.predicted, t.aligned);
  EXPECT_GT(t.predicted, 0.45 * t.rms);
}

TEST(PatchRefine, AnAveragedTemplateAlignsFaintTextureMorePrecisely) {
  // The template's own sensor noise biases every alignment to it alike (Tracker::average_template
  // averages it away). 3 DN of texture under 2.7 DN of noise; the same noisy frames are aligned
  // to the first frame's patch and to the mean of 20 patches of the unmoved texture.
  const PatchGeometry g;
  const Texture tex(5);
  const Eigen::Vector2d shift(0.5, -0.25);
  const cv::Point2f at(64.f, 64.f);
  std::vector<float> single, mean;
  for (int k = 0; k < 20; ++k) {
    cv::Mat patch;
    extract_patches(tex.render(0, 0, 3.0, 2.7, 500 + uint32_t(k)), {at}, g, patch);
    const std::vector<float> t = template_of(patch.ptr(0), g);
    if (k == 0) single = t, mean.assign(t.size(), 0.f);
    for (size_t i = 0; i < t.size(); ++i) mean[i] += t[i] / 20.f;
  }
  double e_single = 0, e_mean = 0;
  int n_single = 0, n_mean = 0;
  for (int trial = 0; trial < 60; ++trial) {
    cv::Mat patch;
    extract_patches(tex.render(shift.x(), shift.y(), 3.0, 2.7, 900 + uint32_t(trial)), {at}, g, patch);
    const PatchAlignment a = align_template(single.data(), patch.ptr(0), g, 0.0, 10.0);
    const PatchAlignment b = align_template(mean.data(), patch.ptr(0), g, 0.0, 10.0);
    if (a.ok) e_single += (a.offset - shift).squaredNorm() / 2, ++n_single;
    if (b.ok) e_mean += (b.offset - shift).squaredNorm() / 2, ++n_mean;
  }
  ASSERT_GE(n_single, 30);
  ASSERT_GE(n_mean, 30);
  const double rms_single = std::sqrt(e_single / n_single), rms_mean = std::sqrt(e_mean / n_mean);
  std::printf("faint texture: %.3f px rms per axis to one patch (%d aligned), %.3f px to the mean of 20 (%d)\n",
              rms_single, n_single, rms_mean, n_mean);
  EXPECT_LT(rms_mean, 0.8 * rms_single);
  EXPECT_GE(n_mean, n_single);
}

TEST(PatchRefine, AWarpedPatchAlignsATurnedSurfaceWhereTranslationAloneIsBiased) {
  // The surface point at the template's centre seen after the head turned: rotated 15 deg in the
  // image and foreshortened to 80 % across, moved by a sub-pixel amount; the detector put it
  // ~1 px off.
  const PatchGeometry g;
  const Texture tex(8);
  const Eigen::Vector2d centre(64, 64), d(0.37, -0.21);
  const double th = 15.0 * M_PI / 180.0;
  const Eigen::Matrix2d A = Eigen::Rotation2Dd(th).toRotationMatrix() * Eigen::Vector2d(1.0, 0.8).asDiagonal();
  const cv::Mat ref = tex.render(0, 0, 8.0);
  const cv::Mat turned = tex.render_warped(A, centre, d, 8.0, 1.0, 7);
  cv::Mat ref_patch;
  extract_patches(ref, {cv::Point2f(64.f, 64.f)}, g, ref_patch);
  const auto templ = template_of(ref_patch.ptr(0), g);
  const Eigen::Vector2d truth = centre + d, start = truth + Eigen::Vector2d(0.8, -0.6);
  // Sampled through the warp, a translation finds the point to a few hundredths of a pixel.
  std::vector<uint8_t> warped(size_t(g.patch_size()) * size_t(g.patch_size()));
  extract_warped_patch(turned, start, A, g, warped.data());
  const PatchAlignment a = align_template(templ.data(), warped.data(), g, 0.5, 0.3);
  ASSERT_TRUE(a.ok);
  EXPECT_LT((start + A * a.offset - truth).norm(), 0.05);
  EXPECT_GT(a.zncc, 0.95);
  // The identity warp samples exactly what extract_patches does.
  cv::Mat plain;
  extract_patches(turned, {cv::Point2f(70.25f, 60.5f)}, g, plain);
  extract_warped_patch(turned, {70.25, 60.5}, Eigen::Matrix2d::Identity(), g, warped.data());
  EXPECT_EQ(cv::norm(plain.row(0), cv::Mat(1, int(warped.size()), CV_8U, warped.data()), cv::NORM_INF), 0.0);
  // Unwarped, the same template aligns worse (far off, or refused).
  cv::Mat cur_patch;
  extract_patches(turned, {cv::Point2f(float(start.x()), float(start.y()))}, g, cur_patch);
  const PatchAlignment b = align_template(templ.data(), cur_patch.ptr(0), g, 0.5, 0.3);
  if (b.ok) {
    EXPECT_GT((start + b.offset - truth).norm(), 0.1);
    EXPECT_LT(b.zncc, a.zncc);
  }
  // Near the border the warped patch is refused like an unwarped one.
  extract_warped_patch(turned, {5, 64}, A, g, warped.data());
  EXPECT_EQ(std::count(warped.begin(), warped.end(), uint8_t{0}), long(warped.size()));
}

TEST(PatchRefine, TheRampModelAlignsThroughAShadingChangeThatBiasesGainAndBias) {
  // The head turned under a fixed light: the patch is 6 % brighter on one side of the template
  // and as much darker on the other (shading multiplies the texture), and moved by a sub-pixel
  // amount. Gain and bias cannot take the ramp; the ramp model can.
  PatchGeometry plain;
  plain.template_radius = 15;
  PatchGeometry ramp = plain;
  ramp.illumination_ramp = true;
  const Eigen::Vector2d d(0.31, -0.17);
  double err_plain = 0, err_ramp = 0;
  int n = 0;
  for (uint32_t seed = 1; seed <= 20; ++seed) {
    const Texture tex(seed);
    const cv::Mat ref = tex.render(0, 0, 8.0);
    cv::Mat cur;
    tex.render(d.x(), d.y(), 8.0).convertTo(cur, CV_32F);
    for (int y = 0; y < cur.rows; ++y)
      for (int x = 0; x < cur.cols; ++x)
        cur.at<float>(y, x) *= static_cast<float>(1.0 + 0.004 * (x - 64) - 0.002 * (y - 64));
    cur.convertTo(cur, CV_8U);
    const PatchAlignment a = align(ref, cur, {64.f, 64.f}, plain, 0.0, 10.0);
    const PatchAlignment b = align(ref, cur, {64.f, 64.f}, ramp, 0.0, 10.0);
    ASSERT_TRUE(a.ok && b.ok) << seed;
    err_plain += (a.offset - d).squaredNorm();
    err_ramp += (b.offset - d).squaredNorm();
    ++n;
  }
  err_plain = std::sqrt(err_plain / n);
  err_ramp = std::sqrt(err_ramp / n);
  printf("rms error gain+bias %.4f px, ramp %.4f px\n", err_plain, err_ramp);
  EXPECT_LT(err_ramp, 0.5 * err_plain);
  EXPECT_LT(err_ramp, 0.03);
  // Without a shading change both models find the same shift.
  const Texture tex(3);
  const cv::Mat ref = tex.render(0, 0, 8.0), cur = tex.render(d.x(), d.y(), 8.0);
  const PatchAlignment a = align(ref, cur, {64.f, 64.f}, plain), b = align(ref, cur, {64.f, 64.f}, ramp);
  ASSERT_TRUE(a.ok && b.ok);
  EXPECT_LT((a.offset - d).norm(), 0.03);
  EXPECT_LT((b.offset - d).norm(), 0.03);
  // A window that is nothing but a ramp has no texture left to align.
  cv::Mat ramp_only(128, 128, CV_8U);
  for (int y = 0; y < 128; ++y)
    for (int x = 0; x < 128; ++x) ramp_only.at<uint8_t>(y, x) = static_cast<uint8_t>(60 + x + y / 2);
  EXPECT_FALSE(align(ramp_only, ramp_only, {64.f, 64.f}, ramp).ok);
}

TEST(PatchRefine, RefusesFlatUnrelatedAndOutOfWindow) {
  const PatchGeometry g;
  const Texture tex(3);
  const cv::Mat ref = tex.render(0, 0, 8.0);
  // Flat: nothing to align.
  const cv::Mat flat(128, 128, CV_8U, cv::Scalar(128));
  EXPECT_FALSE(align(flat, flat, {64.f, 64.f}, g).ok);
  // A different texture: low correlation (or no convergence).
  EXPECT_FALSE(align(ref, Texture(4).render(0, 0, 8.0), {64.f, 64.f}, g).ok);
  // Beyond the search window the true shift cannot be reached.
  const PatchAlignment far = align(ref, tex.render(4.5, 0, 8.0), {64.f, 64.f}, g);
  EXPECT_FALSE(far.ok && std::abs(far.offset.x() - 4.5) < 0.1);
  // At the image border there is no patch: all zeros, refused as flat.
  cv::Mat border;
  extract_patches(ref, {cv::Point2f(3.f, 64.f)}, g, border);
  EXPECT_EQ(cv::countNonZero(border), 0);
}

TEST(PatchRefine, PreFilterLeavesTheCallersImageAlone) {
  PatchGeometry g;
  g.blur_sigma = 1.0;
  const Texture tex(5);
  const cv::Mat image = tex.render(0, 0, 8.0), copy = image.clone();
  cv::Mat patches;
  extract_patches(image, {cv::Point2f(64.f, 64.f)}, g, patches);
  EXPECT_EQ(cv::norm(image, copy, cv::NORM_INF), 0.0);
  // And the blurred patches still align a shift.
  const PatchAlignment a = align(image, tex.render(0.6, 0.3, 8.0), {64.f, 64.f}, g);
  ASSERT_TRUE(a.ok);
  EXPECT_NEAR(a.offset.x(), 0.6, 0.05);
  EXPECT_NEAR(a.offset.y(), 0.3, 0.05);
}

}  // namespace
}  // namespace headtrack
