#include "lostplot/calib/imu_channel.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>

namespace lostplot::calib {
namespace {

// Healthy windows whose IMU score floor grows with speed (lognormal around
// 0.01 (1 + speed)^2), as sensor noise does.
struct Windows {
  std::vector<double> score, speed;
  std::vector<int8_t> label;
};

Windows HealthyWindows(int n, std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> speed(0.0, 2.0);
  std::normal_distribution<double> noise(0.0, 0.7);
  Windows w;
  for (int i = 0; i < n; ++i) {
    const double s = speed(rng);
    w.speed.push_back(s);
    w.score.push_back(0.01 * (1 + s) * (1 + s) * std::exp(noise(rng)));
    w.label.push_back(i % 7 == 0 ? kLabelUnknown : kLabelHealthy);
  }
  return w;
}

double FlaggedFraction(const std::vector<double>& scores, double threshold) {
  int flagged = 0, n = 0;
  for (double s : scores) {
    if (!std::isfinite(s)) continue;
    ++n;
    flagged += s > threshold;
  }
  return static_cast<double>(flagged) / n;
}

// GIVEN healthy windows with a speed-dependent floor
// WHEN the IMU channel is calibrated at 1.5 %
// THEN it flags 1.5 % of them (to one window), every bin's median
// normalises its own windows, and faulty windows are left out.
TEST(ImuChannelTest, CalibrationFlagsTheConfiguredFractionOfHealthyWindows) {
  Windows w = HealthyWindows(20000, 3);
  // Faulty windows with huge scores must not move the calibration.
  for (int i = 0; i < 500; ++i) {
    w.score.push_back(100.0);
    w.speed.push_back(1.0);
    w.label.push_back(kLabelFaulty);
  }
  ImuCalibration c;
  const Status status =
      CalibrateImuChannel(w.score, w.speed, w.label, 0.1, 20, 0.015, &c);
  ASSERT_TRUE(status.ok()) << status.message();
  EXPECT_EQ(c.healthy_windows, 20000);
  ASSERT_EQ(c.bin_median_m2_s4.size(), 20u);
  std::vector<double> ratios;
  for (std::size_t i = 0; i < 20000; ++i) {
    ratios.push_back(c.Ratio(w.score[i], w.speed[i]));
  }
  EXPECT_NEAR(FlaggedFraction(ratios, 1.0), 0.015, 1.0 / 20000);
  // Medians follow the floor: bin 15 (1.5-1.6 m/s) about 0.01 * 2.55^2.
  EXPECT_NEAR(c.bin_median_m2_s4[15], 0.01 * 2.55 * 2.55, 0.01 * 2.55 * 2.55 * 0.1);
  EXPECT_FALSE(c.extrapolated[15]);
  // Speeds past the table take its last bin; NaN scores give NaN.
  EXPECT_DOUBLE_EQ(c.Ratio(1.0, 50.0), 1.0 / c.bin_median_m2_s4[19] / c.threshold);
  EXPECT_TRUE(std::isnan(c.Ratio(std::nan(""), 1.0)));
}

TEST(ImuChannelTest, SparseBinsTakeTheNearestPopulatedBinBelow) {
  Windows w;
  for (int i = 0; i < 50; ++i) {
    w.score.push_back(1.0 + i % 5);
    w.speed.push_back(0.35);
    w.label.push_back(kLabelHealthy);
  }
  w.score.push_back(7.0);
  w.speed.push_back(0.75);
  w.label.push_back(kLabelHealthy);
  ImuCalibration c;
  ASSERT_TRUE(CalibrateImuChannel(w.score, w.speed, w.label, 0.1, 20, 0.015, &c).ok());
  ASSERT_EQ(c.bin_median_m2_s4.size(), 8u);
  for (int b : {0, 1, 2, 4, 7}) {
    EXPECT_TRUE(c.extrapolated[b]) << b;
    EXPECT_DOUBLE_EQ(c.bin_median_m2_s4[b], 3.0) << b;
  }
  EXPECT_FALSE(c.extrapolated[3]);
  // No bin with enough windows: an error that says so.
  ImuCalibration none;
  const Status status = CalibrateImuChannel({1.0}, {0.1}, {kLabelHealthy}, 0.1,
                                            20, 0.015, &none);
  ASSERT_FALSE(status.ok());
  EXPECT_NE(status.message().find("no speed bin has 20 healthy windows"),
            std::string::npos)
      << status.message();
}

// GIVEN two channels each calibrated at 1.5 % on the same healthy windows
// WHEN they are combined (either rule) at the joint threshold
// THEN the joint healthy false-positive rate is 1.5 %, not up to 3 % as the
// OR of the two thresholds gives.
TEST(ImuChannelTest, JointFalsePositiveRateIsTheConfiguredOne) {
  std::mt19937 rng(11);
  std::lognormal_distribution<double> a(0.0, 1.0), b(0.0, 0.5);
  const int n = 40000;
  std::vector<double> ra(n), rb(n);
  std::vector<int8_t> labels(n, kLabelHealthy);
  for (int i = 0; i < n; ++i) {
    ra[i] = a(rng);
    rb[i] = b(rng);
  }
  // Per-channel ratios: each channel's own 1.5 % threshold is 1.
  auto normalise = [](std::vector<double> r) {
    std::vector<double> sorted = r;
    std::sort(sorted.begin(), sorted.end());
    const double q = sorted[static_cast<std::size_t>(0.985 * sorted.size())];
    for (double& x : r) x /= q;
    return r;
  };
  ra = normalise(ra);
  rb = normalise(rb);
  // Independent channels: the OR flags about 3 %.
  int either = 0;
  for (int i = 0; i < n; ++i) either += ra[i] > 1.0 || rb[i] > 1.0;
  EXPECT_GT(static_cast<double>(either) / n, 0.028);
  for (CombineRule rule : {CombineRule::kMax, CombineRule::kGeometricMean}) {
    const std::vector<double> combined = CombinedScores({ra, rb}, rule);
    const double threshold = JointThreshold(combined, labels, 0.015);
    EXPECT_NEAR(FlaggedFraction(combined, threshold), 0.015, 1.0 / n);
    if (rule == CombineRule::kMax) {
      EXPECT_GT(threshold, 1.0);
    }
  }
  // NaN channels are left out: one NaN uses the other alone.
  const auto one = CombinedScores({{std::nan(""), 4.0}, {9.0, 1.0}},
                                  CombineRule::kGeometricMean);
  EXPECT_DOUBLE_EQ(one[0], 9.0);
  EXPECT_DOUBLE_EQ(one[1], 2.0);
}

}  // namespace
}  // namespace lostplot::calib
