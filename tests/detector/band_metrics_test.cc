#include "lostplot/detector/band_metrics.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

namespace lostplot {
namespace {

TEST(BandMetricsTest, FlatSpectrumHasEntropyLog2OfItsBinCount) {
  std::vector<double> psd(51, 2e-3);
  const double df = 2.0;
  const BandMetrics all = ComputeBandMetrics(psd.data(), 51, df, 0.0, 100.0);
  EXPECT_EQ(all.bins, 51);
  EXPECT_NEAR(all.entropy_bits, std::log2(51.0), 1e-12);
  EXPECT_NEAR(all.power, 51 * 2e-3 * df, 1e-15);
  EXPECT_NEAR(all.centroid_hz, 50.0, 1e-12);
  // A flat spectrum over K bins k = a..b has variance df^2 (K^2 - 1) / 12.
  EXPECT_NEAR(all.bandwidth_hz, df * std::sqrt((51.0 * 51.0 - 1) / 12), 1e-9);
  const BandMetrics part = ComputeBandMetrics(psd.data(), 51, df, 10.0, 40.0);
  EXPECT_EQ(part.bins, 16);  // 10, 12, ..., 40 Hz inclusive
  EXPECT_NEAR(part.entropy_bits, 4.0, 1e-12);
}

TEST(BandMetricsTest, SingleToneHasItsFrequencyZeroWidthAndZeroEntropy) {
  std::vector<double> psd(26, 0.0);
  psd[7] = 0.5;
  const BandMetrics m = ComputeBandMetrics(psd.data(), 26, 4.0, 0.0, 100.0);
  EXPECT_DOUBLE_EQ(m.centroid_hz, 28.0);
  EXPECT_DOUBLE_EQ(m.bandwidth_hz, 0.0);
  EXPECT_DOUBLE_EQ(m.entropy_bits, 0.0);
  EXPECT_DOUBLE_EQ(m.power, 2.0);
}

TEST(BandMetricsTest, BandEdgesAreInclusiveOfExactBinFrequencies) {
  std::vector<double> psd(51);
  for (int k = 0; k < 51; ++k) psd[k] = k;
  const double df = 200.0 / 100;  // 2 Hz
  // [4, 100] holds bins 2..50; a 4.0 Hz edge computed with rounding still
  // includes bin 2.
  EXPECT_DOUBLE_EQ(BandPower(psd.data(), 51, df, 4.0, 100.0),
                   df * (50 * 51 / 2 - 1));
  EXPECT_DOUBLE_EQ(BandPower(psd.data(), 51, df, 0.1 * 40, 100.0),
                   df * (50 * 51 / 2 - 1));
  EXPECT_DOUBLE_EQ(BandPower(psd.data(), 51, df, 4.5, 100.0),
                   df * (50 * 51 / 2 - 3));
  EXPECT_DOUBLE_EQ(BandPower(psd.data(), 51, df, 101.0, 200.0), 0.0);
}

TEST(BandMetricsTest, EmptyOrPowerlessBandGivesZeros) {
  std::vector<double> psd(10, 0.0);
  const BandMetrics m = ComputeBandMetrics(psd.data(), 10, 1.0, 0.0, 9.0);
  EXPECT_EQ(m.bins, 10);
  EXPECT_EQ(m.power, 0.0);
  EXPECT_EQ(m.centroid_hz, 0.0);
  EXPECT_EQ(m.entropy_bits, 0.0);
  const BandMetrics none = ComputeBandMetrics(psd.data(), 10, 1.0, 3.5, 3.6);
  EXPECT_EQ(none.bins, 0);
}

}  // namespace
}  // namespace lostplot
