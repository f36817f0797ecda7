#include "lostplot/calib/imu_channel.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <functional>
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

// The fraction of `values` at or above x, the direct way.
double FractionAtOrAbove(const std::vector<double>& values, double x) {
  long n = 0;
  for (double v : values) n += v >= x;
  return static_cast<double>(n) / values.size();
}

// GIVEN healthy ratios with a known distribution
// WHEN their tail table is made
// THEN each entry is the ratio that its tail fraction of the windows reach,
// the probability it gives is within one step of the direct fraction at
// every healthy ratio, and it keeps falling past the largest one.
TEST(ImuChannelTest, TailTableGivesTheHealthyExceedanceFraction) {
  std::mt19937 rng(5);
  std::lognormal_distribution<double> ratio(-1.0, 0.8);
  std::vector<double> r(5000);
  std::vector<std::pair<double, std::uint64_t>> weighted;
  for (double& x : r) {
    x = ratio(rng);
    weighted.push_back({x, 1});
  }
  const TailTable t = TailTable::FromWeighted(weighted);
  ASSERT_TRUE(t.Validate("t").ok());
  // floor(log10(5000) / 0.125) + 1 entries.
  ASSERT_EQ(t.log10_ratio.size(), 30u);
  std::vector<double> sorted = r;
  std::sort(sorted.begin(), sorted.end(), std::greater<double>());
  for (std::size_t k = 0; k < t.log10_ratio.size(); ++k) {
    const double f = std::pow(10.0, -0.125 * k);
    const std::size_t rank = static_cast<std::size_t>(std::ceil(f * r.size() - 1e-6));
    EXPECT_DOUBLE_EQ(t.log10_ratio[k], std::log10(sorted[rank - 1])) << k;
  }
  for (double x : r) {
    const double p = std::pow(10.0, t.Log10Exceedance(x));
    const double direct = FractionAtOrAbove(r, x);
    EXPECT_LE(p, direct * std::pow(10.0, 0.125) + 1.0 / r.size()) << x;
    EXPECT_GE(p, direct * std::pow(10.0, -0.125) - 1.0 / r.size()) << x;
  }
  const double top = sorted[0];
  EXPECT_EQ(t.Log10Exceedance(sorted.back() / 2), 0.0);
  EXPECT_LT(t.Log10Exceedance(10 * top), t.Log10Exceedance(2 * top));
  EXPECT_LT(t.Log10Exceedance(2 * top), -0.125 * 29);
  EXPECT_TRUE(std::isnan(t.Log10Exceedance(std::nan(""))));
  // Counts weigh as repeated values.
  const TailTable w = TailTable::FromWeighted({{1.0, 99}, {10.0, 1}});
  EXPECT_EQ(w.log10_ratio, (std::vector<double>{0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 1}));
}

// Healthy and faulty windows like rio's (scripts/replicate): the IMU
// channel scores only the windows after its first seconds; there the
// healthy IMU ratio sits near 0.14 while the velocity ratio of healthy
// windows is near 0.004. The faulty windows are start-up windows, which
// only the velocity channel scores, at a velocity ratio (0.02-0.1) far
// in the velocity channel's healthy tail but below the healthy IMU ratios.
struct TwoChannels {
  std::vector<double> velocity, imu;
  std::vector<int8_t> label;
};

TwoChannels RioLike(std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::lognormal_distribution<double> v_healthy(std::log(0.004), 0.5), v_fault(std::log(0.04), 0.3),
      imu_healthy(std::log(0.14), 0.6);
  TwoChannels c;
  for (int i = 0; i < 6000; ++i) {
    const bool startup = i % 10 == 0;
    const bool fault = startup && i % 20 == 0;
    c.velocity.push_back(fault ? v_fault(rng) : v_healthy(rng));
    c.imu.push_back(startup ? std::nan("") : imu_healthy(rng));
    c.label.push_back(fault ? kLabelFaulty : kLabelHealthy);
  }
  return c;
}

// The probability that a faulty window outranks a healthy one (ROC AUC).
double Auc(const std::vector<double>& score, const std::vector<int8_t>& label) {
  std::vector<double> faulty, healthy;
  for (std::size_t i = 0; i < score.size(); ++i) {
    (label[i] == kLabelFaulty ? faulty : healthy).push_back(score[i]);
  }
  std::sort(healthy.begin(), healthy.end());
  double wins = 0.0;
  for (double f : faulty) {
    wins += std::lower_bound(healthy.begin(), healthy.end(), f) - healthy.begin();
  }
  return wins / (static_cast<double>(faulty.size()) * healthy.size());
}

// GIVEN rio-like windows, where a channel's ratio below 1 is not on the
// other channel's scale
// WHEN the black box combines by the larger ratio and by the tail
// probabilities
// THEN the larger ratio ranks the healthy two-channel windows above the
// faulty start-up windows, and the probability rule ranks the faults first.
TEST(ImuChannelTest, TailProbabilitiesRankWhereTheLargerRatioMisranks) {
  const TwoChannels learn = RioLike(1), eval = RioLike(2);
  const std::vector<double> larger = CombinedScores({eval.velocity, eval.imu}, CombineRule::kMax);
  ImuChannelSpec spec;
  CalibrateBlackBoxTails(learn.velocity, learn.imu, learn.label, 0.015, &spec);
  const std::vector<double> tail = BlackBoxCombinedScores(spec, eval.velocity, eval.imu);
  EXPECT_LT(Auc(larger, eval.label), 0.1);
  EXPECT_GT(Auc(tail, eval.label), 0.95);
}

// GIVEN healthy windows of two channels, some scored by one channel only
// WHEN the tails and the joint threshold are calibrated
// THEN fp_rate of those windows are flagged jointly, and about fp_rate of
// fresh healthy windows of the same kind.
TEST(ImuChannelTest, TailJointRateIsTheConfiguredOne) {
  auto healthy = [](std::uint32_t seed) {
    std::mt19937 rng(seed);
    std::lognormal_distribution<double> a(0.0, 1.0), b(-2.0, 0.5);
    TwoChannels c;
    for (int i = 0; i < 40000; ++i) {
      const double x = a(rng);
      c.velocity.push_back(x);
      // Correlated with the velocity on a third of the windows; none on a tenth.
      c.imu.push_back(i % 10 == 0 ? std::nan("") : i % 3 == 0 ? 0.2 * x : b(rng));
      c.label.push_back(kLabelHealthy);
    }
    return c;
  };
  const TwoChannels learn = healthy(3), fresh = healthy(4);
  ImuChannelSpec spec;
  CalibrateBlackBoxTails(learn.velocity, learn.imu, learn.label, 0.015, &spec);
  EXPECT_NEAR(FlaggedFraction(BlackBoxCombinedScores(spec, learn.velocity, learn.imu),
                              spec.joint_threshold),
              0.015, 1.0 / 40000);
  EXPECT_NEAR(FlaggedFraction(BlackBoxCombinedScores(spec, fresh.velocity, fresh.imu),
                              spec.joint_threshold),
              0.015, 0.002);
  // Independent channels: the threshold is near -log10 of fp_rate.
  EXPECT_NEAR(spec.joint_threshold, -std::log10(0.015), 0.1);
  // One channel alone gives its own probability; none gives NaN.
  EXPECT_DOUBLE_EQ(spec.Combined(std::nan(""), 1.0), -spec.imu_tail.Log10Exceedance(1.0));
  EXPECT_TRUE(std::isnan(spec.Combined(std::nan(""), std::nan(""))));
}

}  // namespace
}  // namespace lostplot::calib
