#include "lostplot/detector/welch.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <random>

#include "lostplot/detector/log_psd.h"
#include "lostplot/detector/stream.h"
#include "test_util.h"

namespace lostplot {
namespace {

constexpr double kPi = 3.14159265358979323846;

std::unique_ptr<WelchPsd> MakeWelch(double fs, int length) {
  std::unique_ptr<WelchPsd> welch;
  const Status status = WelchPsd::Create(WelchOptions{fs, length}, &welch);
  EXPECT_TRUE(status.ok()) << status.message();
  return welch;
}

// Relative agreement on every bin, as the foundation issue asks (1e-9).
void ExpectRelativelyEqual(const std::vector<double>& got,
                           const std::vector<double>& want, double tolerance,
                           const std::string& what) {
  ASSERT_EQ(got.size(), want.size()) << what;
  for (std::size_t k = 0; k < want.size(); ++k) {
    EXPECT_LE(std::fabs(got[k] - want[k]), tolerance * std::fabs(want[k]))
        << what << " bin " << k << ": " << got[k] << " vs scipy " << want[k];
  }
}

class WelchGoldenTest : public ::testing::TestWithParam<const char*> {};

TEST_P(WelchGoldenTest, EqualsScipyWelchOnEveryBin) {
  const std::string name = GetParam();
  VelocityStream stream;
  const Status read = ReadStreamCsv(
      testing::TestDataPath("golden/psd_" + name + "_input.csv"), &stream);
  ASSERT_TRUE(read.ok()) << read.message();
  const testing::CsvTable expected = testing::ReadCsvTable(
      testing::TestDataPath("golden/psd_" + name + "_expected.csv"));
  ASSERT_FALSE(expected.rows.empty());
  // The case name carries fs and L: <kind>_<fs>_L<L>.
  const auto fs_at = name.find('_') + 1;
  const double fs = std::stod(name.substr(fs_at));
  const int length = std::stoi(name.substr(name.find("_L") + 2));
  LogPsd psd;
  const Status status = ComputeLogPsd(stream, fs, length, &psd);
  ASSERT_TRUE(status.ok()) << status.message();
  std::vector<double> f, x, y, z;
  for (const auto& row : expected.rows) {
    f.push_back(row[0]);
    x.push_back(row[1]);
    y.push_back(row[2]);
    z.push_back(row[3]);
  }
  ExpectRelativelyEqual(psd.frequency_hz, f, 1e-12, name + " f");
  ExpectRelativelyEqual(psd.psd_x, x, 1e-9, name + " x");
  ExpectRelativelyEqual(psd.psd_y, y, 1e-9, name + " y");
  ExpectRelativelyEqual(psd.psd_z, z, 1e-9, name + " z");
}

INSTANTIATE_TEST_SUITE_P(
    Cases, WelchGoldenTest,
    ::testing::Values("white_200_L100", "tones_200_L151", "walk_100_L50",
                      "white_30_L15", "tones_250_L125", "walk_250_L250",
                      "tones_30_L21", "white_100_L77"));

TEST(WelchTest, SegmentGeometryMatchesScipy) {
  const WelchGeometry even(WelchOptions{200.0, 100});
  EXPECT_EQ(even.overlap, 50);
  EXPECT_EQ(even.step, 50);
  EXPECT_EQ(even.bins, 51);
  EXPECT_EQ(even.SegmentCount(200), 3);
  EXPECT_EQ(even.SegmentCount(249), 3);
  EXPECT_EQ(even.SegmentCount(250), 4);
  EXPECT_EQ(even.SegmentCount(99), 0);
  const WelchGeometry odd(WelchOptions{200.0, 151});
  EXPECT_EQ(odd.overlap, 75);
  EXPECT_EQ(odd.step, 76);
  EXPECT_EQ(odd.bins, 76);
  EXPECT_EQ(odd.SegmentCount(200), 1);
  EXPECT_DOUBLE_EQ(odd.bin_width_hz, 200.0 / 151);
}

// Parseval: the PSD's total power equals the window-weighted mean square of
// the detrended segments, sum (w x)^2 / sum w^2, averaged over segments.
TEST(WelchTest, ParsevalHoldsForEvenAndOddSegments) {
  std::mt19937_64 rng(7);
  std::normal_distribution<double> noise(0.3, 1.0);
  for (int length : {64, 100, 101, 15}) {
    const double fs = 173.0;
    std::vector<double> x(1000);
    for (std::size_t i = 0; i < x.size(); ++i) {
      x[i] = noise(rng) + std::sin(0.01 * i);
    }
    auto welch = MakeWelch(fs, length);
    std::vector<double> psd(welch->geometry().bins);
    const int segments = welch->Compute(x.data(), x.size(), psd.data());
    double power = 0.0;
    for (double s : psd) power += s * welch->geometry().bin_width_hz;
    const std::vector<double> w = PeriodicHann(length);
    double weighted = 0.0, u = 0.0;
    for (double v : w) u += v * v;
    for (int s = 0; s < segments; ++s) {
      const double* seg = x.data() + s * welch->geometry().step;
      double mean = 0.0;
      for (int n = 0; n < length; ++n) mean += seg[n];
      mean /= length;
      for (int n = 0; n < length; ++n) {
        weighted += std::pow((seg[n] - mean) * w[n], 2);
      }
    }
    weighted /= u * segments;
    EXPECT_NEAR(power, weighted, 1e-12 * weighted) << "L=" << length;
  }
}

TEST(WelchTest, ToneLandsInItsBin) {
  const double fs = 200.0;
  const int length = 100;
  for (int bin : {2, 3, 10, 25, 48}) {  // neighbours off DC and Nyquist
    const double f = bin * fs / length, amplitude = 0.7;
    std::vector<double> x(2000);
    for (std::size_t i = 0; i < x.size(); ++i) {
      x[i] = amplitude * std::sin(2 * kPi * f * i / fs + 0.3);
    }
    auto welch = MakeWelch(fs, length);
    std::vector<double> psd(welch->geometry().bins);
    welch->Compute(x.data(), x.size(), psd.data());
    int peak = 0;
    double power = 0.0;
    for (int k = 0; k < static_cast<int>(psd.size()); ++k) {
      if (psd[k] > psd[peak]) peak = k;
      power += psd[k] * welch->geometry().bin_width_hz;
    }
    EXPECT_EQ(peak, bin);
    SCOPED_TRACE("bin " + std::to_string(bin));
    // A tone on a bin centre keeps its power A^2 / 2 (Hann, density).
    EXPECT_NEAR(power, amplitude * amplitude / 2, 1e-3 * power);
    // Hann leaks only into the two neighbours.
    for (int k = 0; k < static_cast<int>(psd.size()); ++k) {
      if (std::abs(k - bin) > 1) {
        EXPECT_LT(psd[k], 1e-20 + 1e-12 * psd[bin]);
      }
    }
  }
}

TEST(WelchTest, WhiteNoiseHasItsExpectedDensity) {
  const double fs = 100.0, sigma = 0.2;
  const int length = 50;
  std::mt19937_64 rng(11);
  std::normal_distribution<double> noise(0.0, sigma);
  std::vector<double> x(200000);
  for (double& v : x) v = noise(rng);
  auto welch = MakeWelch(fs, length);
  std::vector<double> psd(welch->geometry().bins);
  welch->Compute(x.data(), x.size(), psd.data());
  const double expected = 2.0 * sigma * sigma / fs;  // one-sided
  double mean = 0.0;
  // Bins 0 and 1 lose power to the detrend; the Nyquist bin is one-sided.
  for (int k = 2; k < length / 2; ++k) {
    EXPECT_NEAR(10 * std::log10(psd[k] / expected), 0.0, 0.5) << "bin " << k;
    mean += psd[k];
  }
  mean /= (length / 2 - 2);
  EXPECT_NEAR(mean / expected, 1.0, 0.01);
  EXPECT_NEAR(10 * std::log10(psd[length / 2] / (expected / 2)), 0.0, 0.5);
}

TEST(WelchTest, ConstantSignalHasNoPowerAfterDetrend) {
  auto welch = MakeWelch(50.0, 20);
  std::vector<double> x(100, 3.25), psd(welch->geometry().bins, 1.0);
  welch->Compute(x.data(), x.size(), psd.data());
  for (double s : psd) EXPECT_LT(s, 1e-28);
}

TEST(WelchTest, RejectsInvalidOptions) {
  std::unique_ptr<WelchPsd> welch;
  EXPECT_FALSE(WelchPsd::Create(WelchOptions{0.0, 100}, &welch).ok());
  EXPECT_FALSE(WelchPsd::Create(WelchOptions{100.0, 1}, &welch).ok());
  const Status status = WelchPsd::Create(WelchOptions{-5.0, 100}, &welch);
  EXPECT_NE(status.message().find("sample_rate_hz"), std::string::npos);
}

TEST(LogPsdTest, GapsSplitTheLogIntoRuns) {
  VelocityStream stream;
  std::mt19937_64 rng(3);
  std::normal_distribution<double> noise(0.0, 1.0);
  for (int i = 0; i < 300; ++i) {
    const double t = i * 0.01 + (i >= 150 ? 1.0 : 0.0);
    stream.Append(t, noise(rng), noise(rng), noise(rng));
  }
  LogPsd psd;
  ASSERT_TRUE(ComputeLogPsd(stream, 100.0, 50, &psd).ok());
  EXPECT_EQ(psd.dropouts.size(), 1u);
  EXPECT_EQ(psd.runs, 2);
  // Each run of 150 samples holds 5 segments of 50 overlapping by 25.
  EXPECT_EQ(psd.segments, 10);
  VelocityStream tiny;
  tiny.Append(0, 0, 0, 0);
  tiny.Append(0.01, 0, 0, 0);
  const Status status = ComputeLogPsd(tiny, 100.0, 50, &psd);
  EXPECT_FALSE(status.ok());
  EXPECT_NE(status.message().find("segment of 50"), std::string::npos);
}

// The builder fed in chunks of any size gives the whole stream's PSD to the
// last bit (the same segments accumulated in the same order).
TEST(LogPsdTest, ChunksGiveTheWholeStreamsPsdExactly) {
  VelocityStream stream;
  std::mt19937_64 rng(4);
  std::normal_distribution<double> noise(0.0, 1.0);
  double t = 0.0;
  for (int i = 0; i < 2000; ++i) {
    t += (i == 700 || i == 1313) ? 0.2 : 0.01;
    stream.Append(t, noise(rng), 0.5 * noise(rng), std::sin(t) + noise(rng));
  }
  LogPsd whole;
  ASSERT_TRUE(ComputeLogPsd(stream, 100.0, 51, &whole).ok());
  EXPECT_EQ(whole.runs, 3);
  for (std::size_t chunk : {1, 7, 25, 26, 51, 52, 999, 5000}) {
    std::unique_ptr<LogPsdBuilder> builder;
    ASSERT_TRUE(LogPsdBuilder::Create(100.0, 51, &builder).ok());
    for (std::size_t at = 0; at < stream.size(); at += chunk) {
      const std::size_t n = std::min(chunk, stream.size() - at);
      builder->Add(stream.t_s.data() + at, stream.vx_mps.data() + at,
                   stream.vy_mps.data() + at, stream.vz_mps.data() + at, n);
    }
    LogPsd psd;
    ASSERT_TRUE(builder->Finish("s", &psd).ok());
    EXPECT_EQ(psd.psd_x, whole.psd_x) << chunk;
    EXPECT_EQ(psd.psd_y, whole.psd_y) << chunk;
    EXPECT_EQ(psd.psd_z, whole.psd_z) << chunk;
    EXPECT_EQ(psd.psd_sum, whole.psd_sum) << chunk;
    EXPECT_EQ(psd.segments, whole.segments);
    EXPECT_EQ(psd.runs, whole.runs);
    ASSERT_EQ(psd.dropouts.size(), 2u);
    EXPECT_EQ(psd.dropouts[1].index, whole.dropouts[1].index);
    EXPECT_EQ(psd.dropouts[1].index, 1313u);
  }
}

}  // namespace
}  // namespace lostplot
