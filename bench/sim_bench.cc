// Simulation speed: the full loop (physics, sensors, EKF, controller,
// output) against bare MuJoCo stepping of the same airframe in the same run.
// Counters: x_real_time = simulated seconds per wall second on one core; the
// profiled run adds each stage's share of the wall time.
#ifdef LOSTPLOT_HAVE_SIM

#include <benchmark/benchmark.h>
#include <mujoco/mujoco.h>

#include <string>

#include "lostplot/sim/config.h"
#include "lostplot/sim/ekf.h"
#include "lostplot/sim/simulation.h"

namespace {

lostplot::sim::ScenarioConfig LoadOrDie(const std::string& name) {
  lostplot::sim::ScenarioConfig scenario;
  const lostplot::Status status = lostplot::sim::LoadScenario(
      std::string(LOSTPLOT_SOURCE_DIR) + "/configs/sim/" + name + ".yaml",
      &scenario);
  if (!status.ok()) std::abort();
  return scenario;
}

// Baseline: MuJoCo alone, the x500 held up by a constant force, 1 s of
// simulated time (1000 steps) per iteration.
void BM_BareMujocoStep(benchmark::State& state) {
  const lostplot::sim::ScenarioConfig scenario = LoadOrDie("figure8");
  char error[1000] = "";
  mjModel* m =
      mj_loadXML(scenario.airframe_path.c_str(), nullptr, error, sizeof(error));
  if (m == nullptr) {
    state.SkipWithError(error);
    return;
  }
  mjData* d = mj_makeData(m);
  const int body = mj_name2id(m, mjOBJ_BODY, "body");
  for (auto _ : state) {
    mj_resetData(m, d);
    for (int i = 0; i < 1000; ++i) {
      d->xfrc_applied[6 * body + 2] = m->body_mass[body] * 9.81 * 1.001;
      mj_step(m, d);
    }
    benchmark::DoNotOptimize(d->qpos[2]);
  }
  state.counters["x_real_time"] = benchmark::Counter(
      static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
  mj_deleteData(d);
  mj_deleteModel(m);
}
BENCHMARK(BM_BareMujocoStep)->Unit(benchmark::kMillisecond);

// The full loop: one healthy 20 s flight per iteration (MuJoCo model load,
// stream building and labelling included; no file output).
void BM_FullLoop(benchmark::State& state, const char* name, bool profile) {
  const lostplot::sim::ScenarioConfig scenario = LoadOrDie(name);
  lostplot::sim::SimulationOptions options;
  options.duration_s = 20.0;
  options.profile = profile;
  double physics = 0, sensors = 0, ekf = 0, controller = 0, output = 0,
         total = 0;
  for (auto _ : state) {
    lostplot::sim::SimulationResult result;
    if (!lostplot::sim::RunSimulation(scenario, {}, options, &result).ok()) {
      state.SkipWithError("simulation failed");
      return;
    }
    benchmark::DoNotOptimize(result.stream.vx_mps.data());
    const lostplot::sim::RunSummary& s = result.summary;
    physics += s.physics_wall_s;
    sensors += s.sensors_wall_s;
    ekf += s.ekf_wall_s;
    controller += s.controller_wall_s;
    output += s.output_wall_s;
    total += s.total_wall_s;
  }
  state.counters["x_real_time"] =
      benchmark::Counter(20.0 * static_cast<double>(state.iterations()),
                         benchmark::Counter::kIsRate);
  if (profile && total > 0) {
    state.counters["physics_share"] = physics / total;
    state.counters["sensors_share"] = sensors / total;
    state.counters["ekf_share"] = ekf / total;
    state.counters["controller_share"] = controller / total;
    state.counters["output_share"] = output / total;
    state.counters["other_share"] =
        (total - physics - sensors - ekf - controller - output) / total;
  }
}
BENCHMARK_CAPTURE(BM_FullLoop, figure8_100hz, "figure8", false)
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_FullLoop, aggressive_200hz, "aggressive", false)
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_FullLoop, figure8_profiled, "figure8", true)
    ->Unit(benchmark::kMillisecond);

// The EKF's two hot operations.
void BM_EkfPropagate(benchmark::State& state) {
  lostplot::sim::ErrorStateEkf ekf(lostplot::sim::EkfConfig(),
                                   lostplot::sim::ImuConfig(), 9.81);
  ekf.Initialize(lostplot::sim::EkfState());
  for (auto _ : state) {
    ekf.Propagate(Eigen::Vector3d(0.1, 0.0, 9.81),
                  Eigen::Vector3d(0.0, 0.01, 0.0), 0.005);
    benchmark::DoNotOptimize(ekf.state().velocity_mps.x());
  }
}
BENCHMARK(BM_EkfPropagate);

void BM_EkfPoseUpdate(benchmark::State& state) {
  lostplot::sim::ErrorStateEkf ekf(lostplot::sim::EkfConfig(),
                                   lostplot::sim::ImuConfig(), 9.81);
  ekf.Initialize(lostplot::sim::EkfState());
  double t = 0.0;
  for (auto _ : state) {
    t += 0.04;
    ekf.UpdatePose(0, Eigen::Vector3d(0.01, 0.0, 0.0),
                   Eigen::Quaterniond::Identity(), 0.02, 0.01, 0.03, t);
    benchmark::DoNotOptimize(ekf.state().position_m.x());
  }
}
BENCHMARK(BM_EkfPoseUpdate);

}  // namespace

#endif  // LOSTPLOT_HAVE_SIM
