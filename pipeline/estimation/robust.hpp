// Robust statistics: medians by selection and the Iglewicz-Hoaglin modified z-score outlier test.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

namespace headtrack::estimation {

// Median by nth_element (O(n), no full sort); REORDERS `values`. Even n: mean of the two middle
// values (as numpy.median). Empty input: NaN.
double median_inplace(std::span<double> values);
// Median of a copy of `values`.
double median(std::span<const double> values);

// Location and scale of the modified z-score, z_i = |x_i - median| / scale.
// scale = 1.4826 * MAD; if MAD = 0, scale = 1.253314 * mean absolute deviation from the median
// (Iglewicz & Hoaglin 1993; the ancestor's detect_outliers). scale = 0 means every value equals
// the median: all z are 0 and nothing is an outlier.
struct MadStatistics {
  double median = 0;
  double scale = 0;
  double z(double x) const;
};

// Allocation-free form for inner loops: `scratch` must hold at least values.size() doubles.
MadStatistics mad_statistics(std::span<const double> values, std::span<double> scratch);
MadStatistics mad_statistics(std::span<const double> values);

// Modified z-score of every value (Iglewicz & Hoaglin 1993).
std::vector<double> modified_z_scores(std::span<const double> values);

// Huber IRLS weight of a residual of size r >= 0 at threshold k: 1 inside, k / r outside.
inline double huber_weight(double r, double k) { return r <= k ? 1.0 : k / r; }

// 1 where the modified z-score exceeds `threshold` (3.5 recommended by Iglewicz & Hoaglin).
std::vector<std::uint8_t> mad_outliers(std::span<const double> values, double threshold = 3.5);

}  // namespace headtrack::estimation
