// The paper's qualitative findings, checked in our streams (issue 4):
// healthy high-frequency velocity power is low and grows with speed; most
// faults raise it; slow drift and dropouts barely do.
//
// High-frequency power: the detector's score, power over [10 Hz, fs/2] of
// the 1 s Welch window every 0.1 s (METHOD.md), at 100 Hz output. The table
// printed here is the one reported in the README.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <map>
#include <memory>

#include "lostplot/detector/band_metrics.h"
#include "lostplot/detector/window_analyzer.h"
#include "lostplot/sim/simulation.h"
#include "sim_test_util.h"

namespace lostplot::sim {
namespace {

constexpr double kCutOffHz = 10.0;

struct ScoredWindow {
  double t_end_s, speed_mps, hf_power;
};

std::vector<ScoredWindow> Score(const VelocityStream& stream, double rate_hz) {
  AnalyzerOptions options;
  options.signal.sample_rate_hz = rate_hz;
  std::unique_ptr<WindowAnalyzer> analyzer;
  EXPECT_TRUE(WindowAnalyzer::Create(options, &analyzer).ok());
  std::vector<ScoredWindow> windows;
  for (std::size_t i = 0; i < stream.size(); ++i) {
    if (analyzer->Push(stream.t_s[i], stream.vx_mps[i], stream.vy_mps[i],
                       stream.vz_mps[i]) != PushEvent::kWindow) {
      continue;
    }
    const WindowResult& r = analyzer->result();
    windows.push_back(
        {r.t_end_s, r.speed_mps,
         BandPower(r.psd, r.bins, r.bin_width_hz, kCutOffHz, rate_hz / 2)});
  }
  return windows;
}

double Median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}

// Median HF power over windows ending in [start_s, end_s).
double MedianHf(const std::vector<ScoredWindow>& windows, double start_s,
                double end_s) {
  std::vector<double> v;
  for (const ScoredWindow& w : windows) {
    if (w.t_end_s >= start_s && w.t_end_s < end_s) v.push_back(w.hf_power);
  }
  return Median(v);
}

SimulationResult Fly(const std::string& scenario,
                     const std::vector<FaultSpec>& faults, double duration_s,
                     std::uint64_t seed = 1) {
  SimulationOptions options;
  options.seed = seed;
  options.duration_s = duration_s;
  options.output_rate_hz = 100.0;
  SimulationResult r;
  EXPECT_TRUE(
      RunSimulation(testing::Scenario(scenario), faults, options, &r).ok());
  return r;
}

TEST(FindingsTest, HealthyHighFrequencyPowerIsLowAndGrowsWithSpeed) {
  // GIVEN healthy flights from hover to 5 m/s
  std::map<int, std::vector<double>> by_speed;  // 1 m/s bins
  for (const char* name : {"hover", "figure8", "circle", "aggressive"}) {
    const SimulationResult r = Fly(name, {}, 40.0);
    for (const ScoredWindow& w : Score(r.stream, 100.0)) {
      // Pattern phase only (after take-off, before landing).
      if (w.t_end_s < 6.0 || w.t_end_s > 34.0) continue;
      by_speed[static_cast<int>(w.speed_mps)].push_back(w.hf_power);
    }
  }
  // WHEN binned by speed THEN power above 10 Hz is tiny (under 1e-4
  // (m/s)^2, a velocity noise of 1 cm/s) and grows from the slowest to the
  // fastest bins
  std::printf("healthy HF power (>= %g Hz) by speed:\n", kCutOffHz);
  for (const auto& [bin, values] : by_speed) {
    std::printf("  %d-%d m/s: median %.3g (m/s)^2 over %zu windows\n", bin,
                bin + 1, Median(values), values.size());
    EXPECT_LT(Median(values), 1e-4) << bin;
  }
  const double slow = Median(by_speed[0]);
  std::vector<double> fast;
  for (const auto& [bin, values] : by_speed) {
    if (bin >= 3) fast.insert(fast.end(), values.begin(), values.end());
  }
  ASSERT_GT(fast.size(), 50u);
  EXPECT_GT(Median(fast), 2.0 * slow);
}

TEST(FindingsTest, MostFaultsRaiseHighFrequencyPowerDriftAndDropoutsBarely) {
  // GIVEN the healthy figure-8 and the same flight with each fault
  const double duration_s = 40.0;
  const std::vector<ScoredWindow> healthy =
      Score(Fly("figure8", {}, duration_s).stream, 100.0);
  int raised = 0, total = 0;
  std::map<std::string, double> ratio;
  for (const std::string& name : testing::AllFaultFiles()) {
    const std::vector<FaultSpec> faults = testing::Faults(name);
    const SimulationResult r = Fly("figure8", faults, duration_s);
    // WHEN scored over the fault (from 1 s after onset to its end)
    const double start = faults.front().start_s + 1.0,
                 end = faults.back().end_s();
    ratio[name] = MedianHf(Score(r.stream, 100.0), start, end) /
                  MedianHf(healthy, start, end);
    raised += ratio[name] > 2.0;
    ++total;
  }
  std::printf("HF power during the fault / healthy, figure-8 at 100 Hz:\n");
  for (const auto& [name, value] : ratio)
    std::printf("  %-20s %8.2f\n", name.c_str(), value);
  // THEN most faults raise it at least twofold
  EXPECT_GE(raised, total / 2 + 1) << raised << " of " << total;
  // AND drift and dropouts (and the frozen degeneracy, and intermittent
  // loss) barely do: the paper's hard cases stay hard
  for (const char* hard : {"drift", "dropout", "degeneracy", "intermittent"}) {
    EXPECT_LT(ratio[hard], 1.5) << hard;
  }
  // AND the noisy ones clearly do
  for (const char* loud :
       {"noise_inflation", "uniform_garbage", "stuck", "imu_vibration"}) {
    EXPECT_GT(ratio[loud], 10.0) << loud;
  }
}

}  // namespace
}  // namespace lostplot::sim
