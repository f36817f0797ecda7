// The online path with the IMU consistency channel beside the velocity-only
// detector, on the same simulated 200 Hz flight, one sample at a time: the
// velocity Detector's Push (baseline) and the BlackBoxDetector's Push (the
// velocity detector, the residual of the sample's interval, the IMU window
// scorer and, on each decision, the IMU score and the joint decision).
// Counter: mean wall ns per sample (the CPU column is the steadier one on a
// shared machine).
#if defined(LOSTPLOT_HAVE_SIM) && defined(LOSTPLOT_HAVE_CALIB)
#include <benchmark/benchmark.h>

#include <chrono>
#include <cstdlib>
#include <functional>
#include <memory>
#include <vector>

#include "lostplot/calib/calibrator.h"
#include "lostplot/calib/imu_channel.h"
#include "lostplot/detector/black_box_detector.h"
#include "lostplot/detector/detector.h"
#include "lostplot/detector/imu_consistency.h"
#include "lostplot/sim/config.h"
#include "lostplot/sim/simulation.h"

namespace lostplot {
namespace {

struct ImuFlight {
  VelocityStream stream;
  DetectorConfig config;
  ImuChannelSpec spec;
  std::vector<ImuSampleInput> imu;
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
    if (!calib::CalibrateImuSpec({&f.stream}, f.config, ImuResidualOptions(),
                                 &f.spec)
             .ok()) {
      std::abort();
    }
    const char* names[10] = {"qw", "qx", "qy", "qz", "ax",
                             "ay", "az", "wx", "wy", "wz"};
    for (std::size_t i = 0; i < f.stream.size(); ++i) {
      double v[10];
      for (int k = 0; k < 10; ++k) v[k] = (*f.stream.FindExtra(names[k]))[i];
      ImuSampleInput in;
      for (int k = 0; k < 4; ++k) in.world_q_body[k] = v[k];
      for (int k = 0; k < 3; ++k) in.f_body_mps2[k] = v[4 + k];
      for (int k = 0; k < 3; ++k) in.w_body_rps[k] = v[7 + k];
      f.imu.push_back(in);
    }
    return f;
  }();
  return flight;
}

// Runs `push(i)` over every sample of the flight per iteration and reports
// the mean wall ns per sample.
template <typename Push>
void TimePasses(benchmark::State& state, std::size_t samples_per_pass,
                const std::function<void()>& reset, Push push) {
  double total_ns = 0.0;
  long samples = 0;
  for (auto _ : state) {
    reset();
    const auto start = std::chrono::steady_clock::now();
    for (std::size_t i = 0; i < samples_per_pass; ++i) push(i);
    total_ns += std::chrono::duration<double, std::nano>(
                    std::chrono::steady_clock::now() - start)
                    .count();
    samples += static_cast<long>(samples_per_pass);
  }
  state.counters["mean_ns_per_sample"] = total_ns / samples;
  state.SetItemsProcessed(samples);
}

void BM_OnlineVelocityOnly(benchmark::State& state) {
  const ImuFlight& f = Flight200Hz();
  std::unique_ptr<Detector> detector;
  if (!Detector::Create(f.config, &detector).ok()) std::abort();
  const VelocityStream& s = f.stream;
  TimePasses(state, s.size(), [&] { detector->Reset(); }, [&](std::size_t i) {
    benchmark::DoNotOptimize(
        detector->Push(s.t_s[i], s.vx_mps[i], s.vy_mps[i], s.vz_mps[i]));
  });
}
BENCHMARK(BM_OnlineVelocityOnly)->Unit(benchmark::kMillisecond);

void BM_OnlineVelocityAndImu(benchmark::State& state) {
  const ImuFlight& f = Flight200Hz();
  std::unique_ptr<BlackBoxDetector> detector;
  if (!BlackBoxDetector::Create(f.config, f.spec, &detector).ok()) std::abort();
  const VelocityStream& s = f.stream;
  TimePasses(state, s.size(), [&] { detector->Reset(); }, [&](std::size_t i) {
    const double v[3] = {s.vx_mps[i], s.vy_mps[i], s.vz_mps[i]};
    benchmark::DoNotOptimize(detector->Push(s.t_s[i], v, f.imu[i]));
  });
}
BENCHMARK(BM_OnlineVelocityAndImu)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace lostplot
#endif
