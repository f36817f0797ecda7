// The online path with the IMU consistency channel beside the velocity-only
// detector, on the same simulated 200 Hz flight, one sample at a time: the
// velocity detector's Push alone (baseline), and Push plus the residual of
// the sample's interval, the IMU window scorer and, on each decision, the
// IMU score (candidate). Counters: mean ns per sample.
#if defined(LOSTPLOT_HAVE_SIM) && defined(LOSTPLOT_HAVE_CALIB)
#include <benchmark/benchmark.h>

#include <chrono>
#include <cstdlib>
#include <memory>
#include <vector>

#include "lostplot/calib/calibrator.h"
#include "lostplot/detector/detector.h"
#include "lostplot/detector/imu_consistency.h"
#include "lostplot/sim/config.h"
#include "lostplot/sim/simulation.h"

namespace lostplot {
namespace {

struct ImuFlight {
  VelocityStream stream;
  DetectorConfig config;
  // Per sample: q (4), f (3), w (3).
  std::vector<double> channel;
};

const ImuFlight& Flight200Hz() {
  static const ImuFlight flight = [] {
    ImuFlight f;
    sim::ScenarioConfig scenario;
    if (!sim::LoadScenario(std::string(LOSTPLOT_SOURCE_DIR) +
                               "/configs/sim/figure8.yaml",
                           &scenario)
             .ok()) {
      std::abort();
    }
    sim::SimulationOptions options;
    options.seed = 5;
    options.duration_s = 120.0;
    options.output_rate_hz = 200.0;
    options.imu_columns = true;
    sim::SimulationResult result;
    if (!sim::RunSimulation(scenario, {}, options, &result).ok()) std::abort();
    f.stream = std::move(result.stream);
    calib::CalibratorOptions calibrator;
    calib::CalibrationSummary summary;
    std::vector<calib::CalibrationInput> inputs = {{&f.stream, "bench", ""}};
    if (!calib::Calibrate(inputs, calibrator, &f.config, &summary).ok()) std::abort();
    const char* names[10] = {"qw", "qx", "qy", "qz", "ax",
                             "ay", "az", "wx", "wy", "wz"};
    for (std::size_t i = 0; i < f.stream.size(); ++i) {
      for (const char* name : names) f.channel.push_back((*f.stream.FindExtra(name))[i]);
    }
    return f;
  }();
  return flight;
}

void Report(benchmark::State& state, double total_ns, long samples) {
  state.counters["mean_ns_per_sample"] = total_ns / samples;
  state.SetItemsProcessed(samples);
}

void BM_OnlineVelocityOnly(benchmark::State& state) {
  const ImuFlight& f = Flight200Hz();
  std::unique_ptr<Detector> detector;
  if (!Detector::Create(f.config, &detector).ok()) std::abort();
  const VelocityStream& s = f.stream;
  double total_ns = 0.0;
  long samples = 0;
  for (auto _ : state) {
    detector->Reset();
    const auto start = std::chrono::steady_clock::now();
    for (std::size_t i = 0; i < s.size(); ++i) {
      benchmark::DoNotOptimize(
          detector->Push(s.t_s[i], s.vx_mps[i], s.vy_mps[i], s.vz_mps[i]));
    }
    total_ns += std::chrono::duration<double, std::nano>(
                    std::chrono::steady_clock::now() - start)
                    .count();
    samples += static_cast<long>(s.size());
  }
  Report(state, total_ns, samples);
}
BENCHMARK(BM_OnlineVelocityOnly)->Unit(benchmark::kMillisecond);

void BM_OnlineVelocityAndImu(benchmark::State& state) {
  const ImuFlight& f = Flight200Hz();
  std::unique_ptr<Detector> detector;
  if (!Detector::Create(f.config, &detector).ok()) std::abort();
  const int n = detector->analyzer().window_samples();
  ImuWindowScorer scorer(n, 10 * 200);
  const VelocityStream& s = f.stream;
  const double* c = f.channel.data();
  double total_ns = 0.0, sum = 0.0;
  long samples = 0;
  for (auto _ : state) {
    detector->Reset();
    scorer.Reset();
    const auto start = std::chrono::steady_clock::now();
    for (std::size_t i = 0; i < s.size(); ++i) {
      const Detector::PushResult result =
          detector->Push(s.t_s[i], s.vx_mps[i], s.vy_mps[i], s.vz_mps[i]);
      double r[3] = {NAN, NAN, NAN};
      if (i > 0) {
        ImuResidualInput in;
        in.t0_s = s.t_s[i - 1];
        in.t1_s = s.t_s[i];
        in.v0_body_mps[0] = s.vx_mps[i - 1];
        in.v0_body_mps[1] = s.vy_mps[i - 1];
        in.v0_body_mps[2] = s.vz_mps[i - 1];
        in.v1_body_mps[0] = s.vx_mps[i];
        in.v1_body_mps[1] = s.vy_mps[i];
        in.v1_body_mps[2] = s.vz_mps[i];
        for (int k = 0; k < 4; ++k) {
          in.q0[k] = c[10 * (i - 1) + k];
          in.q1[k] = c[10 * i + k];
        }
        for (int k = 0; k < 3; ++k) {
          in.f_body_mps2[k] = c[10 * i + 4 + k];
          in.w_body_rps[k] = c[10 * i + 7 + k];
        }
        ImuResidual(in, 9.80665, r);
      }
      scorer.Push(r);
      if (result == Detector::PushResult::kDecision) sum += scorer.Score();
    }
    total_ns += std::chrono::duration<double, std::nano>(
                    std::chrono::steady_clock::now() - start)
                    .count();
    samples += static_cast<long>(s.size());
  }
  benchmark::DoNotOptimize(sum);
  Report(state, total_ns, samples);
}
BENCHMARK(BM_OnlineVelocityAndImu)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace lostplot
#endif
