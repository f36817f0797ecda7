// Tests of the default label-free rule (calib/DETECTABLE.md): the detectable
// shared cut-off on synthetic healthy flights whose motion band and noise
// floor are known, the detectability level d it reports, the threshold meant
// for the next flight, the thresholds beyond the calibrated speeds, and the
// errors and fallbacks.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "lostplot/calib/calibrator.h"
#include "lostplot/detector/band_metrics.h"
#include "lostplot/detector/detector.h"
#include "lostplot/detector/detector_config.h"

namespace lostplot::calib {
namespace {

constexpr double kRateHz = 100.0;
constexpr double kMotionTopHz = 8.0;  // Manoeuvres fill 0.3 .. 8 Hz.

// A healthy flight at 100 Hz: speed around `speed_mps`, manoeuvres of
// `motion_mps` amplitude at 0.3 .. 8 Hz (a sum of tones with random phases)
// and white estimator noise of `noise_mps` per axis; plus white noise of
// `added_mps` per axis (the disturbance) when positive.
VelocityStream HealthyFlight(double seconds, unsigned seed, double noise_mps,
                             double added_mps = 0.0, double speed_mps = 0.5,
                             double motion_mps = 0.05) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> n01(0.0, 1.0);
  std::uniform_real_distribution<double> phase(0.0, 2.0 * M_PI);
  std::vector<double> tone_hz, tone_phase[3];
  for (double f = 0.3; f <= kMotionTopHz; f += 0.35) {
    tone_hz.push_back(f);
    for (auto& p : tone_phase) p.push_back(phase(rng));
  }
  VelocityStream s;
  s.source = "flight" + std::to_string(seed);
  const int count = static_cast<int>(seconds * kRateHz);
  for (int i = 0; i < count; ++i) {
    const double t = i / kRateHz;
    double v[3] = {speed_mps, 0.0, 0.0};
    for (int a = 0; a < 3; ++a) {
      for (std::size_t j = 0; j < tone_hz.size(); ++j) {
        v[a] += motion_mps / std::sqrt(tone_hz.size()) *
                std::sin(2.0 * M_PI * tone_hz[j] * t + tone_phase[a][j]);
      }
      v[a] += noise_mps * n01(rng) + added_mps * n01(rng);
    }
    s.Append(t, v[0], v[1], v[2]);
  }
  return s;
}

CalibratorOptions Defaults() {
  CalibratorOptions o;
  o.table_max_speed_mps = 2.0;
  return o;
}

// Fraction of a stream's scored windows that `config` flags.
double FlaggedFraction(const DetectorConfig& config, const VelocityStream& stream) {
  std::unique_ptr<Detector> d;
  EXPECT_TRUE(Detector::Create(config, &d).ok());
  int flagged = 0, scored = 0;
  for (std::size_t i = 0; i < stream.size(); ++i) {
    if (d->Push(stream.t_s[i], stream.vx_mps[i], stream.vy_mps[i], stream.vz_mps[i]) ==
            Detector::PushResult::kDecision &&
        d->decision().scored()) {
      ++scored;
      flagged += d->decision().flagged;
    }
  }
  return scored > 0 ? static_cast<double>(flagged) / scored : 0.0;
}

struct Learned {
  DetectorConfig config;
  CalibrationSummary summary;
  Status status;
};

Learned Learn(const std::vector<const VelocityStream*>& flights,
              const CalibratorOptions& options = Defaults()) {
  std::vector<CalibrationInput> inputs;
  for (const VelocityStream* f : flights) inputs.push_back({f, f->source, ""});
  Learned l;
  l.status = Calibrate(inputs, options, &l.config, &l.summary);
  return l;
}

TEST(DetectableCutoffTest, TailPowerOfTheDisturbances) {
  // fs = 100 Hz, L = 50: bins 0 .. 25 of 2 Hz, bin 25 the Nyquist bin (half
  // weight): white noise adds fs/2 - f + df/2 to the tail from f.
  EXPECT_DOUBLE_EQ(DisturbanceTailPower(Disturbance::kWhite, 5, 2.0, 26, 50.0), 41.0);
  EXPECT_DOUBLE_EQ(DisturbanceTailPower(Disturbance::kWhite, 24, 2.0, 26, 50.0), 3.0);
  double jumps = 0.5 / (50.0 * 50.0);
  for (int j = 5; j < 25; ++j) jumps += 1.0 / (2.0 * j * 2.0 * j);
  EXPECT_DOUBLE_EQ(DisturbanceTailPower(Disturbance::kJumps, 5, 2.0, 26, 50.0), 2.0 * jumps);
  EXPECT_EQ(DisturbanceTailPower(Disturbance::kWhite, 0, 2.0, 26, 50.0), 0.0);
  EXPECT_EQ(DisturbanceTailPower(Disturbance::kJumps, 25, 2.0, 26, 50.0), 0.0);
  // fs = 30 Hz, L = 15 (odd): bins 0 .. 7, the last at 14 Hz is a full bin
  // and a candidate; the tail from it is again fs/2 - f + df/2 = 2 Hz wide.
  EXPECT_DOUBLE_EQ(DisturbanceTailPower(Disturbance::kWhite, 7, 2.0, 8, 15.0), 2.0);
  // The white tail power matches what BandPower sums over a flat PSD of
  // unit level with the half Nyquist bin.
  std::vector<double> flat(26, 1.0);
  flat[25] = 0.5;
  EXPECT_DOUBLE_EQ(lostplot::BandPower(flat.data(), 26, 2.0, 10.0, 50.0),
                   DisturbanceTailPower(Disturbance::kWhite, 5, 2.0, 26, 50.0));
}

TEST(DetectableCutoffTest, ChoosesTheMinimaxRegretCandidate) {
  // A flat threshold over a median that falls with f: white noise prefers
  // the lowest f where T - m is small against fs/2 - f.
  const int n = 51;
  std::vector<double> threshold(n), median(n);
  for (int k = 0; k < n; ++k) {
    const double f = k;
    // Motion (1/f^4 above 5 Hz) over a white floor of 1e-6 per Hz.
    const double motion = f <= 5.0 ? 1.0 : std::pow(5.0 / f, 4.0);
    median[k] = motion * (50.0 - f) * 1e-3 + 1e-6 * (50.0 - f);
    threshold[k] = 3.0 * median[k];
  }
  const DetectableCutoff c = ChooseDetectableCutoff(
      threshold, median, 1.0, 50.0, {Disturbance::kWhite, Disturbance::kJumps});
  // White noise alone (the default) prefers a cut-off at least as high.
  const DetectableCutoff white_only = ChooseDetectableCutoff(threshold, median, 1.0, 50.0);
  EXPECT_GE(white_only.bin, c.bin);
  EXPECT_EQ(white_only.regret, 1.0);
  ASSERT_GE(c.bin, 1);
  EXPECT_GE(c.regret, 1.0);
  EXPECT_GE(c.runner_up_regret, c.regret);
  // The regret is attained: recompute it by brute force.
  double best_white = INFINITY, best_jump = INFINITY;
  auto white_gain = [&](int k) { return DisturbanceTailPower(Disturbance::kWhite, k, 1.0, n, 50.0); };
  auto jump_gain = [&](int k) { return DisturbanceTailPower(Disturbance::kJumps, k, 1.0, n, 50.0); };
  for (int k = 1; k < n - 1; ++k) {
    EXPECT_DOUBLE_EQ(white_gain(k), 50.5 - k);
    best_white = std::min(best_white, (threshold[k] - median[k]) / white_gain(k));
    best_jump = std::min(best_jump, (threshold[k] - median[k]) / jump_gain(k));
  }
  const int k = c.bin;
  const double white = (threshold[k] - median[k]) / white_gain(k);
  const double jump = (threshold[k] - median[k]) / jump_gain(k);
  EXPECT_NEAR(c.regret, std::max(white / best_white, jump / best_jump), 1e-12);
  EXPECT_NEAR(c.level[0], white, 1e-15);
  for (int other = 1; other < n - 1; ++other) {
    const double w = (threshold[other] - median[other]) / white_gain(other);
    const double j = (threshold[other] - median[other]) / jump_gain(other);
    EXPECT_GE(std::max(w / best_white, j / best_jump), c.regret - 1e-12) << other;
  }
  // No candidate holds power: no cut-off.
  EXPECT_EQ(ChooseDetectableCutoff(std::vector<double>(n, 0.0), std::vector<double>(n, 0.0),
                                   1.0, 50.0)
                .bin,
            -1);
}

TEST(DetectableCutoffTest, PerFlightMinimaxRegretAgainstTheEnvelope) {
  // Two flights of median 1 whose white-noise levels d_j(k) are least at
  // k = 2 (flight A) and k = 6 (flight B, ten times louder): the envelope of
  // their quantiles against the pooled median follows B and takes 6; the
  // per-flight minimax regret, 1 + 0.1 (k - 2)^2 against 1 + 0.1 (k - 6)^2,
  // takes the middle, 4 (regret 1.4, runner-up 1.9 at 3 and 5).
  const int n = 21;
  const double df = 1.0, nyquist = 20.0;
  auto g = [&](int k) { return DisturbanceTailPower(Disturbance::kWhite, k, df, n, nyquist); };
  std::vector<std::vector<double>> q(2, std::vector<double>(n, 0.0)), m(2, std::vector<double>(n, 1.0));
  std::vector<double> threshold(n, 0.0), median(n, 1.0);
  for (int k = 1; k < n; ++k) {
    if (!(g(k) > 0.0)) continue;
    q[0][k] = 1.0 + (1.0 + 0.1 * (k - 2) * (k - 2)) * g(k);
    q[1][k] = 1.0 + 10.0 * (1.0 + 0.1 * (k - 6) * (k - 6)) * g(k);
    threshold[k] = std::max(q[0][k], q[1][k]);
  }
  const DetectableCutoff envelope = ChooseDetectableCutoff(threshold, median, df, nyquist);
  EXPECT_EQ(envelope.bin, 6);
  EXPECT_FALSE(envelope.per_flight);
  const DetectableCutoff c =
      ChooseDetectableCutoff(threshold, median, df, nyquist, {Disturbance::kWhite}, 0.0, q, m);
  EXPECT_EQ(c.bin, 4);
  EXPECT_TRUE(c.per_flight);
  EXPECT_EQ(c.flights, 2);
  EXPECT_EQ(c.degenerate_flights, 0);
  EXPECT_NEAR(c.regret, 1.4, 1e-12);
  EXPECT_NEAR(c.runner_up_regret, 1.9, 1e-12);
  // The levels reported are the envelope's at the chosen bin.
  EXPECT_NEAR(c.level[0], (threshold[4] - 1.0) / g(4), 1e-12);
  // A third flight whose quantile equals its median at one candidate has no
  // regret there (0 / 0): it is left out, and the choice stands.
  std::vector<std::vector<double>> q3 = q, m3 = m;
  q3.push_back(q[0]);
  m3.push_back(m[0]);
  q3[2][9] = m3[2][9];
  const DetectableCutoff left_out =
      ChooseDetectableCutoff(threshold, median, df, nyquist, {Disturbance::kWhite}, 0.0, q3, m3);
  EXPECT_EQ(left_out.bin, 4);
  EXPECT_EQ(left_out.flights, 2);
  EXPECT_EQ(left_out.degenerate_flights, 1);
  // With fewer than two flights left: the envelope rule.
  q3[1][9] = m3[1][9];
  const DetectableCutoff fallback =
      ChooseDetectableCutoff(threshold, median, df, nyquist, {Disturbance::kWhite}, 0.0, q3, m3);
  EXPECT_EQ(fallback.bin, envelope.bin);
  EXPECT_FALSE(fallback.per_flight);
  const DetectableCutoff one = ChooseDetectableCutoff(
      threshold, median, df, nyquist, {Disturbance::kWhite}, 0.0, {q[0]}, {m[0]});
  EXPECT_EQ(one.bin, envelope.bin);
  EXPECT_FALSE(one.per_flight);
}

TEST(DetectableCutoffTest, PicksACutoffAboveTheMotionBand) {
  const VelocityStream a = HealthyFlight(120, 1, 0.003);
  const VelocityStream b = HealthyFlight(120, 2, 0.003);
  const VelocityStream c = HealthyFlight(120, 3, 0.003);
  const Learned l = Learn({&a, &b, &c});
  ASSERT_TRUE(l.status.ok()) << l.status.message();
  EXPECT_EQ(l.config.cutoff.rule, CutoffRule::kDetectable);
  const double cutoff_hz = l.config.bins[5].cutoff_hz;
  EXPECT_GT(cutoff_hz, kMotionTopHz + 1.0);
  EXPECT_LT(cutoff_hz, kRateHz / 2.0);
  // One cut-off for every bin, measured or extrapolated.
  for (const SpeedBin& bin : l.config.bins) EXPECT_EQ(bin.cutoff_hz, cutoff_hz);
  EXPECT_EQ(l.summary.detectable_flights, 3);
  // Chosen by the default, the per-flight minimax regret over the three.
  EXPECT_TRUE(l.summary.detectable.per_flight);
  EXPECT_EQ(l.summary.detectable.flights, 3);
}

TEST(DetectableCutoffTest, WhiteNoiseOfTheReportedLevelIsFlagged) {
  const double noise = 0.003;
  const VelocityStream a = HealthyFlight(120, 11, noise);
  const VelocityStream b = HealthyFlight(120, 12, noise);
  const VelocityStream c = HealthyFlight(120, 13, noise);
  const Learned l = Learn({&a, &b, &c});
  ASSERT_TRUE(l.status.ok()) << l.status.message();
  // d is the one-sided density summed over the three axes: per axis
  // sigma^2 = d fs / 6.
  const double d = l.summary.detectable.level[static_cast<int>(Disturbance::kWhite)];
  ASSERT_GT(d, 0.0);
  auto sigma_of = [&](double level) { return std::sqrt(level * kRateHz / 6.0); };
  // The threshold meant for the next flight is at least the proxy the level
  // was computed with, so 1.2 d is compared with a possibly higher final
  // threshold: say by how much.
  std::printf("[ detectable ] cut-off %.1f Hz, d = %.3g (m/s)^2/Hz, sigma %.3g m/s per axis, "
              "threshold factor %.3f\n",
              l.config.bins[5].cutoff_hz, d, sigma_of(d), l.config.flight_factor);
  const VelocityStream louder = HealthyFlight(120, 14, noise, sigma_of(1.2 * d));
  const VelocityStream quieter = HealthyFlight(120, 14, noise, sigma_of(0.8 * d));
  const VelocityStream healthy = HealthyFlight(120, 14, noise);
  const double at_12 = FlaggedFraction(l.config, louder);
  const double at_08 = FlaggedFraction(l.config, quieter);
  const double none = FlaggedFraction(l.config, healthy);
  std::printf("[ detectable ] flagged: healthy %.3f, 0.8 d %.3f, 1.2 d %.3f\n", none, at_08, at_12);
  EXPECT_GT(at_12, 0.5);
  EXPECT_LT(at_08, 0.5);
  EXPECT_LE(none, 0.03);
}

TEST(NextFlightThresholdTest, ALouderCalibrationFlightRaisesTheThreshold) {
  const VelocityStream a = HealthyFlight(100, 21, 0.003);
  const VelocityStream b = HealthyFlight(100, 22, 0.003);
  const VelocityStream loud = HealthyFlight(100, 23, 0.006);
  CalibratorOptions o = Defaults();
  o.cutoff.rule = CutoffRule::kFixed;  // Same score for both calibrations.
  o.cutoff.fixed_hz = 20.0;
  const Learned two = Learn({&a, &b}, o);
  const Learned three = Learn({&a, &b, &loud}, o);
  ASSERT_TRUE(two.status.ok() && three.status.ok());
  EXPECT_EQ(three.config.threshold_pooling, ThresholdPooling::kNextFlight);
  EXPECT_GT(three.config.threshold_m2_s2, 2.0 * two.config.threshold_m2_s2);
  // Every calibration flight, alone, is flagged at most fp_rate (+ one window).
  for (const VelocityStream* f : {&a, &b, &loud}) {
    EXPECT_LE(FlaggedFraction(three.config, *f), 0.015 + 1.0 / 990) << f->source;
  }
  // The windows' quantile (the paper's) lets the loud flight through more.
  o.threshold_pooling = ThresholdPooling::kWindows;
  const Learned windows = Learn({&a, &b, &loud}, o);
  ASSERT_TRUE(windows.status.ok());
  EXPECT_GT(FlaggedFraction(windows.config, loud), 0.03);
}

TEST(NextFlightThresholdTest, OneFlightFallsBackToTheWindowsQuantileAndSaysSo) {
  const VelocityStream a = HealthyFlight(100, 31, 0.003);
  const Learned one = Learn({&a});
  ASSERT_TRUE(one.status.ok());
  EXPECT_EQ(one.config.threshold_pooling, ThresholdPooling::kWindows);
  EXPECT_NE(one.summary.flights_note.find("fewer than two"), std::string::npos);
  EXPECT_EQ(one.summary.detectable_flights, 0);
  EXPECT_NEAR(one.summary.calibration_flagged_fraction, 0.015, 1.0 / 990);
}

TEST(NextFlightThresholdTest, FactorIsTheLargerOfEnvelopeAndPooling) {
  // Two flights of ratios 0..1 and 0..3: the louder flight's own quantile
  // is the envelope.
  std::vector<double> ratio;
  std::vector<int> flight;
  for (int j = 0; j < 2; ++j) {
    for (int i = 0; i < 1000; ++i) {
      ratio.push_back((j == 0 ? 1.0 : 3.0) * (i + 1) / 1000.0);
      flight.push_back(j);
    }
  }
  double factor = 0.0, spread = 0.0, pooled = 0.0, pooled_spread = 0.0;
  std::int64_t flights = 0, pooled_flights = 0;
  ASSERT_TRUE(NextFlightFactor(ratio, flight, 0.015, 200, &factor, &flights, &spread));
  ASSERT_TRUE(FlightPoolingFactor(ratio, flight, 0.015, 200, &pooled, &pooled_flights,
                                  &pooled_spread));
  const double envelope = 3.0 * 985 / 1000.0;
  EXPECT_DOUBLE_EQ(factor, std::max(envelope, pooled));
  EXPECT_GE(factor, envelope);
  EXPECT_EQ(flights, 2);
  EXPECT_FALSE(NextFlightFactor(ratio, flight, 0.015, 5000, &factor, &flights, &spread));
}

// The pooling factor from a histogram's windows (calibrate and the
// statistics alike): the spread values stay in their buckets and rise, and
// the threshold unit x F does not depend on the unit, so two sides with
// different windows' quantiles but the same histograms set the same
// threshold where F sets it.
TEST(NextFlightThresholdTest, PoolingFactorOnTheGridDoesNotDependOnTheUnit) {
  const LogGrid grid(LogGridSpec{});
  std::mt19937 rng(21);
  std::lognormal_distribution<double> floor_a(std::log(1e-5), 0.5), floor_b(std::log(3e-5), 0.6);
  std::vector<std::vector<std::int64_t>> counts(3, std::vector<std::int64_t>(grid.buckets(), 0));
  for (int j = 0; j < 3; ++j) {
    for (int i = 0; i < 900; ++i) ++counts[j][grid.BucketOf(j == 1 ? floor_b(rng) : floor_a(rng))];
  }
  for (int q = 1; q < grid.buckets() - 1; ++q) {
    for (std::int64_t n = 0; n < 3; ++n) {
      const double v = grid.Spread(q, n, 3);
      EXPECT_EQ(grid.BucketOf(v), q) << q;
      if (n > 0) {
        EXPECT_GT(v, grid.Spread(q, n - 1, 3));
      }
    }
    EXPECT_NEAR(grid.Spread(q, 0, 1) / grid.BucketValue(q), 1.0, 1e-12);
  }
  EXPECT_EQ(grid.Spread(0, 0, 5), 0.0);
  double threshold[2] = {0.0, 0.0};
  const double unit[2] = {2.1e-5, 2.1e-5 * 1.0116};  // T0 exact and at a bucket's middle.
  for (int side = 0; side < 2; ++side) {
    std::vector<double> ratio;
    std::vector<int> flight;
    for (int j = 0; j < 3; ++j) {
      AppendSpreadRatios(grid, counts[j].data(), unit[side], j, &ratio, &flight);
    }
    ASSERT_EQ(ratio.size(), 2700u);
    double factor = 0.0, spread = 0.0;
    std::int64_t flights = 0;
    ASSERT_TRUE(FlightPoolingFactor(ratio, flight, 0.015, 200, &factor, &flights, &spread));
    EXPECT_EQ(flights, 3);
    EXPECT_GT(spread, 0.0);  // Flight 1 is louder: a between-flight spread.
    threshold[side] = unit[side] * factor;
  }
  EXPECT_NEAR(threshold[1] / threshold[0], 1.0, 1e-9);
}

TEST(BeyondCalibratedSpeedsTest, ThresholdGrowsWithSpeedSquared) {
  DetectorConfig c;
  c.threshold_m2_s2 = 1e-3;
  for (int b = 0; b < 10; ++b) {
    SpeedBin bin;
    bin.speed_min_mps = 0.5 * b;
    bin.speed_max_mps = 0.5 * (b + 1);
    bin.threshold_m2_s2 = NAN;
    bin.extrapolated = b == 0 || b >= 4;  // Measured: bins 1..3, to 2 m/s.
    c.bins.push_back(bin);
  }
  ScaleThresholdsBeyondCalibratedSpeeds(&c);
  EXPECT_EQ(c.BinThreshold(0), 1e-3);  // Below every measured bin: kept.
  for (int b = 1; b <= 3; ++b) EXPECT_EQ(c.BinThreshold(b), 1e-3);
  for (int b = 4; b < 10; ++b) {
    const double ratio = 0.5 * (b + 1) / 2.0;
    EXPECT_NEAR(c.BinThreshold(b), 1e-3 * ratio * ratio, 1e-15) << b;
  }
}

TEST(BeyondCalibratedSpeedsTest, FasterHealthyFlightIsNotFlaggedThere) {
  // Calibrated at 0.5 m/s (bins up to 0.6 m/s); a healthy flight at 1.5
  // m/s, in extrapolated bins, twice as loud (4x the tail power, below the
  // (1.6 / 0.6)^2 = 7.1 the rule allows there).
  const VelocityStream a = HealthyFlight(100, 41, 0.003);
  const VelocityStream b = HealthyFlight(100, 42, 0.003);
  const VelocityStream fast = HealthyFlight(100, 43, 0.006, 0.0, 1.5, 0.1);
  const Learned scaled = Learn({&a, &b});
  CalibratorOptions global = Defaults();
  global.scale_beyond_calibrated_speeds = false;
  const Learned same = Learn({&a, &b}, global);
  ASSERT_TRUE(scaled.status.ok() && same.status.ok());
  EXPECT_TRUE(scaled.config.IsExtrapolated(1.5));
  const double with_scaling = FlaggedFraction(scaled.config, fast);
  const double without = FlaggedFraction(same.config, fast);
  std::printf("[ beyond ] healthy faster, louder flight flagged: %.3f scaled, %.3f one threshold\n",
              with_scaling, without);
  EXPECT_GT(without, 0.5);
  EXPECT_LE(with_scaling, 0.03);
  // A real disturbance there is still seen: 0.03 m/s of added noise.
  const VelocityStream broken = HealthyFlight(100, 44, 0.006, 0.03, 1.5, 0.1);
  EXPECT_GT(FlaggedFraction(scaled.config, broken), 0.9);
}

TEST(DetectableCutoffTest, NoPowerAboveAnyCutoffIsAnInputError) {
  VelocityStream flat;
  flat.source = "flat";
  for (int i = 0; i < 3000; ++i) flat.Append(i / kRateHz, 1.0, 0.0, 0.0);
  const Learned l = Learn({&flat});
  EXPECT_EQ(l.status.code(), StatusCode::kInputError);
  EXPECT_NE(l.status.message().find("no healthy power above any candidate cut-off"),
            std::string::npos)
      << l.status.message();
}

// Two doubles equal to the bit (NaN equal to NaN).
void ExpectSameDouble(double a, double b, const std::string& what) {
  if (std::isnan(a) && std::isnan(b)) return;
  EXPECT_EQ(a, b) << what;
}

// The held-out check reuses every flight's statistics across its folds
// (CalibratorOptions::reuse_flight_statistics): the same configs, summaries
// and held-out figures as recomputing them per fold, on random flight sets
// (count, length, noise, speed and motion drawn from a seeded generator)
// under every rule the folds take.
TEST(HeldOutCheckTest, ReusedFlightStatisticsGiveTheSameCalibration) {
  std::mt19937 rng(2121);
  auto uniform = [&](double lo, double hi) {
    return std::uniform_real_distribution<double>(lo, hi)(rng);
  };
  constexpr int kVariants = 8;
  for (int trial = 0; trial < 24; ++trial) {
    // GIVEN 2-12 healthy flights, some shorter than min_flight_windows
    const int count = std::uniform_int_distribution<int>(2, 12)(rng);
    std::vector<VelocityStream> flights;
    for (int i = 0; i < count; ++i) {
      flights.push_back(HealthyFlight(uniform(15.0, 70.0), static_cast<unsigned>(rng() % 100000),
                                      uniform(0.001, 0.008), 0.0, uniform(0.2, 1.5),
                                      uniform(0.02, 0.1)));
    }
    std::vector<const VelocityStream*> pointers;
    for (const VelocityStream& f : flights) pointers.push_back(&f);
    // AND one of the rules and options the folds take
    CalibratorOptions o = Defaults();
    const int variant = trial % kVariants;
    switch (variant) {
      case 1: o.cutoff.detectable_envelope = true; break;
      case 2:  // The paper's rules.
        o.cutoff = CutoffSpec{};
        o.threshold_pooling = ThresholdPooling::kWindows;
        o.scale_beyond_calibrated_speeds = false;
        break;
      case 3: o.threshold_pooling = ThresholdPooling::kFlights; break;
      case 4: o.per_bin_threshold = true; break;
      case 5:
        o.cutoff.rule = CutoffRule::kFixed;
        o.cutoff.fixed_hz = 30.0;
        break;
      case 6: o.min_flight_windows = 500; break;  // Folds with fewer than two flights.
      case 7: o.fp_rate = 0.05; break;
      default: break;
    }
    SCOPED_TRACE("trial " + std::to_string(trial) + ": " + std::to_string(count) +
                 " flights, variant " + std::to_string(variant));
    // WHEN calibrated with the statistics reused and recomputed per fold
    o.reuse_flight_statistics = true;
    const Learned reused = Learn(pointers, o);
    o.reuse_flight_statistics = false;
    const Learned recomputed = Learn(pointers, o);
    // THEN both are the same, to the bit
    ASSERT_EQ(reused.status.code(), recomputed.status.code());
    EXPECT_EQ(reused.status.message(), recomputed.status.message());
    if (!reused.status.ok()) continue;
    EXPECT_EQ(FormatDetectorConfig(reused.config), FormatDetectorConfig(recomputed.config));
    ExpectSameDouble(reused.config.threshold_m2_s2, recomputed.config.threshold_m2_s2,
                     "threshold");
    ExpectSameDouble(reused.config.flight_factor, recomputed.config.flight_factor, "factor");
    ASSERT_EQ(reused.config.bins.size(), recomputed.config.bins.size());
    for (std::size_t b = 0; b < reused.config.bins.size(); ++b) {
      ExpectSameDouble(reused.config.bins[b].cutoff_hz, recomputed.config.bins[b].cutoff_hz,
                       "cut-off of bin " + std::to_string(b));
      ExpectSameDouble(reused.config.bins[b].threshold_m2_s2,
                       recomputed.config.bins[b].threshold_m2_s2,
                       "threshold of bin " + std::to_string(b));
    }
    for (int i = 0; i < count; ++i) {
      ExpectSameDouble(reused.config.provenance.inputs[i].held_out_flagged_fraction,
                       recomputed.config.provenance.inputs[i].held_out_flagged_fraction,
                       "held-out fraction of input " + std::to_string(i));
    }
    const CalibrationSummary& a = reused.summary;
    const CalibrationSummary& b = recomputed.summary;
    EXPECT_EQ(a.held_out_inputs, count);
    EXPECT_EQ(a.held_out_inputs, b.held_out_inputs);
    EXPECT_EQ(a.held_out_folds, b.held_out_folds);
    ExpectSameDouble(a.held_out_mean_fraction, b.held_out_mean_fraction, "held-out mean");
    ExpectSameDouble(a.held_out_sd_fraction, b.held_out_sd_fraction, "held-out sd");
    ExpectSameDouble(a.held_out_max_fraction, b.held_out_max_fraction, "held-out max");
    EXPECT_EQ(a.flagged_healthy_windows, b.flagged_healthy_windows);
    EXPECT_EQ(a.flights_pooled, b.flights_pooled);
    EXPECT_EQ(a.flights_note, b.flights_note);
    EXPECT_EQ(a.detectable_flights, b.detectable_flights);
    EXPECT_EQ(a.detectable.bin, b.detectable.bin);
    EXPECT_EQ(a.detectable.per_flight, b.detectable.per_flight);
    EXPECT_EQ(a.detectable.flights, b.detectable.flights);
    EXPECT_EQ(a.detectable.degenerate_flights, b.detectable.degenerate_flights);
    ExpectSameDouble(a.detectable.regret, b.detectable.regret, "regret");
    ExpectSameDouble(a.detectable.runner_up_regret, b.detectable.runner_up_regret, "runner-up");
    for (int d = 0; d < kDisturbances; ++d) {
      ExpectSameDouble(a.detectable.level[d], b.detectable.level[d], "level");
    }
  }
}

}  // namespace
}  // namespace lostplot::calib
