// Tests of the online Detector: decision cadence and statuses, scores that
// equal the analyzer's band power, extrapolation, dropouts, rejected samples,
// debouncing and the no-allocation rule.
#include "lostplot/detector/detector.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <string>
#include <vector>

#include "alloc_counter.h"
#include "lostplot/detector/band_metrics.h"
#include "lostplot/detector/sample_rate_monitor.h"
#include "lostplot/detector/window_analyzer.h"

namespace lostplot {
namespace {

// 100 Hz, 1 s windows, 0.1 s hop; bins 0..2 of 0.5 m/s with cut-offs 10,
// 20, 30 Hz; bin 2 extrapolated.
DetectorConfig MakeConfig(double threshold = 1e-3) {
  DetectorConfig c;
  c.signal.sample_rate_hz = 100.0;
  c.bin_width_mps = 0.5;
  c.threshold_m2_s2 = threshold;
  for (int b = 0; b < 3; ++b) {
    SpeedBin bin;
    bin.speed_min_mps = 0.5 * b;
    bin.speed_max_mps = 0.5 * (b + 1);
    bin.cutoff_hz = 10.0 * (b + 1);
    bin.threshold_m2_s2 = NAN;
    bin.extrapolated = b == 2;
    c.bins.push_back(bin);
  }
  return c;
}

// A velocity of constant speed (m/s) along x plus white noise of `sigma`.
struct Signal {
  std::vector<double> t, vx, vy, vz;
};
Signal MakeSignal(int n, double speed_mps, double sigma, unsigned seed = 1) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0.0, sigma);
  Signal s;
  for (int i = 0; i < n; ++i) {
    s.t.push_back(i * 0.01);
    s.vx.push_back(speed_mps + noise(rng));
    s.vy.push_back(noise(rng));
    s.vz.push_back(noise(rng));
  }
  return s;
}

std::vector<Decision> RunAll(Detector* d, const Signal& s) {
  std::vector<Decision> out;
  for (std::size_t i = 0; i < s.t.size(); ++i) {
    if (d->Push(s.t[i], s.vx[i], s.vy[i], s.vz[i]) ==
        Detector::PushResult::kDecision) {
      out.push_back(d->decision());
    }
  }
  return out;
}

TEST(OnlineDetectorTest, CreateValidatesTheConfig) {
  DetectorConfig c = MakeConfig();
  c.bins.clear();
  std::unique_ptr<Detector> d;
  const Status s = Detector::Create(c, &d);
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("bins"), std::string::npos) << s.message();
  EXPECT_EQ(d, nullptr);
}

TEST(OnlineDetectorTest, WarmUpThenOneScoredDecisionPerHop) {
  std::unique_ptr<Detector> d;
  ASSERT_TRUE(Detector::Create(MakeConfig(), &d).ok());
  const std::vector<Decision> decisions = RunAll(d.get(), MakeSignal(300, 0.2, 0.01));
  // Warm-up at samples 10, 20, ..., 90; windows at 100, 110, ..., 300.
  ASSERT_EQ(decisions.size(), 9u + 21u);
  for (int i = 0; i < 9; ++i) {
    EXPECT_EQ(decisions[i].status, DecisionStatus::kWarmUp);
    EXPECT_FALSE(decisions[i].scored());
    EXPECT_FALSE(decisions[i].flagged);
    EXPECT_EQ(decisions[i].bin, -1);
    EXPECT_TRUE(std::isnan(decisions[i].score_m2_s2));
    EXPECT_DOUBLE_EQ(decisions[i].t_end_s, (10 * (i + 1) - 1) * 0.01);
  }
  for (int i = 9; i < 30; ++i) {
    EXPECT_EQ(decisions[i].status, DecisionStatus::kOk) << i;
    EXPECT_EQ(decisions[i].bin, 0);
    EXPECT_EQ(decisions[i].cutoff_hz, 10.0);
    EXPECT_DOUBLE_EQ(decisions[i].t_end_s, (100 + 10 * (i - 9) - 1) * 0.01);
  }
  EXPECT_STREQ(DecisionStatusName(DecisionStatus::kWarmUp), "warm-up");
  EXPECT_STREQ(DecisionStatusName(DecisionStatus::kExtrapolated), "extrapolated");
}

TEST(OnlineDetectorTest, ScoreIsTheAnalyzersBandPowerAboveTheBinCutoff) {
  const DetectorConfig config = MakeConfig();
  std::unique_ptr<Detector> d;
  ASSERT_TRUE(Detector::Create(config, &d).ok());
  std::unique_ptr<WindowAnalyzer> a;
  ASSERT_TRUE(WindowAnalyzer::Create(config.ToAnalyzerOptions(), &a).ok());
  // Speed sweeps through all three bins.
  Signal s = MakeSignal(2000, 0.0, 0.02);
  for (std::size_t i = 0; i < s.t.size(); ++i) s.vx[i] += 1.6 * i / s.t.size();
  int windows = 0;
  for (std::size_t i = 0; i < s.t.size(); ++i) {
    const auto r = d->Push(s.t[i], s.vx[i], s.vy[i], s.vz[i]);
    const PushEvent e = a->Push(s.t[i], s.vx[i], s.vy[i], s.vz[i]);
    if (e != PushEvent::kWindow) continue;
    ASSERT_EQ(r, Detector::PushResult::kDecision);
    const WindowResult& w = a->result();
    const Decision& dec = d->decision();
    const int bin = std::min(2, static_cast<int>(w.speed_mps / 0.5));
    EXPECT_EQ(dec.bin, bin);
    EXPECT_EQ(dec.speed_mps, w.speed_mps);
    EXPECT_EQ(dec.score_m2_s2,
              BandPower(w.psd, w.bins, w.bin_width_hz, 10.0 * (bin + 1), 50.0));
    EXPECT_EQ(dec.window_flagged, dec.score_m2_s2 > 1e-3);
    EXPECT_EQ(dec.status, bin == 2 ? DecisionStatus::kExtrapolated
                                   : DecisionStatus::kOk);
    ++windows;
  }
  EXPECT_EQ(windows, 191);
}

TEST(OnlineDetectorTest, FlagsNoiseAboveTheThresholdOnly) {
  // White noise of sigma per axis puts 3 sigma^2 (1 - f_co / 50) above f_co.
  std::unique_ptr<Detector> d;
  ASSERT_TRUE(Detector::Create(MakeConfig(1e-3), &d).ok());
  int flagged = 0, scored = 0;
  for (const Decision& dec : RunAll(d.get(), MakeSignal(1000, 0.2, 0.1))) {
    if (!dec.scored()) continue;
    ++scored;
    flagged += dec.flagged;
    EXPECT_NEAR(dec.score_m2_s2, 3 * 0.01 * 0.8, 0.01);
  }
  EXPECT_EQ(flagged, scored);
  d->Reset();
  for (const Decision& dec : RunAll(d.get(), MakeSignal(1000, 0.2, 0.001))) {
    EXPECT_FALSE(dec.flagged);
  }
}

TEST(OnlineDetectorTest, SpeedsBeyondTheTableAreExtrapolated) {
  std::unique_ptr<Detector> d;
  ASSERT_TRUE(Detector::Create(MakeConfig(), &d).ok());
  const std::vector<Decision> decisions = RunAll(d.get(), MakeSignal(200, 4.0, 0.01));
  ASSERT_FALSE(decisions.empty());
  EXPECT_EQ(decisions.back().status, DecisionStatus::kExtrapolated);
  EXPECT_EQ(decisions.back().bin, 2);
  EXPECT_EQ(decisions.back().cutoff_hz, 30.0);
}

TEST(OnlineDetectorTest, GapGivesOneDropoutDecisionThenWarmUp) {
  std::unique_ptr<Detector> d;
  ASSERT_TRUE(Detector::Create(MakeConfig(), &d).ok());
  Signal s = MakeSignal(400, 0.2, 0.01);
  for (std::size_t i = 200; i < s.t.size(); ++i) s.t[i] += 1.0;  // 1 s gap
  const std::vector<Decision> decisions = RunAll(d.get(), s);
  std::size_t dropout = decisions.size();
  for (std::size_t i = 0; i < decisions.size(); ++i) {
    if (decisions[i].status == DecisionStatus::kDropout) {
      ASSERT_EQ(dropout, decisions.size()) << "two dropouts";
      dropout = i;
    }
  }
  ASSERT_LT(dropout, decisions.size());
  EXPECT_DOUBLE_EQ(decisions[dropout].t_end_s, s.t[200]);
  EXPECT_FALSE(decisions[dropout].flagged);
  // Then warm-up (9 decisions) and scored windows from sample 200 + 99.
  for (int k = 1; k <= 9; ++k) {
    EXPECT_EQ(decisions[dropout + k].status, DecisionStatus::kWarmUp) << k;
  }
  EXPECT_TRUE(decisions[dropout + 10].scored());
  EXPECT_DOUBLE_EQ(decisions[dropout + 10].t_end_s, s.t[299]);
}

TEST(OnlineDetectorTest, RejectedSamplesLeaveTheDetectorUnchanged) {
  const Signal s = MakeSignal(500, 0.3, 0.05);
  std::unique_ptr<Detector> clean, dirty;
  ASSERT_TRUE(Detector::Create(MakeConfig(), &clean).ok());
  ASSERT_TRUE(Detector::Create(MakeConfig(), &dirty).ok());
  std::vector<Decision> a = RunAll(clean.get(), s), b;
  for (std::size_t i = 0; i < s.t.size(); ++i) {
    if (i == 150) {
      EXPECT_EQ(dirty->Push(NAN, 0.0, 0.0, 0.0),
                Detector::PushResult::kRejected);
      EXPECT_EQ(dirty->Push(INFINITY, NAN, 0.0, 0.0),
                Detector::PushResult::kRejected);
    }
    if (i == 250) {
      EXPECT_EQ(dirty->Push(s.t[i - 1], 0.0, 0.0, 0.0),
                Detector::PushResult::kRejected);
    }
    const double v[3] = {s.vx[i], s.vy[i], s.vz[i]};
    if (dirty->Push(s.t[i], v) == Detector::PushResult::kDecision) {
      b.push_back(dirty->decision());
    }
  }
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].t_end_s, b[i].t_end_s);
    EXPECT_EQ(a[i].status, b[i].status);
    if (a[i].scored()) {
      EXPECT_EQ(a[i].score_m2_s2, b[i].score_m2_s2);
    }
  }
}

TEST(OnlineDetectorTest, DebounceFlagsAfterKOfNWindowsAndIsOffByDefault) {
  // Noise bursts: windows alternate between noisy and quiet halves; with
  // k = 2 of n = 3 a decision is flagged only after two exceedances.
  DetectorConfig c = MakeConfig(1e-3);
  EXPECT_EQ(c.debounce.k, 1);
  EXPECT_EQ(c.debounce.n, 1);
  c.debounce = {2, 3};
  std::unique_ptr<Detector> d;
  ASSERT_TRUE(Detector::Create(c, &d).ok());
  std::vector<int> raw, debounced;
  for (const Decision& dec : RunAll(d.get(), MakeSignal(600, 0.2, 0.1))) {
    if (!dec.scored()) continue;
    raw.push_back(dec.window_flagged);
    debounced.push_back(dec.flagged);
  }
  ASSERT_GE(raw.size(), 3u);
  // Every window exceeds; the first alone is not enough for 2 of 3.
  EXPECT_EQ(raw[0], 1);
  EXPECT_EQ(debounced[0], 0);
  for (std::size_t i = 1; i < debounced.size(); ++i) EXPECT_EQ(debounced[i], 1);
  // A quiet stretch: 2 of the last 3 stay flagged one window, then clear.
  d->Reset();
  Signal s = MakeSignal(400, 0.2, 0.1);
  const Signal quiet = MakeSignal(400, 0.2, 0.0001, 7);
  for (int i = 200; i < 400; ++i) {
    s.vx[i] = quiet.vx[i];
    s.vy[i] = quiet.vy[i];
    s.vz[i] = quiet.vz[i];
  }
  std::vector<Decision> decisions = RunAll(d.get(), s);
  int last_raw = -1, last_debounced = -1, k = 0;
  for (const Decision& dec : decisions) {
    if (!dec.scored()) continue;
    if (dec.window_flagged) last_raw = k;
    if (dec.flagged) last_debounced = k;
    ++k;
  }
  EXPECT_EQ(last_debounced, last_raw + 1);
}

TEST(OnlineDetectorTest, PushAllocatesNothing) {
  DetectorConfig c = MakeConfig(2e-3);
  c.debounce = {2, 5};
  std::unique_ptr<Detector> d;
  ASSERT_TRUE(Detector::Create(c, &d).ok());
  std::mt19937 rng(3);
  std::normal_distribution<double> noise(0.0, 0.03);
  std::vector<double> v(3 * 4096);
  for (double& x : v) x = noise(rng);
  const long before = testing::AllocationCount();
  long decisions = 0, flagged = 0, dropouts = 0;
  double t = 0.0;
  for (int i = 0; i < 200000; ++i) {
    t += (i % 40000 == 39999) ? 0.5 : 0.01;  // a few dropouts
    const double* s = v.data() + 3 * (i % 4096);
    const double speed = 1.4 * (i % 30000) / 30000.0;  // all bins and beyond
    if (d->Push(t, speed + s[0], s[1], s[2]) == Detector::PushResult::kDecision) {
      ++decisions;
      flagged += d->decision().flagged;
      dropouts += d->decision().status == DecisionStatus::kDropout;
    }
    if (i % 70001 == 0) d->Push(t, NAN, 0.0, 0.0);  // rejected
  }
  const long after = testing::AllocationCount();
  EXPECT_GT(decisions, 19000);
  EXPECT_EQ(dropouts, 5);
  EXPECT_GT(flagged, 0);
  EXPECT_EQ(after - before, 0) << "Push allocated";
}

}  // namespace
}  // namespace lostplot

namespace lostplot {
namespace {

// Issue 20: a velocity the method cannot use (beyond the physical range
// in any one component, NaN or infinite) gives one "invalid" decision, the
// window restarts after it, and what follows equals a fresh detector
// started on the next sample.
TEST(OnlineDetectorTest, UnusableVelocityGivesInvalidAndRestartsTheWindow) {
  const Signal s = MakeSignal(600, 0.3, 0.05);
  EXPECT_STREQ(DecisionStatusName(DecisionStatus::kInvalid), "invalid");
  EXPECT_STREQ(DecisionStatusName(DecisionStatus::kWrongRate), "wrong_rate");
  // Each bad value in each component in turn.
  for (const double bad : {1e20, -1.0001e4, double(NAN), double(INFINITY), -double(INFINITY)}) {
    for (int axis = 0; axis < 3; ++axis) {
      SCOPED_TRACE(std::to_string(bad) + " in axis " + std::to_string(axis));
      std::unique_ptr<Detector> dirty, fresh;
      ASSERT_TRUE(Detector::Create(MakeConfig(), &dirty).ok());
      ASSERT_TRUE(Detector::Create(MakeConfig(), &fresh).ok());
      std::vector<Decision> after_dirty, after_fresh;
      for (std::size_t i = 0; i < s.t.size(); ++i) {
        const double v[3] = {s.vx[i], s.vy[i], s.vz[i]};
        if (i == 200) {
          double w[3] = {s.vx[i], s.vy[i], s.vz[i]};
          w[axis] = bad;
          ASSERT_EQ(dirty->Push(s.t[i], w), Detector::PushResult::kDecision);
          EXPECT_EQ(dirty->decision().status, DecisionStatus::kInvalid);
          EXPECT_EQ(dirty->decision().t_end_s, s.t[i]);
          EXPECT_FALSE(dirty->decision().scored());
          EXPECT_FALSE(dirty->decision().flagged);
          continue;
        }
        const Detector::PushResult r = dirty->Push(s.t[i], v);
        if (i > 200 && r == Detector::PushResult::kDecision) {
          after_dirty.push_back(dirty->decision());
        }
        if (i > 200 && fresh->Push(s.t[i], v) == Detector::PushResult::kDecision) {
          after_fresh.push_back(fresh->decision());
        }
      }
      ASSERT_EQ(after_dirty.size(), after_fresh.size());
      ASSERT_GT(after_dirty.size(), 20u);
      for (std::size_t k = 0; k < after_dirty.size(); ++k) {
        EXPECT_EQ(after_dirty[k].status, after_fresh[k].status) << k;
        if (after_dirty[k].scored()) {
          EXPECT_EQ(after_dirty[k].score_m2_s2, after_fresh[k].score_m2_s2) << k;
        }
      }
    }
  }
  // The limit is the caller's and holds per component: 1e20 passes a
  // detector told to allow 1e21, and so does (0.9, 0.9, 0.9) x the limit,
  // whose norm is over it.
  std::unique_ptr<Detector> wide;
  ASSERT_TRUE(Detector::Create(MakeConfig(), &wide).ok());
  wide->set_max_speed_mps(1e21);
  for (const double v : {1e20, 0.9e21}) {
    const Detector::PushResult r =
        wide->Push(s.t.back() + (v == 1e20 ? 0.01 : 0.02), v, v, v);
    EXPECT_NE(r, Detector::PushResult::kRejected);
    EXPECT_TRUE(r != Detector::PushResult::kDecision ||
                wide->decision().status != DecisionStatus::kInvalid);
  }
}

// MarkUnscored keeps the time and clears the rest.
TEST(OnlineDetectorTest, MarkUnscoredClearsTheScore) {
  Decision d;
  d.t_end_s = 3.5;
  d.speed_mps = 1.0;
  d.bin = 4;
  d.score_m2_s2 = 2.0;
  d.threshold_m2_s2 = 1.0;
  d.flagged = d.window_flagged = true;
  d.status = DecisionStatus::kOk;
  MarkUnscored(DecisionStatus::kWrongRate, &d);
  EXPECT_EQ(d.t_end_s, 3.5);
  EXPECT_EQ(d.status, DecisionStatus::kWrongRate);
  EXPECT_FALSE(d.scored());
  EXPECT_FALSE(d.flagged || d.window_flagged);
  EXPECT_EQ(d.bin, -1);
  EXPECT_TRUE(std::isnan(d.speed_mps) && std::isnan(d.score_m2_s2) &&
              std::isnan(d.threshold_m2_s2) && std::isnan(d.cutoff_hz));
}

// The live rate check: unknown until the ring is full, then the median
// interval against the config's rate with the file mode's 1 % tolerance;
// a few dropouts do not move the median; a change of rate is seen.
TEST(SampleRateMonitorTest, MedianRateAgainstTheConfig) {
  SampleRateMonitor m(100.0, 16);
  double t = 0.0;
  int changes = 0;
  for (int i = 0; i < 16; ++i) {
    changes += m.Push(t);
    EXPECT_EQ(m.state(), SampleRateMonitor::State::kUnknown) << i;
    t += 0.01;
  }
  changes += m.Push(t);
  EXPECT_EQ(m.state(), SampleRateMonitor::State::kMatch);
  EXPECT_EQ(m.rate_hz(), 100.0);
  for (int i = 0; i < 200; ++i) {
    t += (i % 50 == 7) ? 0.5 : 0.01;  // dropouts
    changes += m.Push(t);
  }
  EXPECT_EQ(m.state(), SampleRateMonitor::State::kMatch);
  EXPECT_EQ(changes, 1);
  // 100.9 Hz is within 1 %, 98.9 Hz is not.
  for (int i = 0; i < 40; ++i) m.Push(t += 1.0 / 100.9);
  EXPECT_EQ(m.state(), SampleRateMonitor::State::kMatch);
  for (int i = 0; i < 40; ++i) m.Push(t += 1.0 / 98.9);
  EXPECT_EQ(m.state(), SampleRateMonitor::State::kMismatch);
  EXPECT_NEAR(m.rate_hz(), 98.9, 1e-6);
  for (int i = 0; i < 40; ++i) m.Push(t += 0.1);
  EXPECT_EQ(m.rate_hz(), 10.0);
  m.Reset();
  EXPECT_EQ(m.state(), SampleRateMonitor::State::kUnknown);
  // No allocation on the sample path.
  const long before = testing::AllocationCount();
  for (int i = 0; i < 1000; ++i) m.Push(t += 0.01);
  EXPECT_EQ(testing::AllocationCount() - before, 0);
}

}  // namespace
}  // namespace lostplot
