// Tests of the calibrator: cut-off rules on known spectra, the 1.5 %
// threshold within one window on its own data, the fallback for sparse
// bins, faulty windows left out, and input errors.
#include "lostplot/calib/calibrator.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "lostplot/calib/speed_model.h"
#include "lostplot/detector/band_metrics.h"
#include "lostplot/detector/detector.h"

namespace lostplot::calib {
namespace {

// A table of windows with the given PSD rows (df = 1 Hz, 51 bins, 100 Hz).
WindowTable TableOf(const std::vector<std::vector<double>>& rows) {
  WindowTable t;
  t.sample_rate_hz = 100.0;
  t.bins = 51;
  t.bin_width_hz = 1.0;
  for (const auto& row : rows) {
    t.t_end_s.push_back(t.size());
    t.speed_mps.push_back(0.05);
    t.total_power_m2_s2.push_back(0.0);
    t.label.push_back(kLabelHealthy);
    t.input.push_back(0);
    t.psd.insert(t.psd.end(), row.begin(), row.end());
  }
  return t;
}

// A known motion spectrum: 1 at f <= 3 Hz, `floor` above.
std::vector<double> MotionSpectrum(double floor) {
  std::vector<double> s(51, floor);
  for (int k = 0; k <= 3; ++k) s[k] = 1.0;
  return s;
}

TEST(CalibratorTest, RelativeCutoffOfAKnownSpectrum) {
  // Total 4 + 47e-3; 0.5 % of it is 0.020235; the tail (51 - k) 1e-3 first
  // fits at k = 31.
  const WindowTable t = TableOf({MotionSpectrum(1e-3)});
  CutoffSpec spec;
  EXPECT_EQ(BinCutoffHz(t, {0}, spec), 31.0);
  // The median over windows decides: floors 1e-4, 1e-3, 1e-2 -> 1e-3.
  const WindowTable three = TableOf({MotionSpectrum(1e-2), MotionSpectrum(1e-4),
                                     MotionSpectrum(1e-3)});
  EXPECT_EQ(BinCutoffHz(three, {0, 1, 2}, spec), 31.0);
  // A larger fraction lowers the cut-off: 10 % of 4.047 -> tail <= 0.4047
  // at any k >= 4 (0.047).
  spec.fraction = 0.1;
  EXPECT_EQ(BinCutoffHz(t, {0}, spec), 4.0);
}

TEST(CalibratorTest, AbsoluteAndFixedCutoffs) {
  const WindowTable t = TableOf({MotionSpectrum(1e-6)});
  CutoffSpec spec;
  spec.rule = CutoffRule::kAbsolute;
  spec.power_m2_s2 = 1e-5;
  // Tail (51 - k) 1e-6 <= 1e-5 first at k = 41.
  EXPECT_EQ(BinCutoffHz(t, {0}, spec), 41.0);
  // A limit nothing meets gives fs/2.
  spec.power_m2_s2 = 1e-9;
  EXPECT_EQ(BinCutoffHz(t, {0}, spec), 50.0);
  spec.rule = CutoffRule::kFixed;
  spec.fixed_hz = 25.0;
  EXPECT_EQ(BinCutoffHz(t, {0}, spec), 25.0);
}

TEST(CalibratorTest, ExceedanceThresholdLetsThroughTheFraction) {
  std::vector<double> scores;
  for (int i = 0; i < 1000; ++i) scores.push_back(i * 1e-6);
  const double th = ExceedanceThreshold(scores, 0.015);
  int over = 0;
  for (double s : scores) over += s > th;
  EXPECT_EQ(over, 15);
  EXPECT_EQ(ExceedanceThreshold({}, 0.015), 0.0);
  EXPECT_EQ(ExceedanceThreshold({2.0}, 0.015), 2.0);
}

// A healthy stream at 100 Hz: speed sweeping 0.05..`top` m/s and back,
// motion at 1 Hz, and white noise whose level grows with speed (so bins
// differ), plus an optional label column.
VelocityStream SyntheticFlight(double seconds, double top_mps, unsigned seed,
                               double noise = 0.002) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> n01(0.0, 1.0);
  VelocityStream s;
  s.source = "synthetic" + std::to_string(seed);
  const int count = static_cast<int>(seconds * 100);
  for (int i = 0; i < count; ++i) {
    const double t = i * 0.01;
    const double phase = std::fabs(std::fmod(t / seconds * 2.0, 2.0) - 1.0);
    const double speed = 0.05 + (top_mps - 0.05) * (1.0 - phase);
    const double sigma = noise * (1.0 + speed);
    s.Append(t, speed + 0.05 * std::sin(2 * M_PI * t) + sigma * n01(rng),
             0.05 * std::cos(2 * M_PI * 0.7 * t) + sigma * n01(rng),
             sigma * n01(rng));
  }
  return s;
}

CalibratorOptions Options() {
  CalibratorOptions o;
  o.table_max_speed_mps = 1.0;
  return o;
}

// Runs the online detector over `stream` and counts flagged scored windows.
std::pair<int, int> Flagged(const DetectorConfig& config,
                            const VelocityStream& stream) {
  std::unique_ptr<Detector> d;
  EXPECT_TRUE(Detector::Create(config, &d).ok());
  int flagged = 0, scored = 0;
  for (std::size_t i = 0; i < stream.size(); ++i) {
    if (d->Push(stream.t_s[i], stream.vx_mps[i], stream.vy_mps[i],
                stream.vz_mps[i]) == Detector::PushResult::kDecision &&
        d->decision().scored()) {
      ++scored;
      flagged += d->decision().flagged;
    }
  }
  return {flagged, scored};
}

TEST(CalibratorTest, ThresholdFlagsTheFpRateOfItsOwnDataWithinOneWindow) {
  const VelocityStream a = SyntheticFlight(120, 0.8, 1);
  const VelocityStream b = SyntheticFlight(90, 0.6, 2);
  for (int variant = 0; variant < 3; ++variant) {
    CalibratorOptions o = Options();
    o.per_bin_threshold = variant >= 1;
    o.min_threshold_windows = 100;
    o.speed_model = variant == 2 && SpeedModelAvailable();
    DetectorConfig config;
    CalibrationSummary summary;
    const Status status = Calibrate({{&a, "a.csv", ""}, {&b, "b.csv", ""}}, o,
                                    &config, &summary);
    ASSERT_TRUE(status.ok()) << status.message();
    const auto [flagged, scored] = Flagged(config, a);
    const auto [flagged_b, scored_b] = Flagged(config, b);
    const int n = scored + scored_b;
    EXPECT_EQ(n, summary.healthy_windows);
    // Within one window of 1.5 % of the healthy windows (an independent count
    // through the online detector).
    EXPECT_LE(std::fabs(flagged + flagged_b - 0.015 * n), 1.0)
        << "variant " << variant << ": " << flagged + flagged_b << " of " << n;
    EXPECT_EQ(summary.flagged_healthy_windows, flagged + flagged_b);
    EXPECT_EQ(config.provenance.healthy_windows, n);
  }
}

TEST(CalibratorTest, EveryMeasuredBinSatisfiesItsRuleAndIsTheLowest) {
  const VelocityStream a = SyntheticFlight(150, 0.9, 3);
  DetectorConfig config;
  CalibrationSummary summary;
  ASSERT_TRUE(Calibrate({{&a, "a.csv", ""}}, Options(), &config, &summary).ok());
  // Recompute the rule from the analyzer's windows with BandPower.
  StreamAnalysis analysis;
  ASSERT_TRUE(AnalyzeStream(a, config.ToAnalyzerOptions(), true, &analysis).ok());
  int checked = 0;
  for (std::size_t b = 0; b < config.bins.size(); ++b) {
    const SpeedBin& bin = config.bins[b];
    if (bin.extrapolated) continue;
    std::vector<double> tail, total, below;
    const double df = analysis.bin_width_hz;
    for (std::size_t w = 0; w < analysis.windows.size(); ++w) {
      if (config.BinIndex(analysis.windows[w].speed_mps) != static_cast<int>(b)) {
        continue;
      }
      const double* psd = analysis.Psd(w);
      tail.push_back(BandPower(psd, analysis.bins, df, bin.cutoff_hz, 50.0));
      below.push_back(BandPower(psd, analysis.bins, df, bin.cutoff_hz - df, 50.0));
      total.push_back(BandPower(psd, analysis.bins, df, 0.0, 50.0));
    }
    ASSERT_EQ(static_cast<std::int64_t>(tail.size()), bin.healthy_windows);
    auto median = [](std::vector<double> v) {
      std::sort(v.begin(), v.end());
      const std::size_t n = v.size();
      return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
    };
    const double limit = 0.005 * median(total);
    EXPECT_LE(median(tail), limit * (1 + 1e-12)) << "bin " << b;
    if (bin.cutoff_hz > 0.0) {
      EXPECT_GT(median(below), limit) << "bin " << b << " not the lowest";
    }
    ++checked;
  }
  EXPECT_GE(checked, 5);
}

TEST(CalibratorTest, SparseBinsTakeTheNearestPopulatedBinBelow) {
  // Speeds reach 0.75 m/s only briefly: the top bins are sparse.
  const VelocityStream a = SyntheticFlight(100, 0.75, 4);
  CalibratorOptions o = Options();
  o.min_bin_windows = 60;
  DetectorConfig config;
  CalibrationSummary summary;
  ASSERT_TRUE(Calibrate({{&a, "a.csv", ""}}, o, &config, &summary).ok());
  ASSERT_EQ(config.bins.size(), 10u);  // Up to table_max_speed_mps = 1.
  int last_populated = -1, extrapolated = 0;
  for (std::size_t b = 0; b < config.bins.size(); ++b) {
    const SpeedBin& bin = config.bins[b];
    EXPECT_EQ(bin.extrapolated, bin.healthy_windows < 60) << b;
    if (!bin.extrapolated) {
      last_populated = static_cast<int>(b);
      EXPECT_EQ(bin.cutoff_source, BinSource::kMeasured);
      continue;
    }
    ++extrapolated;
    if (last_populated >= 0) {
      EXPECT_EQ(bin.cutoff_source, BinSource::kNearestBelow);
      EXPECT_EQ(bin.cutoff_hz, config.bins[last_populated].cutoff_hz) << b;
    } else {
      EXPECT_EQ(bin.cutoff_source, BinSource::kNearestAbove);
    }
  }
  EXPECT_GE(extrapolated, 3);
  EXPECT_EQ(config.fallback, FallbackMethod::kNearestBelow);
}

TEST(CalibratorTest, SpeedModelFillsSparseBinsNeverBelowTheBinBelow) {
  if (!SpeedModelAvailable()) GTEST_SKIP() << "built without Ceres";
  const VelocityStream a = SyntheticFlight(100, 0.75, 4);
  CalibratorOptions o = Options();
  o.min_bin_windows = 60;
  o.speed_model = true;
  DetectorConfig config;
  CalibrationSummary summary;
  ASSERT_TRUE(Calibrate({{&a, "a.csv", ""}}, o, &config, &summary).ok());
  EXPECT_TRUE(config.speed_model.present);
  EXPECT_EQ(config.fallback, FallbackMethod::kSpeedModel);
  double nearest_below = -1.0;
  for (const SpeedBin& bin : config.bins) {
    if (!bin.extrapolated) {
      nearest_below = bin.cutoff_hz;
      continue;
    }
    EXPECT_EQ(bin.cutoff_source, BinSource::kSpeedModel);
    EXPECT_GE(bin.cutoff_hz, nearest_below);
  }
}

TEST(CalibratorTest, FaultyWindowsAreLeftOutAndCounted) {
  VelocityStream a = SyntheticFlight(200, 0.5, 5);
  VelocityStream clean = a;
  a.label.assign(a.size(), kLabelHealthy);
  std::mt19937 rng(9);
  std::normal_distribution<double> n01(0.0, 1.0);
  // Seconds 20-30 are faulty and very noisy.
  for (std::size_t i = 2000; i < 3000; ++i) {
    a.label[i] = kLabelFaulty;
    a.vx_mps[i] += 0.5 * n01(rng);
  }
  DetectorConfig with_faults, reference;
  CalibrationSummary s1, s2;
  ASSERT_TRUE(Calibrate({{&a, "a.csv", ""}}, Options(), &with_faults, &s1).ok());
  ASSERT_TRUE(Calibrate({{&clean, "c.csv", ""}}, Options(), &reference, &s2).ok());
  EXPECT_EQ(s1.excluded_faulty_windows, 100);
  EXPECT_EQ(with_faults.provenance.inputs[0].excluded_faulty_windows, 100);
  EXPECT_EQ(s1.healthy_windows + 100, s1.windows);
  // The noise did not leak into the threshold: it stays near the clean one.
  // (The 10 windows after the stretch still look back into it but are
  // labelled by their last 0.1 s; they are 0.5 % of the windows, below the
  // 1.5 % that may exceed.)
  EXPECT_LT(with_faults.threshold_m2_s2, 20.0 * reference.threshold_m2_s2);
}

TEST(CalibratorTest, InputErrorsAreReported) {
  const VelocityStream a = SyntheticFlight(30, 0.5, 6);
  VelocityStream fast;
  for (int i = 0; i < 6000; ++i) fast.Append(i * 0.005, 0.1, 0.0, 0.0);
  DetectorConfig config;
  CalibrationSummary summary;
  Status s = Calibrate({{&a, "a.csv", ""}, {&fast, "fast.csv", ""}}, Options(),
                       &config, &summary);
  EXPECT_EQ(s.code(), StatusCode::kInputError);
  EXPECT_NE(s.message().find("fast.csv: sample rate 200 Hz"), std::string::npos)
      << s.message();
  EXPECT_NE(s.message().find("100 Hz"), std::string::npos) << s.message();
  s = Calibrate({}, Options(), &config, &summary);
  EXPECT_FALSE(s.ok());
  CalibratorOptions bad = Options();
  bad.fp_rate = 0.7;
  s = Calibrate({{&a, "a.csv", ""}}, bad, &config, &summary);
  EXPECT_NE(s.message().find("--fp-rate"), std::string::npos) << s.message();
  CalibratorOptions many = Options();
  many.min_bin_windows = 100000;
  s = Calibrate({{&a, "a.csv", ""}}, many, &config, &summary);
  EXPECT_NE(s.message().find("no speed bin holds"), std::string::npos)
      << s.message();
}

}  // namespace
}  // namespace lostplot::calib
