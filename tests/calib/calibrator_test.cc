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

// The paper's rules (relative cut-off, windows pooling, one threshold
// beyond the calibrated speeds), which these tests pin; the default rule is
// tested in detectable_test.cc.
CalibratorOptions Options() {
  CalibratorOptions o;
  o.cutoff = CutoffSpec{};
  o.threshold_pooling = ThresholdPooling::kWindows;
  o.scale_beyond_calibrated_speeds = false;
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

// Log-normal ratios: flight j's log r ~ N(offsets[j], 1), n per flight.
void FlightsOfRatios(const std::vector<double>& offsets, int n, unsigned seed,
                     std::vector<double>* ratios, std::vector<int>* flight,
                     int first_id = 3) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> n01(0.0, 1.0);
  for (std::size_t j = 0; j < offsets.size(); ++j) {
    for (int i = 0; i < n; ++i) {
      ratios->push_back(std::exp(offsets[j] + n01(rng)));
      flight->push_back(static_cast<int>(10 * j) + first_id);  // Any ids.
    }
  }
}

// FlightPoolingFactor's results at fp-rate 1.5 %.
struct Pooling {
  bool ok = false;
  double factor = 0.0, spread = 0.0;
  std::int64_t flights = 0;
};
Pooling Pool(const std::vector<double>& r, const std::vector<int>& flight,
             std::int64_t min_flight_windows = 200) {
  Pooling p;
  p.ok = FlightPoolingFactor(r, flight, 0.015, min_flight_windows, &p.factor,
                             &p.flights, &p.spread);
  return p;
}

TEST(FlightPoolingTest, AlikeFlightsGiveNoSpreadAndTheNominalRate) {
  // GIVEN six flights from one distribution
  std::vector<double> r;
  std::vector<int> flight;
  FlightsOfRatios({0, 0, 0, 0, 0, 0}, 5000, 11, &r, &flight);
  // WHEN the flights-pooling factor is found
  const Pooling p = Pool(r, flight);
  ASSERT_TRUE(p.ok);
  // THEN the between-flight spread is (nearly) nothing but sampling noise
  EXPECT_EQ(p.flights, 6);
  EXPECT_LT(p.spread, 0.08);
  // AND the factor is the 98.5 % quantile of N(0, 1): exp(2.1701)
  EXPECT_NEAR(std::log(p.factor), 2.1701, 0.08);
  int over = 0;
  for (double x : r) over += x > p.factor;
  EXPECT_NEAR(over / static_cast<double>(r.size()), 0.015, 0.002);
}

TEST(FlightPoolingTest, UnlikeFlightsRaiseTheThresholdToTheNewFlightsQuantile) {
  // GIVEN eight flights whose effects have sd 0.5 (a known answer: a new
  // flight's log r ~ N(0, 1 + 0.5^2 (1 + 1/8)), so its 98.5 % quantile is
  // 2.1701 sqrt(1.28125) = 2.456)
  std::vector<double> offsets = {-1.5, -1, -0.5, 0, 0, 0.5, 1, 1.5};
  double sd = 0.0;
  for (double o : offsets) sd += o * o / 7.0;
  for (double& o : offsets) o *= 0.5 / std::sqrt(sd);
  std::vector<double> r;
  std::vector<int> flight;
  FlightsOfRatios(offsets, 20000, 12, &r, &flight);
  const Pooling p = Pool(r, flight);
  ASSERT_TRUE(p.ok);
  EXPECT_EQ(p.flights, 8);
  EXPECT_NEAR(p.spread, 0.5 * std::sqrt(1.125), 0.05);
  EXPECT_NEAR(std::log(p.factor), 2.456, 0.06);
  // AND it is above the windows-pooled quantile of the same ratios
  EXPECT_GT(p.factor, ExceedanceThreshold(r, 0.015));
}

TEST(FlightPoolingTest, AFlightWithoutFloorIsLeftOut) {
  // GIVEN two ordinary flights and one whose ratios are all 0 (a constant
  // log: no high-frequency power at all)
  std::vector<double> r;
  std::vector<int> flight;
  FlightsOfRatios({0, 0}, 3000, 15, &r, &flight);
  for (int i = 0; i < 3000; ++i) {
    r.push_back(0.0);
    flight.push_back(99);
  }
  const Pooling p = Pool(r, flight);
  ASSERT_TRUE(p.ok);
  // THEN it neither counts nor makes the threshold unbounded
  EXPECT_EQ(p.flights, 2);
  EXPECT_LT(p.spread, 0.1);
  EXPECT_NEAR(std::log(p.factor), 2.1701, 0.1);
}

TEST(FlightPoolingTest, NeedsTwoFlightsWithEnoughWindows) {
  std::vector<double> r;
  std::vector<int> flight;
  FlightsOfRatios({0, 1}, 150, 13, &r, &flight);
  FlightsOfRatios({0}, 500, 14, &r, &flight, 100);
  double factor = 7.0, spread = 7.0;
  std::int64_t flights = 7;
  // Only one flight (the 500-window one) reaches 200 windows.
  EXPECT_FALSE(FlightPoolingFactor(r, flight, 0.015, 200, &factor, &flights,
                                   &spread));
  EXPECT_EQ(factor, 7.0);
  const Pooling p = Pool(r, flight, 100);
  EXPECT_TRUE(p.ok);
  EXPECT_EQ(p.flights, 3);
}

TEST(CalibratorTest, FlightsPoolingAndTheHeldOutCheckOnAlikeAndUnlikeFlights) {
  // GIVEN three alike flights and one whose noise floor is 3 times higher
  const VelocityStream a = SyntheticFlight(120, 0.8, 21);
  const VelocityStream b = SyntheticFlight(120, 0.8, 22);
  const VelocityStream c = SyntheticFlight(120, 0.8, 23);
  const VelocityStream loud = SyntheticFlight(120, 0.8, 24, 0.006);
  CalibratorOptions o = Options();
  DetectorConfig windows, flights;
  CalibrationSummary sw, sf;
  ASSERT_TRUE(Calibrate({{&a, "a", ""}, {&b, "b", ""}, {&c, "c", ""}}, o,
                        &windows, &sw).ok());
  // THEN the held-out check of alike flights is near the nominal rate
  ASSERT_EQ(sw.held_out_inputs, 3);
  for (const InputProvenance& in : windows.provenance.inputs) {
    EXPECT_NEAR(in.held_out_flagged_fraction, 0.015, 0.015) << in.path;
  }
  EXPECT_EQ(windows.threshold_pooling, ThresholdPooling::kWindows);
  // AND flights pooling of alike flights stays close to the nominal rate on
  // its own data
  o.threshold_pooling = ThresholdPooling::kFlights;
  o.min_flight_windows = 100;
  ASSERT_TRUE(Calibrate({{&a, "a", ""}, {&b, "b", ""}, {&c, "c", ""}}, o,
                        &flights, &sf).ok());
  EXPECT_TRUE(sf.flights_pooled);
  EXPECT_EQ(flights.threshold_pooling, ThresholdPooling::kFlights);
  EXPECT_EQ(flights.pooling_flights, 3);
  EXPECT_NEAR(sf.calibration_flagged_fraction, 0.015, 0.006);
  // WHEN the loud flight joins
  DetectorConfig mixed_w, mixed_f;
  CalibrationSummary smw, smf;
  o.threshold_pooling = ThresholdPooling::kWindows;
  ASSERT_TRUE(Calibrate({{&a, "a", ""}, {&b, "b", ""}, {&loud, "loud", ""}}, o,
                        &mixed_w, &smw).ok());
  o.threshold_pooling = ThresholdPooling::kFlights;
  ASSERT_TRUE(Calibrate({{&a, "a", ""}, {&b, "b", ""}, {&loud, "loud", ""}}, o,
                        &mixed_f, &smf).ok());
  // THEN the held-out check shows the loud flight far above the nominal rate
  EXPECT_GT(mixed_w.provenance.inputs[2].held_out_flagged_fraction, 0.2);
  EXPECT_GT(smw.held_out_mean_fraction, 2 * 0.015);
  // AND flights pooling raises the threshold by its factor, above the
  // windows-pooled one, flagging less than the nominal rate of its own data
  EXPECT_GT(mixed_f.flight_spread_log, 0.3);
  EXPECT_GT(mixed_f.flight_factor, 1.0);
  EXPECT_DOUBLE_EQ(mixed_f.threshold_m2_s2,
                   mixed_w.threshold_m2_s2 * mixed_f.flight_factor);
  EXPECT_LT(smf.calibration_flagged_fraction, 0.015);
  // AND the held-out check can be switched off; one input has none
  o.held_out_check = false;
  DetectorConfig off;
  CalibrationSummary soff;
  ASSERT_TRUE(Calibrate({{&a, "a", ""}, {&b, "b", ""}}, o, &off, &soff).ok());
  EXPECT_EQ(soff.held_out_inputs, 0);
  EXPECT_TRUE(std::isnan(off.provenance.inputs[0].held_out_flagged_fraction));
  // AND flights pooling of a single input falls back to windows, saying so
  ASSERT_TRUE(Calibrate({{&a, "a", ""}}, o, &off, &soff).ok());
  EXPECT_FALSE(soff.flights_pooled);
  EXPECT_EQ(off.threshold_pooling, ThresholdPooling::kWindows);
  EXPECT_NE(soff.flights_note.find("fewer than two"), std::string::npos);
}

TEST(CalibratorTest, HeldOutCheckOfManyInputsLeavesOutFolds) {
  // GIVEN twelve alike inputs (more than kHeldOutFolds)
  std::vector<VelocityStream> streams;
  for (unsigned i = 0; i < 12; ++i) streams.push_back(SyntheticFlight(40, 0.8, 40 + i));
  std::vector<CalibrationInput> inputs;
  for (const VelocityStream& s : streams) inputs.push_back({&s, s.source, ""});
  DetectorConfig config;
  CalibrationSummary summary;
  ASSERT_TRUE(Calibrate(inputs, Options(), &config, &summary).ok());
  // THEN ten calibrations measured every input, near the nominal rate
  EXPECT_EQ(summary.held_out_folds, kHeldOutFolds);
  EXPECT_EQ(summary.held_out_inputs, 12);
  EXPECT_NEAR(summary.held_out_mean_fraction, 0.015, 0.01);
  for (const InputProvenance& in : config.provenance.inputs) {
    EXPECT_FALSE(std::isnan(in.held_out_flagged_fraction)) << in.path;
  }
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
  // The library names the option's field, not a command-line flag.
  EXPECT_EQ(s.message(), "fp_rate must be in (0, 0.5], got 0.7");
  CalibratorOptions many = Options();
  many.min_bin_windows = 100000;
  s = Calibrate({{&a, "a.csv", ""}}, many, &config, &summary);
  EXPECT_NE(s.message().find("no speed bin holds"), std::string::npos)
      << s.message();
}

}  // namespace
}  // namespace lostplot::calib
