// Modified z-score (Iglewicz & Hoaglin 1993) against hand-computed values, incl. MAD = 0.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "pipeline/estimation/robust.hpp"

namespace headtrack::estimation {
namespace {

TEST(Robust, MedianOddEvenEmpty) {
  std::vector<double> odd{5, 1, 4, 2, 3};
  EXPECT_DOUBLE_EQ(median_inplace(odd), 3.0);
  const std::vector<double> even{7, 1, 3, 5};
  EXPECT_DOUBLE_EQ(median(even), 4.0);
  EXPECT_TRUE(std::isnan(median(std::vector<double>{})));
}

TEST(Robust, ModifiedZScoreHandComputed) {
  // median 3, |x - 3| = {2, 1, 0, 1, 97}, MAD = 1 -> z = |x - 3| / 1.4826.
  const std::vector<double> x{1, 2, 3, 4, 100};
  const auto z = modified_z_scores(x);
  ASSERT_EQ(z.size(), 5u);
  EXPECT_NEAR(z[0], 2.0 / 1.4826, 1e-12);
  EXPECT_NEAR(z[1], 1.0 / 1.4826, 1e-12);
  EXPECT_NEAR(z[2], 0.0, 1e-12);
  EXPECT_NEAR(z[4], 97.0 / 1.4826, 1e-9);  // 65.426...
  // Equivalent form 0.6745 (x - med) / MAD, to the 4 digits of the constant.
  EXPECT_NEAR(z[4], 0.6745 * 97.0, 0.01);
  const auto out = mad_outliers(x);
  EXPECT_EQ(out, (std::vector<std::uint8_t>{0, 0, 0, 0, 1}));
}

TEST(Robust, MadZeroFallsBackToMeanAbsoluteDeviation) {
  // median 5, |x - 5| = {0,0,0,0,0,1,15}: MAD = 0, mean AD = 16/7, scale = 1.253314 * 16/7.
  const std::vector<double> x{5, 5, 5, 5, 5, 6, 20};
  const double scale = 1.253314 * 16.0 / 7.0;
  const auto z = modified_z_scores(x);
  EXPECT_NEAR(z[5], 1.0 / scale, 1e-12);
  EXPECT_NEAR(z[6], 15.0 / scale, 1e-12);  // 5.236 > 3.5
  EXPECT_EQ(mad_outliers(x), (std::vector<std::uint8_t>{0, 0, 0, 0, 0, 0, 1}));
  const MadStatistics s = mad_statistics(x);
  EXPECT_DOUBLE_EQ(s.median, 5.0);
  EXPECT_NEAR(s.scale, scale, 1e-12);
}

TEST(Robust, AllEqualHasNoOutliers) {
  const std::vector<double> x{2, 2, 2, 2};
  for (double z : modified_z_scores(x)) EXPECT_EQ(z, 0.0);
  EXPECT_EQ(mad_outliers(x), (std::vector<std::uint8_t>{0, 0, 0, 0}));
}

TEST(Robust, ThresholdParameter) {
  const std::vector<double> x{-1, 0, 0, 1, 3.4 * 1.4826};  // median 0, MAD 1, z = 3.4
  EXPECT_EQ(mad_outliers(x, 3.5)[4], 0);
  EXPECT_EQ(mad_outliers(x, 3.3)[4], 1);
}

}  // namespace
}  // namespace headtrack::estimation
