// The stages of one flight (Flight::Fly, flight.h), named as MuJoCo names
// the steps of mj_step: one FlightLoop holds the mutable data of a flight
// (mjData, the sensor and estimator state, the summary so far), the loaded
// model and scenario are read only.
//
// Every physics step (1 kHz) runs, in this order:
//   StepPhysics      motor lag, wind and forces -> mj_step, truth history;
//   CheckFlight      crash and flyaway checks (which end the flight), the
//                    tracking error;
//   SenseImu         the IMU's internal sample (blade-pass vibration);
//   SenseExternal    the exteroceptive measurements that are due, into the
//                    queue of pending measurements (faults applied);
//   Estimate         when a delayed IMU sample comes out of the latency
//                    ring (DelayImu): each estimator propagates
//                    (Propagate), then fuses the measurements of its
//                    sensors that have arrived (FuseArrived);
//   Control          after Estimate: the controller on the pilot estimator
//                    (or the truth) sets the rotor command;
//   Record           every output period of an estimator: one sample of its
//                    stream (and its NEES with the diagnostics).
// After the last step, FinishImuColumns and FinishSlots fill the IMU columns,
// labels and measures of the streams, and FinishSummary the flight's summary.
//
// Internal to lostplot_sim; not installed.
#pragma once

#include <mujoco/mujoco.h>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <chrono>
#include <cstdint>
#include <memory>
#include <vector>

#include "flight.h"
#include "lostplot/detector/imu_consistency.h"
#include "controller.h"
#include "lostplot/sim/dynamics.h"
#include "lostplot/sim/faults.h"
#include "lostplot/sim/random.h"
#include "lostplot/sim/sensors.h"
#include "lostplot/sim/trajectory.h"

namespace lostplot::sim::internal {

// A monotonic stopwatch that only reads the clock when enabled.
class StageClock {
 public:
  explicit StageClock(bool enabled) : enabled_(enabled) {
    if (enabled_) last_ = std::chrono::steady_clock::now();
  }
  // Adds the time since the last charge (or construction) to `*seconds`.
  void Charge(double* seconds) {
    if (!enabled_) return;
    const auto now = std::chrono::steady_clock::now();
    *seconds += std::chrono::duration<double>(now - last_).count();
    last_ = now;
  }

 private:
  bool enabled_;
  std::chrono::steady_clock::time_point last_;
};

// The loop's state of one estimator.
struct RunningEstimator {
  FlightEstimatorSlot* slot = nullptr;
  FlightEstimator* estimator = nullptr;
  // The EKF when it gets the diagnostics, else null.
  const ErrorStateEkf* diagnosed = nullptr;
  std::vector<bool> fuses;      // by scenario sensor index
  std::vector<int> own_faults;  // indices into the fault list
  Rng init_rng{1};
  bool ready = false;
  double time_s = 0.0;
  long output_index = 1;
  double nees_v_sum = 0.0, nees_x_sum = 0.0;
  double nees_block_sum[5] = {0.0, 0.0, 0.0, 0.0, 0.0};
  long nees_count = 0;
  // Index of the qw column in the stream's extras, or -1.
  int q_column = -1;
};

// What one physics step found, handed from stage to stage.
struct StepState {
  // Time after the step, s.
  double t_s = 0.0;
  // World velocity before the step, m/s.
  Eigen::Vector3d velocity_before_mps = Eigen::Vector3d::Zero();
  // The truth after the step: world position, attitude (normalised) and its
  // rotation matrix, world velocity and body rate.
  Eigen::Vector3d position_m = Eigen::Vector3d::Zero();
  Eigen::Quaterniond world_q_body = Eigen::Quaterniond::Identity();
  Eigen::Matrix3d world_R_body = Eigen::Matrix3d::Identity();
  Eigen::Vector3d velocity_mps = Eigen::Vector3d::Zero();
  Eigen::Vector3d rate_body_rps = Eigen::Vector3d::Zero();
  // The reference at t_s, its position raised by the standing height.
  ReferenceState reference;
  Eigen::Vector3d reference_position_m = Eigen::Vector3d::Zero();
  // Whether the IMU gave an output sample this step, and the sample.
  bool imu_due = false;
  ImuSample imu_sample;
};

// One flight being flown. Made by Flight::Fly, which calls Run() once; the
// references must outlive it.
class FlightLoop {
 public:
  // Sets up the loop's parts (mjData, trajectory, rotors, wind, IMU,
  // controller, faults, sensor schedule) and the estimators of `slots`
  // (their sensors, faults, initial-error streams and the columns of their
  // streams, reserved for the whole flight).
  FlightLoop(const ScenarioConfig& scenario,
             const std::vector<FaultSpec>& faults, const Airframe& airframe,
             const mjModel* model, double gravity_mps2,
             const FlightOptions& options,
             std::vector<FlightEstimatorSlot>* slots, RunSummary* summary);
  ~FlightLoop();
  FlightLoop(const FlightLoop&) = delete;
  FlightLoop& operator=(const FlightLoop&) = delete;

  // Resets the summary and flies every physics step until the end of the
  // scenario or a crash or flyaway, then fills the slots and the summary
  // (all but total_wall_s, which is the Flight's).
  void Run();

 private:
  struct DataDeleter {
    void operator()(mjData* d) const { mj_deleteData(d); }
  };

  // Reads the slots and the scenario's sensors and faults; writes
  // estimators_ (and the extra columns and reservations of each stream)
  // and guess_estimator_.
  void SetUpEstimators(std::vector<FlightEstimatorSlot>* slots);

  // Reads the rotor command, the wind and mjData's state before the step;
  // writes mjData (applied forces, then mj_step), the truth after the step
  // into `step` and history_.
  void StepPhysics(long step_index, StepState* step);
  // Reads the truth of `step` and the trajectory; writes the step's
  // reference and the tracking sums, and, when the flight ends here, the
  // summary's outcome and detail. Returns true when the flight ends.
  bool CheckFlight(StepState* step);
  // Reads the truth of `step` and the rotor speeds; writes the blade phases,
  // the IMU model's state and the step's IMU sample (when one is due).
  void SenseImu(StepState* step);
  // Reads the truth history, the sensor schedule, the faults and the
  // estimators' predictions (for faults that fall back on them); writes the
  // schedule, sensor_rng_ and the pending measurements.
  void SenseExternal(const StepState& step);
  // DelayImu, then (when a delayed sample came out) Propagate and
  // FuseArrived. Returns true when a delayed sample reached the estimators
  // (then the controller runs).
  bool Estimate(const StepState& step);
  // Reads the step's IMU sample; writes the IMU latency ring and seen_imu_.
  // Returns the sample the estimators take now (in the ring, valid until
  // the next call), or null.
  const ImuSample* DelayImu(const StepState& step);
  // Reads `sample` and the truth history; writes every estimator: the first
  // sample initialises it from the truth with errors drawn from the
  // initial covariance, every later one propagates it.
  void Propagate(const ImuSample& sample);
  // Reads the pending measurements that have arrived by t_s (s); writes the
  // estimators fusing each, in order of arrival, and removes them from the
  // queue.
  void FuseArrived(double t_s);
  // Reads the pilot's estimate (or the truth of `step`) and the reference;
  // writes the controller's state and the rotor command.
  void Control(const StepState& step);
  // Reads every estimator's state and the truth; writes the samples due of
  // each stream (and with the diagnostics their variance, NIS and the NEES
  // sums).
  void Record(const StepState& step);
  // Adds one NEES sample of `est` (truth - estimate at the estimator's
  // time, against its covariance) to its sums.
  void AccumulateNees(const ErrorStateEkf& ekf, RunningEstimator* est);

  // Reads seen_imu_ and the streams' last stamps; writes seen_imu_ held to
  // the last stamp, then each stream's IMU columns and imu_status.
  void FinishImuColumns();
  // Writes each slot's labels, velocity RMSE and NEES means.
  void FinishSlots();
  // Writes the summary's end time, step count, tracking error and MuJoCo
  // warnings after `steps` physics steps.
  void FinishSummary(long steps);

  // The model, read only.
  const ScenarioConfig& scenario_;
  const std::vector<FaultSpec>& faults_;
  const Airframe& airframe_;
  const mjModel* model_;
  const FlightOptions& options_;
  const double dt_s_;
  const double gravity_mps2_;
  const Eigen::Vector3d gravity_world_mps2_;
  const double hover_speed_rps_;

  // The physics: MuJoCo's data and the free body's id.
  std::unique_ptr<mjData, DataDeleter> data_;
  const int body_;

  // The shared parts of the loop, each with its own random stream.
  Trajectory trajectory_;
  RotorDynamics rotors_;
  DrydenWind wind_;
  ImuModel imu_;
  PositionController controller_;
  FaultInjector injector_;
  Rng sensor_rng_;
  TruthHistory history_;
  // When each sensor's next sample is due, s.
  std::vector<double> next_sample_s_;
  // Measurements on their way, in order of creation.
  std::vector<Measurement> pending_;
  // IMU latency as a ring of whole periods.
  const int imu_delay_;
  std::vector<ImuSample> imu_queue_;
  long imu_count_ = 0;
  // The IMU samples the estimators took, for the IMU columns.
  ImuSeries seen_imu_;
  std::array<double, 4> rotor_command_{};
  double blade_phase_[4] = {0.0, 0.7, 1.9, 2.6};

  // The estimators, and which one's prediction a degenerate sensor falls
  // back on (the first that fuses it; -1 for none).
  std::vector<RunningEstimator> estimators_;
  std::vector<int> guess_estimator_;
  const FlightEstimator* pilot_ = nullptr;

  // The summary and what it is made of.
  RunSummary& summary_;
  double tracking_sum_m2_ = 0.0;
  long tracking_count_ = 0;
  StageClock clock_{false};
};

}  // namespace lostplot::sim::internal
