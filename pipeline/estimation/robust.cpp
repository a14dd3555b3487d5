// Modified z-score (Iglewicz & Hoaglin 1993), used by the pose solver's statistical rejection stage.
#include "pipeline/estimation/robust.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace headtrack::estimation {

namespace {
// 1 / Phi^-1(3/4): MAD -> standard deviation for normal data.
constexpr double kMadToSigma = 1.4826;
// sqrt(pi/2): mean absolute deviation -> standard deviation, the fallback when MAD = 0.
constexpr double kMeanAdToSigma = 1.253314;
}  // namespace

double median_inplace(std::span<double> values) {
  const std::size_t n = values.size();
  if (n == 0) return std::numeric_limits<double>::quiet_NaN();
  const auto mid = values.begin() + static_cast<std::ptrdiff_t>(n / 2);
  std::nth_element(values.begin(), mid, values.end());
  const double upper = *mid;
  if (n % 2 == 1) return upper;
  // After nth_element every element before `mid` is <= *mid: the lower middle is their maximum.
  const double lower = *std::max_element(values.begin(), mid);
  return 0.5 * (lower + upper);
}

double median(std::span<const double> values) {
  std::vector<double> copy(values.begin(), values.end());
  return median_inplace(copy);
}

double MadStatistics::z(double x) const {
  if (scale <= 0) return 0.0;
  return std::abs(x - median) / scale;
}

MadStatistics mad_statistics(std::span<const double> values, std::span<double> scratch) {
  MadStatistics s;
  const std::size_t n = values.size();
  if (n == 0 || scratch.size() < n) return s;
  const std::span<double> work = scratch.first(n);
  std::copy(values.begin(), values.end(), work.begin());
  s.median = median_inplace(work);
  double sum_abs = 0;
  for (std::size_t i = 0; i < n; ++i) {
    work[i] = std::abs(values[i] - s.median);
    sum_abs += work[i];
  }
  const double mad = median_inplace(work);
  if (mad > 0) {
    s.scale = kMadToSigma * mad;
  } else {
    s.scale = kMeanAdToSigma * (sum_abs / static_cast<double>(n));
  }
  return s;
}

MadStatistics mad_statistics(std::span<const double> values) {
  std::vector<double> scratch(values.size());
  return mad_statistics(values, scratch);
}

std::vector<double> modified_z_scores(std::span<const double> values) {
  const MadStatistics s = mad_statistics(values);
  std::vector<double> z(values.size());
  for (std::size_t i = 0; i < values.size(); ++i) z[i] = s.z(values[i]);
  return z;
}

std::vector<std::uint8_t> mad_outliers(std::span<const double> values, double threshold) {
  const MadStatistics s = mad_statistics(values);
  std::vector<std::uint8_t> out(values.size(), 0);
  for (std::size_t i = 0; i < values.size(); ++i) out[i] = s.z(values[i]) > threshold ? 1 : 0;
  return out;
}

}  // namespace headtrack::estimation
