// The sliding-window smoother against the EKF on the same flight in the same
// run (issue 9): one MuJoCo flight of the three-estimator scenario with an
// EKF and a smoother side by side on the same sensor (LiDAR-like pose, then
// radar-like Doppler velocity). Counters: smoother_ms_per_update = Ceres
// solve thread-CPU time per keyframe (wall time on a shared machine is
// inflated by other load; smoother_wall_ms_per_update gives it too);
// smoother_x_real_time = flight seconds per CPU second of smoother solving
// (one core); rmse_ekf_mps and
// rmse_smoother_mps = RMS body-velocity error of each against the truth;
// flight_x_real_time = the whole loop with both estimators.
#if defined(LOSTPLOT_HAVE_SIM) && defined(LOSTPLOT_HAVE_SIM_MULTI)

#include <benchmark/benchmark.h>

#include <cstdlib>
#include <string>

#include "lostplot/sim/multi_estimator.h"

namespace {

void BM_SmootherVsEkf(benchmark::State& state, const std::string& sensor) {
  lostplot::sim::MultiScenarioConfig config;
  const lostplot::Status status = lostplot::sim::LoadMultiScenario(
      std::string(LOSTPLOT_SOURCE_DIR) + "/configs/sim/three_estimators.yaml",
      &config);
  if (!status.ok()) {
    state.SkipWithError(status.message().c_str());
    return;
  }
  // EKF and smoother on the same sensor; the controller flies on the EKF.
  lostplot::sim::EstimatorSpec ekf, smoother;
  for (const auto& e : config.estimators) {
    if (e.backend == lostplot::sim::EstimatorBackend::kSmoother) smoother = e;
  }
  ekf.name = "ekf";
  ekf.backend = lostplot::sim::EstimatorBackend::kEkf;
  ekf.sensors = {sensor};
  ekf.output_rate_hz = 100.0;
  smoother.name = "smoother";
  smoother.sensors = {sensor};
  smoother.output_rate_hz = 100.0;
  config.estimators = {ekf, smoother};
  config.fly_on = 0;
  lostplot::sim::SimulationOptions options;
  options.seed = 3;
  options.duration_s = 30.0;
  lostplot::sim::MultiSimulationResult result;
  double flight_s = 0.0, wall_s = 0.0;
  for (auto _ : state) {
    const lostplot::Status run = lostplot::sim::RunMultiEstimatorSimulation(
        config, {}, options, &result);
    if (!run.ok()) {
      state.SkipWithError(run.message().c_str());
      return;
    }
    flight_s += result.summary.end_time_s;
    wall_s += result.summary.total_wall_s;
  }
  const lostplot::sim::SmootherStats& stats = result.estimators[1].smoother;
  state.counters["smoother_ms_per_update"] =
      stats.solves ? 1e3 * stats.solve_cpu_s / stats.solves : 0.0;
  state.counters["smoother_wall_ms_per_update"] =
      stats.solves ? 1e3 * stats.solve_wall_s / stats.solves : 0.0;
  state.counters["smoother_max_ms"] = 1e3 * stats.max_solve_wall_s;
  state.counters["smoother_x_real_time"] =
      stats.solve_cpu_s > 0 ? result.summary.end_time_s / stats.solve_cpu_s
                            : 0.0;
  state.counters["iterations_per_update"] =
      stats.solves ? static_cast<double>(stats.iterations) / stats.solves : 0;
  state.counters["rmse_ekf_mps"] = result.estimators[0].velocity_rmse_mps;
  state.counters["rmse_smoother_mps"] = result.estimators[1].velocity_rmse_mps;
  state.counters["flight_x_real_time"] = wall_s > 0 ? flight_s / wall_s : 0.0;
}

BENCHMARK_CAPTURE(BM_SmootherVsEkf, lidar_pose, std::string("lidar"))
    ->Unit(benchmark::kMillisecond)
    ->Iterations(1);
BENCHMARK_CAPTURE(BM_SmootherVsEkf, radar_doppler, std::string("radar"))
    ->Unit(benchmark::kMillisecond)
    ->Iterations(1);

}  // namespace

#endif  // LOSTPLOT_HAVE_SIM && LOSTPLOT_HAVE_SIM_MULTI
