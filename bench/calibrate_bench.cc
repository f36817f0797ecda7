// Calibration cost, side by side in one run: Calibrate on ten healthy
// 10-minute 200 Hz flights (1 h 40 min, 60,000 windows) with the paper's
// rule (relative cut-off, windows pooling: the baseline) and with the
// default (detectable cut-off, next-flight threshold), each without and
// with the held-out check (ten leave-one-out calibrations of the window
// table); and the paper's cut-off with flights pooling.
#include <benchmark/benchmark.h>

#include <cmath>
#include <random>
#include <vector>

#if LOSTPLOT_HAVE_CALIB
#include "lostplot/calib/calibrator.h"

namespace lostplot {
namespace {

// A flight sweeping 0.05..2.5 m/s with 1 Hz motion and white noise whose
// level differs a little from flight to flight.
VelocityStream Flight(unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> n01(0.0, 1.0);
  const double fs = 200.0, seconds = 600.0;
  const double sigma = 0.003 * (1.0 + 0.1 * (seed % 5));
  VelocityStream s;
  s.source = "flight" + std::to_string(seed);
  const int n = static_cast<int>(fs * seconds);
  for (int i = 0; i < n; ++i) {
    const double t = i / fs;
    const double speed = 0.05 + 2.45 * (0.5 - 0.5 * std::cos(2 * M_PI * t / 120));
    s.Append(t, speed + 0.05 * std::sin(2 * M_PI * t) + sigma * n01(rng),
             0.05 * std::cos(2 * M_PI * 0.7 * t) + sigma * n01(rng),
             sigma * n01(rng));
  }
  return s;
}

const std::vector<VelocityStream>& Flights() {
  static const std::vector<VelocityStream> flights = [] {
    std::vector<VelocityStream> f;
    for (unsigned i = 0; i < 10; ++i) f.push_back(Flight(100 + i));
    return f;
  }();
  return flights;
}

enum class Rule { kPaper, kPaperFlightsPooling, kDefault };

void RunCalibrate(benchmark::State& state, bool held_out, Rule rule) {
  std::vector<calib::CalibrationInput> inputs;
  for (const VelocityStream& s : Flights()) inputs.push_back({&s, s.source, ""});
  calib::CalibratorOptions options;
  options.held_out_check = held_out;
  if (rule != Rule::kDefault) {
    options.cutoff = CutoffSpec{};
    options.scale_beyond_calibrated_speeds = false;
    options.threshold_pooling = rule == Rule::kPaper ? ThresholdPooling::kWindows
                                                     : ThresholdPooling::kFlights;
  }
  for (auto _ : state) {
    DetectorConfig config;
    calib::CalibrationSummary summary;
    const Status status = calib::Calibrate(inputs, options, &config, &summary);
    if (!status.ok()) state.SkipWithError(status.message().c_str());
    benchmark::DoNotOptimize(config.threshold_m2_s2);
  }
  state.counters["windows"] = 60000;
}

// Baseline: the paper's rule, the calibration alone.
void BM_CalibrateTenFlights(benchmark::State& state) {
  RunCalibrate(state, false, Rule::kPaper);
}
BENCHMARK(BM_CalibrateTenFlights)->Unit(benchmark::kMillisecond);

// The default rule beside it.
void BM_CalibrateTenFlightsDefaultRule(benchmark::State& state) {
  RunCalibrate(state, false, Rule::kDefault);
}
BENCHMARK(BM_CalibrateTenFlightsDefaultRule)->Unit(benchmark::kMillisecond);

void BM_CalibrateTenFlightsHeldOutCheck(benchmark::State& state) {
  RunCalibrate(state, true, Rule::kPaper);
}
BENCHMARK(BM_CalibrateTenFlightsHeldOutCheck)->Unit(benchmark::kMillisecond);

void BM_CalibrateTenFlightsHeldOutCheckDefaultRule(benchmark::State& state) {
  RunCalibrate(state, true, Rule::kDefault);
}
BENCHMARK(BM_CalibrateTenFlightsHeldOutCheckDefaultRule)->Unit(benchmark::kMillisecond);

void BM_CalibrateTenFlightsHeldOutCheckFlightsPooling(benchmark::State& state) {
  RunCalibrate(state, true, Rule::kPaperFlightsPooling);
}
BENCHMARK(BM_CalibrateTenFlightsHeldOutCheckFlightsPooling)
    ->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace lostplot
#endif  // LOSTPLOT_HAVE_CALIB
