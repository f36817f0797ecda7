// Sensor models: the IMU (Kalibr noise model, turn-on bias, saturation,
// blade-pass vibration sampled at the physics rate and decimated without an
// anti-alias filter) and the exteroceptive measurements (pose, body-frame
// velocity, position), taken from a history of the true state so that
// latency and time offsets are exact.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <vector>

#include "lostplot/sim/config.h"
#include "lostplot/sim/random.h"

namespace lostplot::sim {

// The true state at one physics step, world frame.
struct TruthSample {
  double t_s = 0.0;
  Eigen::Vector3d position_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d velocity_mps = Eigen::Vector3d::Zero();
  Eigen::Quaterniond world_q_body = Eigen::Quaterniond::Identity();
};

// A ring buffer of the last `capacity` physics steps' true states. Allocates
// only in the constructor.
class TruthHistory {
 public:
  TruthHistory(std::size_t capacity, double dt_s);
  void Push(const TruthSample& sample);
  // The sample nearest to t_s within the buffer (clamped to the oldest and
  // newest held).
  const TruthSample& At(double t_s) const;
  std::size_t size() const { return size_; }

 private:
  std::vector<TruthSample> ring_;
  std::size_t next_ = 0, size_ = 0;
  double dt_s_;
};

// One IMU output sample, body frame.
struct ImuSample {
  double t_s = 0.0;
  Eigen::Vector3d accel_mps2 = Eigen::Vector3d::Zero();
  Eigen::Vector3d gyro_rps = Eigen::Vector3d::Zero();
};

// IMU faults' effect at one instant (identity when no fault is active).
struct ImuFaultEffect {
  double noise_factor = 1.0;
  Eigen::Vector3d accel_offset_mps2 = Eigen::Vector3d::Zero();
  Eigen::Vector3d gyro_offset_rps = Eigen::Vector3d::Zero();
  double scale = 1.0;
  bool stuck = false;
  double vibration_accel_mps2 = 0.0;
  double vibration_gyro_rps = 0.0;
  double heavy_tail_scale = 0.0;  // Student-t added to the accelerometer.
  double heavy_tail_dof = 2.0;
  double spike_probability = 0.0;  // Outliers on the accelerometer.
  double spike_magnitude = 0.0;
};

// The IMU. Step() is called every physics step; every `decimation` steps it
// returns an output sample: the instantaneous internal sample (vibration
// included, so the blade-pass tone aliases), plus white noise at the output
// rate (sigma = density / sqrt(dt_out)) and the bias, saturated.
class ImuModel {
 public:
  ImuModel(const ImuConfig& config, double physics_dt_s, std::uint64_t seed);

  // `specific_force_body` (m/s^2) and `rate_body` (rad/s) are the truth;
  // `blade_phase_rad` the four rotors' blade-pass phases and
  // `rotor_speed_ratio` their speeds over the hover speed: each rotor's
  // vibration (an imbalance force) scales with the square of its speed, so
  // it is zero with the motors off. Returns true and fills `out` when an
  // output sample is due.
  bool Step(double t_s, const Eigen::Vector3d& specific_force_body,
            const Eigen::Vector3d& rate_body, const double blade_phase_rad[4],
            const double rotor_speed_ratio[4], const ImuFaultEffect& effect,
            ImuSample* out);

  // The true biases now (turn-on plus random walk, without fault offsets).
  const Eigen::Vector3d& accel_bias_mps2() const { return accel_bias_; }
  const Eigen::Vector3d& gyro_bias_rps() const { return gyro_bias_; }
  int decimation() const { return decimation_; }
  double output_dt_s() const { return output_dt_s_; }

 private:
  ImuConfig config_;
  int decimation_;
  double output_dt_s_;
  long step_ = 0;
  Rng rng_;
  Eigen::Vector3d accel_bias_, gyro_bias_;
  ImuSample last_;
  bool has_last_ = false;
};

// An exteroceptive measurement on its way to the EKF.
struct Measurement {
  int sensor = 0;
  // When it reaches the EKF, and how old the EKF takes it to be then (the
  // sensor's nominal latency), s.
  double arrival_s = 0.0;
  double assumed_age_s = 0.0;
  Eigen::Vector3d value = Eigen::Vector3d::Zero();  // position or velocity
  Eigen::Quaterniond world_q_body = Eigen::Quaterniond::Identity();
};

}  // namespace lostplot::sim
