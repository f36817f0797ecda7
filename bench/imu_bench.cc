// The online path with the IMU consistency channel beside the velocity-only
// detector, on the same simulated 200 Hz flight, one sample at a time: the
// velocity Detector's Push (baseline) and the BlackBoxDetector's Push (the
// velocity detector, the residual of the sample's interval, the IMU window
// scorer and, on each decision, the IMU score and the joint decision).
// Counter: mean wall ns per sample (the CPU column is the steadier one on a
// shared machine).
//
// The live paths around it, on the same flight and in the same run:
//   BM_OnlineImuDelayLine  live `detect -` with an IMU latency of 0.05 s:
//                          each row through ImuDelayLine (sized for 200 Hz),
//                          then the BlackBoxDetector's Push.
//   BM_ServiceImuDirect    the service's IMU path as `serve` takes it in
//                          time order: PushImu, PushAttitude, PushSample
//                          (decisions as JSON lines to a counting sink).
//   BM_ServiceImuSync      the same through service::ImuSync as the ROS
//                          nodes give it (each odometry sample before its
//                          IMU: AddSample, Release, AddImu, Release).
#if defined(LOSTPLOT_HAVE_SIM) && defined(LOSTPLOT_HAVE_CALIB)
#include <benchmark/benchmark.h>
#include <stdlib.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "lostplot/calib/calibrator.h"
#include "lostplot/calib/imu_channel.h"
#include "lostplot/detector/black_box_detector.h"
#include "lostplot/detector/detector.h"
#include "lostplot/detector/imu_consistency.h"
#include "lostplot/detector/imu_delay_line.h"
#include "lostplot/sim/config.h"
#include "lostplot/sim/simulation.h"
#ifdef LOSTPLOT_HAVE_SERVICE
#include "lostplot/base/fixed_ring.h"
#include "lostplot/service/imu_sync.h"
#include "lostplot/service/json_lines.h"
#include "lostplot/service/service.h"
#endif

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

void BM_OnlineImuDelayLine(benchmark::State& state) {
  const ImuFlight& f = Flight200Hz();
  std::unique_ptr<BlackBoxDetector> detector;
  if (!BlackBoxDetector::Create(f.config, f.spec, &detector).ok()) std::abort();
  const VelocityStream& s = f.stream;
  constexpr double kLatency_s = 0.05;
  std::unique_ptr<ImuDelayLine> line;
  // The rows waiting for their IMU, as `detect -` keeps them.
  FixedRing<std::size_t> rows(ImuDelayLine::CapacityFor(kLatency_s, 200.0));
  auto give = [&] {
    while (line->ready() > 0) {
      double x[6];
      line->Pop(x);
      const std::size_t j = rows.front();
      rows.pop_front();
      ImuSampleInput in = f.imu[j];
      std::copy(x, x + 3, in.f_body_mps2);
      std::copy(x + 3, x + 6, in.w_body_rps);
      const double v[3] = {s.vx_mps[j], s.vy_mps[j], s.vz_mps[j]};
      benchmark::DoNotOptimize(detector->Push(s.t_s[j], v, in));
    }
  };
  TimePasses(
      state, s.size(),
      [&] {
        detector->Reset();
        rows.clear();
        line = std::make_unique<ImuDelayLine>(kLatency_s, 200.0);
      },
      [&](std::size_t i) {
        const double x[6] = {f.imu[i].f_body_mps2[0], f.imu[i].f_body_mps2[1],
                             f.imu[i].f_body_mps2[2], f.imu[i].w_body_rps[0],
                             f.imu[i].w_body_rps[1],  f.imu[i].w_body_rps[2]};
        rows.push_back(i);
        line->Push(s.t_s[i], x);
        give();
        if (i + 1 == s.size()) {
          line->Finish();
          give();
        }
      });
  if (line->grown() != 0 || rows.grown() != 0) std::abort();
}
BENCHMARK(BM_OnlineImuDelayLine)->Unit(benchmark::kMillisecond);

#ifdef LOSTPLOT_HAVE_SERVICE
// The flight's config with its imu block, in a temporary file (removed at
// exit).
const std::string& ImuConfigPath() {
  struct File {
    std::string folder, path;
    ~File() {
      std::remove(path.c_str());
      rmdir(folder.c_str());
    }
  };
  static const File file = [] {
    File f;
    char folder[] = "/tmp/lostplot_imu_bench_XXXXXX";
    if (mkdtemp(folder) == nullptr) std::abort();
    f.folder = folder;
    f.path = f.folder + "/imu.yaml";
    DetectorConfig config = Flight200Hz().config;
    config.imu = Flight200Hz().spec;
    if (!SaveDetectorConfig(f.path, config).ok()) std::abort();
    return f;
  }();
  return file.path;
}

// One pass of the flight through a fresh service per iteration, by
// `through_sync` or in time order.
void ServiceImu(benchmark::State& state, bool through_sync) {
  const ImuFlight& f = Flight200Hz();
  const VelocityStream& s = f.stream;
  service::ServiceConfig config;
  service::EstimatorSpec e;
  e.name = "a";
  e.config_path = ImuConfigPath();
  e.stale_timeout_s = 3600.0;
  config.estimators.push_back(e);
  std::size_t bytes = 0;
  service::JsonLinesListener listener([&bytes](std::string_view line) { bytes += line.size(); });
  std::unique_ptr<service::Service> svc;
  std::unique_ptr<service::ImuSync> sync;
  TimePasses(
      state, s.size(),
      [&] {
        if (!service::Service::Create(config, {}, &listener, 0.0, &svc).ok()) std::abort();
        listener.set_service(svc.get());
        if (!svc->imu_on(0)) std::abort();
        sync = std::make_unique<service::ImuSync>(0, svc->detector_config(0));
      },
      [&](std::size_t i) {
        const ImuSampleInput& in = f.imu[i];
        const double v[3] = {s.vx_mps[i], s.vy_mps[i], s.vz_mps[i]};
        if (through_sync) {
          sync->AddSample(s.t_s[i], v, in.world_q_body, 0.0);
          sync->Release(svc.get(), 0.0, false);
          sync->AddImu(s.t_s[i], in.f_body_mps2, in.w_body_rps);
          sync->Release(svc.get(), 0.0, false);
        } else {
          svc->PushImu(0, s.t_s[i], in.f_body_mps2, in.w_body_rps);
          svc->PushAttitude(0, s.t_s[i], in.world_q_body);
          svc->PushSample(0, s.t_s[i], v, 0.0);
        }
      });
  if (sync->grown() != 0) std::abort();
  benchmark::DoNotOptimize(bytes);
}

void BM_ServiceImuDirect(benchmark::State& state) { ServiceImu(state, false); }
BENCHMARK(BM_ServiceImuDirect)->Unit(benchmark::kMillisecond);
void BM_ServiceImuSync(benchmark::State& state) { ServiceImu(state, true); }
BENCHMARK(BM_ServiceImuSync)->Unit(benchmark::kMillisecond);
#endif  // LOSTPLOT_HAVE_SERVICE

}  // namespace
}  // namespace lostplot
#endif
