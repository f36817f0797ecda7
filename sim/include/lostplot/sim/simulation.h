// One simulated flight: MuJoCo quadrotor, rotors and wind, IMU and
// exteroceptive sensors, injected faults, the error-state EKF and the
// position controller flying on it, written as a labelled velocity stream.
//
// The loop (physics at 1 kHz, the MJCF's timestep; sim/src/flight.h, which
// runs it for the several estimators of multi_estimator.h too):
//   every physics step: motor lag, forces (rotors, drag, wind) -> mj_step,
//     truth history, IMU internal sample;
//   every IMU sample (imu.rate_hz): EKF propagation, then the updates whose
//     measurements have arrived, then the controller;
//   every sensor period: a measurement from the truth history (with faults);
//   every output period (output_rate_hz): one stream sample.
//
// The stream's columns (DESIGN.md's stream CSV plus extras):
//   t (s), vx,vy,vz (EKF body-frame velocity, m/s), vx_true,vy_true,vz_true
//   (true body-frame velocity, m/s), label (0/1 per 0.1 s window, labels.h),
//   fault (names of active faults joined by '+'), and the extras
//   var_vx,var_vy,var_vz (EKF body-frame velocity variances, (m/s)^2),
//   nis (NIS of the EKF's latest update, accepted or rejected) and nis_dof
//   (its dimension; 0 before the first update).
// Its comment lines give the scenario, seed, faults and outcome.
//
// Determinism: a run depends only on its configuration and seed; the same
// inputs give a byte-identical stream on any thread.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "lostplot/base/status.h"
#include "lostplot/detector/stream.h"
#include "lostplot/sim/config.h"

namespace lostplot::sim {

// Names of the extra stream columns the simulation writes.
inline constexpr const char* kVarVxColumn = "var_vx";
inline constexpr const char* kVarVyColumn = "var_vy";
inline constexpr const char* kVarVzColumn = "var_vz";
inline constexpr const char* kNisColumn = "nis";
inline constexpr const char* kNisDofColumn = "nis_dof";

struct SimulationOptions {
  // The run's seed: sensor noise, turn-on biases, wind, waypoints, faults.
  std::uint64_t seed = 1;
  // When positive, override the scenario's duration_s and output_rate_hz.
  double duration_s = 0.0;
  double output_rate_hz = 0.0;
  // Measure the wall time of each stage (physics, sensors, EKF, controller,
  // output) into RunSummary; costs a few clock reads per step.
  bool profile = false;
  // Write the IMU consistency columns (detector/IMU_CONSISTENCY.md): the
  // estimator's attitude qw,qx,qy,qz (world from body) on every row and
  // ax,ay,az,wx,wy,wz, the mean over each row's interval of the IMU samples
  // the estimator took (held over the period ending at each stamp). Needs
  // the IMU at least as fast as the output. Off by default, so that streams
  // and their digests stay as they were.
  bool imu_columns = false;
};

// The stream comment's part on the IMU columns.
inline constexpr const char* kImuColumnsComment =
    "; qw,qx,qy,qz EKF attitude world from body; ax,ay,az m/s^2, wx,wy,wz "
    "rad/s the IMU the estimator took, mean over each row's interval";

// Fails (a config error naming the scenario) when options.imu_columns asks
// for IMU columns but the scenario's IMU is slower than `output_rate_hz`.
Status CheckImuColumnsFit(const ScenarioConfig& scenario,
                          double output_rate_hz,
                          const SimulationOptions& options);

enum class RunOutcome { kCompleted, kCrashed, kFlyaway };
const char* RunOutcomeName(RunOutcome outcome);

// What happened in a run.
struct RunSummary {
  RunOutcome outcome = RunOutcome::kCompleted;
  // Why the run ended early ("" when completed).
  std::string detail;
  // Simulated time at the end, s, and the number of physics steps.
  double end_time_s = 0.0;
  long physics_steps = 0;
  std::size_t samples = 0;
  // RMS of |v_est - v_true| over all samples, m/s.
  double velocity_rmse_mps = 0.0;
  // Label windows and the faulty ones.
  std::size_t label_windows = 0;
  std::size_t faulty_windows = 0;
  double faulty_fraction() const {
    return label_windows ? static_cast<double>(faulty_windows) / label_windows
                         : 0.0;
  }
  // Means over output samples in flight of the velocity NEES (3 dof) and the
  // full error-state NEES (15 dof) against the truth; a consistent filter
  // gives about 3 and 15.
  double velocity_nees_mean = 0.0;
  double state_nees_mean = 0.0;
  // The same per 3-dof block (position, velocity, attitude, accelerometer
  // bias, gyroscope bias), each against its marginal covariance; about 3
  // each when consistent.
  double block_nees_mean[5] = {0.0, 0.0, 0.0, 0.0, 0.0};
  // RMS horizontal distance between the true position and the reference in
  // the pattern phase, m.
  double tracking_rms_m = 0.0;
  long updates_accepted = 0;
  long updates_rejected = 0;
  // Sum of MuJoCo's warning counters at the end (0 in a healthy run).
  int mujoco_warnings = 0;
  // Wall time per stage when profiling, s.
  double physics_wall_s = 0.0, sensors_wall_s = 0.0, ekf_wall_s = 0.0,
         controller_wall_s = 0.0, output_wall_s = 0.0, total_wall_s = 0.0;
};

struct SimulationResult {
  VelocityStream stream;
  RunSummary summary;
};

// Runs one flight. `scenario` must be valid and `faults` must fit it; errors
// are returned for an unloadable airframe or an invalid combination. A crash
// or flyaway is not an error: the stream ends there and the summary says so.
Status RunSimulation(const ScenarioConfig& scenario,
                     const std::vector<FaultSpec>& faults,
                     const SimulationOptions& options,
                     SimulationResult* result);

}  // namespace lostplot::sim
