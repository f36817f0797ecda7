// lostplot simulate: one simulated flight written as a labelled stream CSV.
#include <memory>

#include "commands.h"
#include "lostplot/base/number_format.h"
#include "lostplot/sim/config.h"
#include "lostplot/sim/simulation.h"

namespace lostplot::cli {
namespace {

struct SimulateArgs {
  std::string scenario;
  std::vector<std::string> faults;
  std::uint64_t seed = 1;
  double duration_s = 0.0;
  double rate_hz = 0.0;
  bool imu_columns = false;
  std::string output;
};

Status RunSimulate(const SimulateArgs& args) {
  std::vector<NamedPath> inputs = Named("--fault", args.faults);
  inputs.push_back({"--scenario", args.scenario});
  Status status = CheckOutputPaths(inputs, {{"-o", args.output}});
  if (!status.ok()) return status;
  sim::ScenarioConfig scenario;
  status = sim::LoadScenario(args.scenario, &scenario);
  if (!status.ok()) return status;
  std::vector<sim::FaultSpec> faults;
  for (const std::string& path : args.faults) {
    status = sim::LoadFaults(path, &faults);
    if (!status.ok()) return status;
  }
  // The faults must fit the flight that will run (--duration included).
  sim::ScenarioConfig flown = scenario;
  if (args.duration_s > 0.0) flown.duration_s = args.duration_s;
  status = sim::CheckFaultsFit(flown, faults);
  if (!status.ok()) return status;
  for (const sim::FaultSpec& f : faults) {
    if (!(f.start_s < flown.duration_s)) {
      Warning(f.source + ": line " + std::to_string(f.line) + ": fault '" + f.name +
              "' starts at " + FormatNumber(f.start_s) + " s, at or after the end of the " +
              FormatNumber(flown.duration_s) + " s flight: it will not act");
    }
  }
  sim::SimulationOptions options;
  options.seed = args.seed;
  options.duration_s = args.duration_s;
  options.output_rate_hz = args.rate_hz;
  options.imu_columns = args.imu_columns;
  sim::SimulationResult result;
  status = sim::RunSimulation(scenario, faults, options, &result);
  if (!status.ok()) return status;
  status = WriteStreamCsv(args.output, result.stream);
  if (!status.ok()) return status;
  const sim::RunSummary& s = result.summary;
  Info("simulate: " + scenario.name + " seed " + std::to_string(args.seed) +
       ": " + sim::RunOutcomeName(s.outcome) +
       (s.detail.empty() ? "" : " (" + s.detail + ")") + ", " +
       FormatNumber(s.end_time_s) + " s, " + std::to_string(s.samples) +
       " samples, velocity RMSE " + FormatNumber(s.velocity_rmse_mps) +
       " m/s, faulty windows " + std::to_string(s.faulty_windows) + "/" +
       std::to_string(s.label_windows) + ", NEES v " +
       FormatNumber(s.velocity_nees_mean) + " (3 dof) state " +
       FormatNumber(s.state_nees_mean) + " (15 dof), " +
       FormatNumber(s.total_wall_s) + " s wall -> " + args.output);
  Detail("simulate: NEES per block (3 dof each): position " +
         FormatNumber(s.block_nees_mean[0]) + ", velocity " +
         FormatNumber(s.block_nees_mean[1]) + ", attitude " +
         FormatNumber(s.block_nees_mean[2]) + ", accelerometer bias " +
         FormatNumber(s.block_nees_mean[3]) + ", gyroscope bias " +
         FormatNumber(s.block_nees_mean[4]) + "; updates accepted " +
         std::to_string(s.updates_accepted) + ", rejected " +
         std::to_string(s.updates_rejected));
  if (s.mujoco_warnings > 0) {
    Warning("simulate: MuJoCo raised " + std::to_string(s.mujoco_warnings) +
            " warnings");
  }
  return Status::Ok();
}

}  // namespace

void AddSimulateCommand(CLI::App* app, Runner* runner) {
  auto args = std::make_shared<SimulateArgs>();
  CLI::App* command =
      app->add_subcommand("simulate",
                          "Simulate one quadrotor flight (MuJoCo, IMU and "
                          "sensors, EKF, faults) and "
                          "write its labelled velocity stream");
  command->footer(
      "Output: the stream CSV with t,vx,vy,vz (EKF body-frame velocity, m/s),\n"
      "vx_true,vy_true,vz_true, label (0/1 per 0.1 s window: mean |v - "
      "v_true|\n"
      "> 0.2 m/s), fault (active fault names), var_vx,var_vy,var_vz (EKF\n"
      "velocity variance, (m/s)^2) and nis,nis_dof (latest EKF update).\n"
      "A crash or flyaway ends the stream early and is recorded in its "
      "comments.");
  command
      ->add_option("--scenario", args->scenario,
                   "Scenario YAML (configs/sim/NAME.yaml)")
      ->required();
  command->add_option("--fault", args->faults,
                      "Fault YAML (configs/faults/F.yaml); repeatable");
  command->add_option("--seed", args->seed, "Random seed")
      ->capture_default_str();
  command
      ->add_option("--duration", args->duration_s,
                   "Flight length, s (default: the scenario's)")
      ->check(PositiveFinite());
  command
      ->add_option("--rate", args->rate_hz,
                   "EKF output rate, Hz (default: the scenario's)")
      ->check(PositiveFinite());
  command->add_flag("--imu-columns", args->imu_columns,
                    "Add the IMU consistency columns: qw,qx,qy,qz (EKF "
                    "attitude, world from body), ax,ay,az (m/s^2), wx,wy,wz "
                    "(rad/s): the IMU the EKF took, mean over each row's "
                    "interval");
  command->add_option("-o,--output", args->output, "Output stream CSV")
      ->required();
  command->callback([args, runner] {
    *runner = [args]() -> Status { return RunSimulate(*args); };
  });
}

}  // namespace lostplot::cli
