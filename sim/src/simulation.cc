#include "lostplot/sim/simulation.h"

#include <string>
#include <vector>

#include "flight.h"
#include "lostplot/base/number_format.h"

namespace lostplot::sim {

Status CheckImuColumnsFit(const ScenarioConfig& scenario,
                          double output_rate_hz,
                          const SimulationOptions& options) {
  if (options.imu_columns && scenario.imu.rate_hz < output_rate_hz) {
    return Status::Config(
        scenario.source + ": the IMU columns need the IMU (imu.rate_hz " +
        FormatNumber(scenario.imu.rate_hz) +
        " Hz) at least as fast as the output (" +
        FormatNumber(output_rate_hz) + " Hz)");
  }
  return Status::Ok();
}

const char* RunOutcomeName(RunOutcome outcome) {
  switch (outcome) {
    case RunOutcome::kCompleted:
      return "completed";
    case RunOutcome::kCrashed:
      return "crashed";
    case RunOutcome::kFlyaway:
      return "flyaway";
  }
  return "?";
}

Status RunSimulation(const ScenarioConfig& scenario_in,
                     const std::vector<FaultSpec>& faults,
                     const SimulationOptions& options,
                     SimulationResult* result) {
  ScenarioConfig scenario = scenario_in;
  if (options.duration_s > 0.0) scenario.duration_s = options.duration_s;
  if (options.output_rate_hz > 0.0)
    scenario.output_rate_hz = options.output_rate_hz;
  Status status = scenario.Validate();
  if (!status.ok()) return status;
  status = CheckImuColumnsFit(scenario, scenario.output_rate_hz, options);
  if (!status.ok()) return status;

  // The faults and the airframe (MuJoCo model and our parameters).
  internal::Flight flight;
  status = flight.Load(scenario, faults);
  if (!status.ok()) return status;

  // The flight loop with one estimator: an EKF fusing every sensor, with
  // the diagnostics (variance and NIS columns, NEES, tracking error).
  internal::EkfFlightEstimator estimator(scenario.ekf, scenario.imu,
                                         flight.gravity_mps2());
  VelocityStream& stream = result->stream;
  stream = VelocityStream();
  stream.source = scenario.name;
  std::vector<internal::FlightEstimatorSlot> slots(1);
  internal::FlightEstimatorSlot& slot = slots[0];
  slot.estimator = &estimator;
  for (const SensorConfig& sensor : scenario.sensors)
    slot.sensors.push_back(sensor.name);
  slot.init_stream = "ekf_init";
  slot.output_rate_hz = scenario.output_rate_hz;
  slot.stream = &stream;
  internal::FlightOptions flight_options;
  flight_options.seed = options.seed;
  flight_options.diagnostics = true;
  flight_options.profile = options.profile;
  flight_options.imu_columns = options.imu_columns;
  RunSummary& summary = result->summary;
  flight.Fly(flight_options, &slots, &summary);
  if (!slot.imu_status.ok()) return slot.imu_status;

  // The estimator's part of the summary.
  summary.samples = stream.size();
  summary.velocity_rmse_mps = slot.velocity_rmse_mps;
  summary.label_windows = slot.labels.windows;
  summary.faulty_windows = slot.labels.faulty;
  summary.velocity_nees_mean = slot.velocity_nees_mean;
  summary.state_nees_mean = slot.state_nees_mean;
  for (int b = 0; b < 5; ++b)
    summary.block_nees_mean[b] = slot.block_nees_mean[b];
  summary.updates_accepted = estimator.ekf()->updates_accepted();
  summary.updates_rejected = estimator.ekf()->updates_rejected();

  // Provenance comments.
  stream.comments = internal::FlightComments(
      "lostplot simulate: scenario " + scenario.name + ", airframe " +
          scenario.airframe + ", seed " + std::to_string(options.seed),
      scenario, scenario.output_rate_hz, faults, summary,
      std::string(
          "columns: t s; vx,vy,vz EKF body-frame velocity m/s; *_true true "
          "body-frame velocity m/s; label 0/1 per 0.1 s window (mean |error| "
          "> 0.2 m/s); fault active fault names; var_vx,var_vy,var_vz EKF "
          "velocity variance (m/s)^2; nis,nis_dof latest EKF update") +
          (options.imu_columns ? kImuColumnsComment : ""));
  return Status::Ok();
}

}  // namespace lostplot::sim
