// Benchmarks of the live service, each against the bare analyzer in the
// same run. One iteration is one second of one estimator's input at 200 Hz
// (200 samples), so `core_per_input_s` is the core time one estimator at
// 200 Hz takes per second of input (goal: under 1 %, i.e. 10 ms).
//
//   BM_BareAnalyzer200Hz   WindowAnalyzer::Push only (the baseline).
//   BM_Detector200Hz       Detector::Push (analyzer + scoring).
//   BM_ServiceLine200Hz    Service::HandleLine on CSV text: parsing, the
//                          detector, hysteresis, a JSON line per decision
//                          (written to a counting sink), staleness ticks.
//   BM_ServiceLearn200Hz   the same while learning (every window into the
//                          calibration statistics).
// `stats_MB` is the fixed memory of one estimator's statistics.
#if LOSTPLOT_HAVE_SERVICE
#include <benchmark/benchmark.h>
#include <stdlib.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "lostplot/calib/calibrator.h"
#include "lostplot/detector/detector.h"
#include "lostplot/base/number_format.h"
#include "lostplot/detector/window_analyzer.h"
#include "lostplot/service/json_lines.h"
#include "lostplot/service/service.h"

namespace lostplot {
namespace {

constexpr double kRateHz = 200.0;
constexpr int kSamples = 200 * 600;  // ten minutes

// Removes the benchmark's temporary config folder at exit.
struct TempFolder {
  std::string path;
  ~TempFolder() {
    if (!path.empty()) {
      std::remove((path + "/a.yaml").c_str());
      rmdir(path.c_str());
    }
  }
};

struct Flight {
  TempFolder folder;
  VelocityStream stream;
  std::vector<std::string> lines;  // "a,t,vx,vy,vz"
  DetectorConfig config;
  std::string config_path;
};

const Flight& TenMinutes() {
  static const Flight flight = [] {
    Flight f;
    std::mt19937_64 rng(7);
    std::normal_distribution<double> noise(0.0, 0.01);
    for (int i = 0; i < kSamples; ++i) {
      const double t = i / kRateHz;
      const double speed = 0.9 + 0.7 * std::sin(2.0 * M_PI * t / 23.0);
      f.stream.Append(t, speed + noise(rng), 0.2 * std::sin(0.3 * t) + noise(rng), noise(rng));
      std::string line = "a";
      for (double v : {f.stream.t_s[i], f.stream.vx_mps[i], f.stream.vy_mps[i],
                       f.stream.vz_mps[i]}) {
        line += ',';
        AppendNumber(v, &line);
      }
      f.lines.push_back(line);
    }
    calib::CalibratorOptions options;
    calib::CalibrationSummary summary;
    std::vector<calib::CalibrationInput> inputs = {{&f.stream, "bench", ""}};
    if (!calib::Calibrate(inputs, options, &f.config, &summary).ok()) std::abort();
    char folder[] = "/tmp/lostplot_bench_XXXXXX";
    if (mkdtemp(folder) == nullptr) std::abort();
    f.folder.path = folder;
    f.config_path = std::string(folder) + "/a.yaml";
    if (!SaveDetectorConfig(f.config_path, f.config).ok()) std::abort();
    return f;
  }();
  return flight;
}

void SetCorePercent(benchmark::State& state) {
  // CPU time per iteration, that is per second of 200 Hz input.
  state.counters["core_per_input_s"] = benchmark::Counter(
      static_cast<double>(state.iterations()),
      benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
  state.SetItemsProcessed(state.iterations() * 200);
}

void BM_BareAnalyzer200Hz(benchmark::State& state) {
  const Flight& f = TenMinutes();
  std::unique_ptr<WindowAnalyzer> analyzer;
  AnalyzerOptions options = f.config.ToAnalyzerOptions();
  options.compute_band_metrics = false;
  if (!WindowAnalyzer::Create(options, &analyzer).ok()) std::abort();
  std::size_t i = 0;
  double offset = 0.0;
  for (auto _ : state) {
    for (int k = 0; k < 200; ++k, ++i) {
      if (i == f.stream.size()) {
        i = 0;
        offset += 1000.0;  // a gap: the window restarts, as at a new flight
      }
      benchmark::DoNotOptimize(analyzer->Push(f.stream.t_s[i] + offset, f.stream.vx_mps[i],
                                              f.stream.vy_mps[i], f.stream.vz_mps[i]));
    }
  }
  SetCorePercent(state);
}
BENCHMARK(BM_BareAnalyzer200Hz);

void BM_Detector200Hz(benchmark::State& state) {
  const Flight& f = TenMinutes();
  std::unique_ptr<Detector> detector;
  if (!Detector::Create(f.config, &detector).ok()) std::abort();
  std::size_t i = 0;
  double offset = 0.0;
  for (auto _ : state) {
    for (int k = 0; k < 200; ++k, ++i) {
      if (i == f.stream.size()) {
        i = 0;
        offset += 1000.0;
      }
      benchmark::DoNotOptimize(detector->Push(f.stream.t_s[i] + offset, f.stream.vx_mps[i],
                                              f.stream.vy_mps[i], f.stream.vz_mps[i]));
    }
  }
  SetCorePercent(state);
}
BENCHMARK(BM_Detector200Hz);

void ServiceBench(benchmark::State& state, bool learn) {
  const Flight& f = TenMinutes();
  service::ServiceConfig config;
  service::EstimatorSpec e;
  e.name = "a";
  e.config_path = f.config_path;
  e.stale_timeout_s = 3600.0;
  e.learn.enabled = learn;
  config.estimators.push_back(e);
  std::size_t bytes = 0;
  service::JsonLinesListener listener([&bytes](std::string_view line) { bytes += line.size(); });
  std::unique_ptr<service::Service> s;
  if (!service::Service::Create(config, {}, &listener, 0.0, &s).ok()) std::abort();
  listener.set_service(s.get());
  if (learn && !s->SetHealthy(0, true).ok()) std::abort();
  std::size_t i = 0;
  std::int64_t number = 0;
  for (auto _ : state) {
    for (int k = 0; k < 200; ++k, ++i) {
      if (i == f.lines.size()) {
        // Start over on a fresh service clock: reset by a new service is
        // too costly here, so replay with times shifted past a gap.
        state.PauseTiming();
        if (!service::Service::Create(config, {}, &listener, 0.0, &s).ok()) std::abort();
        listener.set_service(s.get());
        if (learn && !s->SetHealthy(0, true).ok()) std::abort();
        i = 0;
        state.ResumeTiming();
      }
      s->HandleLine(f.lines[i], ++number, 0.0);
    }
    s->Tick(0.0);
  }
  benchmark::DoNotOptimize(bytes);
  SetCorePercent(state);
  if (learn) {
    state.counters["stats_MB"] = static_cast<double>(
        calib::StatsGeometry::For(f.config.ToAnalyzerOptions(), f.config.bin_width_mps, 50)
            .CountBytes()) / 1e6;
  }
}

void BM_ServiceLine200Hz(benchmark::State& state) { ServiceBench(state, false); }
BENCHMARK(BM_ServiceLine200Hz);
void BM_ServiceLearn200Hz(benchmark::State& state) { ServiceBench(state, true); }
BENCHMARK(BM_ServiceLearn200Hz);

}  // namespace
}  // namespace lostplot
#endif  // LOSTPLOT_HAVE_SERVICE
