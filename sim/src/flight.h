// The flight loop that RunSimulation (simulation.h) and
// RunMultiEstimatorSimulation (multi_estimator.h) share: one MuJoCo flight
// whose IMU and exteroceptive sensors feed N estimators side by side, each
// fusing its own sensors and writing its own stream, with the controller
// flying on one of them. RunSimulation is the case N = 1: an EKF that fuses
// every sensor, with the diagnostics (variance and NIS columns, NEES,
// tracking error) switched on.
//
// The loop (physics at 1 kHz, the MJCF's timestep; its named stages are
// FlightLoop's, flight_loop.h):
//   every physics step: motor lag, forces (rotors, drag, wind) -> mj_step,
//     truth history, IMU internal sample, crash and flyaway checks;
//   every sensor period: a measurement from the truth history (with faults);
//   every delayed IMU sample: each estimator propagates, then takes the
//     measurements of its own sensors that have arrived, in order of
//     arrival; then the controller;
//   every output period of an estimator: one sample of its stream.
//
// Lifecycle: Flight::Load (the faults and the airframe), then the estimators made with
// Flight::gravity_mps2(), then Flight::Fly once. Internal to lostplot_sim
// and lostplot_sim_multi; not installed.
#pragma once

#include <Eigen/Core>
#include <chrono>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "lostplot/base/status.h"
#include "lostplot/detector/stream.h"
#include "lostplot/sim/config.h"
#include "lostplot/sim/dynamics.h"
#include "lostplot/sim/ekf.h"
#include "lostplot/sim/labels.h"
#include "lostplot/sim/sensors.h"
#include "lostplot/sim/simulation.h"

namespace lostplot::sim::internal {

// Noise of one measurement as the estimator assumes it: 1 sigma per axis,
// already scaled by the speed model of config.h.
struct MeasurementSigma {
  double position_m = 0.0;
  double attitude_rad = 0.0;
  double velocity_mps = 0.0;
};

// A state estimator that a flight feeds. The flight calls Initialize once
// (at the first delayed IMU sample), then Propagate for every later IMU
// sample and Fuse for every arrived measurement of a sensor it fuses. Not
// thread-safe; one flight at a time.
class FlightEstimator {
 public:
  virtual ~FlightEstimator() = default;
  // Starts from `state` at t_s (s).
  virtual void Initialize(double t_s, const EkfState& state) = 0;
  // Takes one IMU sample (body frame, at sample.t_s); the previous one was
  // at previous_t_s (s, < sample.t_s).
  virtual void Propagate(const ImuSample& sample, double previous_t_s) = 0;
  // Fuses `meas`, a measurement of kind `kind`, taken age_s (s, >= 0)
  // before time_s, the time of the estimator's latest IMU sample (s).
  virtual void Fuse(const Measurement& meas, SensorKind kind,
                    const MeasurementSigma& sigma, double age_s,
                    double time_s) = 0;
  // The estimate at the latest IMU sample, its world acceleration (m/s^2),
  // body rate (rad/s) and body-frame velocity (m/s).
  virtual const EkfState& state() const = 0;
  virtual const Eigen::Vector3d& acceleration_world_mps2() const = 0;
  virtual const Eigen::Vector3d& angular_rate_body_rps() const = 0;
  virtual Eigen::Vector3d VelocityBody() const = 0;
  // The error-state EKF behind it (covariance, NIS, update counters), or
  // null when it is not one.
  virtual const ErrorStateEkf* ekf() const { return nullptr; }
};

// FlightEstimator on the error-state EKF (ekf.h).
class EkfFlightEstimator final : public FlightEstimator {
 public:
  // `gravity_mps2` is g (positive), Flight::gravity_mps2().
  EkfFlightEstimator(const EkfConfig& config, const ImuConfig& imu,
                     double gravity_mps2);
  void Initialize(double t_s, const EkfState& state) override;
  void Propagate(const ImuSample& sample, double previous_t_s) override;
  void Fuse(const Measurement& meas, SensorKind kind,
            const MeasurementSigma& sigma, double age_s,
            double time_s) override;
  const EkfState& state() const override { return ekf_.state(); }
  const Eigen::Vector3d& acceleration_world_mps2() const override {
    return ekf_.acceleration_world_mps2();
  }
  const Eigen::Vector3d& angular_rate_body_rps() const override {
    return ekf_.angular_rate_body_rps();
  }
  Eigen::Vector3d VelocityBody() const override { return ekf_.VelocityBody(); }
  const ErrorStateEkf* ekf() const override { return &ekf_; }

 private:
  ErrorStateEkf ekf_;
};

// One estimator of a flight: what it fuses, where its samples go and, after
// Fly(), what its stream measured.
struct FlightEstimatorSlot {
  // The estimator, fresh (not initialised). Not owned; must outlive Fly().
  FlightEstimator* estimator = nullptr;
  // Names of the scenario sensors it fuses. Its `fault` column names the
  // active faults on these sensors or on the IMU.
  std::vector<std::string> sensors;
  // The DeriveSeed stream (random.h) of its initial-error draws.
  std::string init_stream;
  // Its stream's output rate, Hz (> 0).
  double output_rate_hz = 100.0;
  // Its stream, reset and named by the caller. Not owned; Fly() appends the
  // samples and the labels (labels.h), nothing else.
  VelocityStream* stream = nullptr;

  // Set by Fly(): the label counts and velocity RMSE of the stream (m/s) and,
  // with FlightOptions::diagnostics on an EKF, the NEES means of
  // RunSummary (0 otherwise).
  LabelCounts labels;
  // With FlightOptions::imu_columns: whether the IMU columns were made.
  Status imu_status;
  double velocity_rmse_mps = 0.0;
  double velocity_nees_mean = 0.0;
  double state_nees_mean = 0.0;
  double block_nees_mean[5] = {0.0, 0.0, 0.0, 0.0, 0.0};
};

struct FlightOptions {
  // The flight's seed (SimulationOptions::seed).
  std::uint64_t seed = 1;
  // Index of the slot the controller flies on (unless the scenario's
  // controller flies on the truth). Valid [0, slots).
  int fly_on = 0;
  // RunSimulation's diagnostics: the stream of every EKF estimator gets the
  // extra columns of simulation.h (var_vx..nis_dof) and its slot the NEES
  // means; the summary gets tracking_rms_m.
  bool diagnostics = false;
  // Measure the wall time of each stage into the summary
  // (SimulationOptions::profile).
  bool profile = false;
  // Every stream gets the IMU consistency columns
  // (SimulationOptions::imu_columns); a failure to make them is in the
  // slot's imu_status.
  bool imu_columns = false;
};

// The airframe of one flight and the loop that flies it.
class Flight {
 public:
  Flight();
  ~Flight();
  Flight(const Flight&) = delete;
  Flight& operator=(const Flight&) = delete;

  // Checks that `faults` fit `scenario` (CheckFaultsFit), starts the wall
  // clock of RunSummary::total_wall_s, then loads and checks the scenario's
  // airframe (MJCF at 1 kHz, one free body). `scenario` must be valid; the
  // flight keeps copies of both. Errors name the fault or the file.
  Status Load(const ScenarioConfig& scenario,
              const std::vector<FaultSpec>& faults);
  // g of the loaded model, m/s^2 (positive).
  double gravity_mps2() const { return gravity_mps2_; }

  // Flies the scenario once (after Load) with the estimators of `slots` (at
  // least one; with options.diagnostics every estimator that is an EKF gets
  // the diagnostics).
  // Resets `summary` and fills its flight fields: outcome, detail,
  // end_time_s, physics_steps, mujoco_warnings, total_wall_s, tracking_rms_m
  // with diagnostics and the stage wall times when profiling; the
  // estimators' fields are the caller's (from the slots). Deterministic in
  // the scenario, faults, slots and seed.
  void Fly(const FlightOptions& options,
           std::vector<FlightEstimatorSlot>* slots, RunSummary* summary);

 private:
  struct ModelDeleter {
    void operator()(mjModel_* model) const;
  };
  ScenarioConfig scenario_;
  std::vector<FaultSpec> faults_;
  std::unique_ptr<mjModel_, ModelDeleter> model_;
  Airframe airframe_;
  double gravity_mps2_ = 0.0;
  std::chrono::steady_clock::time_point wall_start_;
};

// The comment lines of a flight's stream: `first`, then the duration and
// output rate (Hz), the faults, the outcome of `summary`, and `columns`.
std::vector<std::string> FlightComments(const std::string& first,
                                        const ScenarioConfig& scenario,
                                        double output_rate_hz,
                                        const std::vector<FaultSpec>& faults,
                                        const RunSummary& summary,
                                        const std::string& columns);

}  // namespace lostplot::sim::internal
