// Fault injection: what each FaultSpec does to its sensor's measurements
// (issue 4, item 5). Faults act where real ones do: on the sensor, never on
// the estimator, so the EKF and the controller flying on it react as they
// would on a robot.
//
// Rules (documented in README too):
// - A fault acts on [start_s, start_s + duration_s).
// - On pose and position sensors the parameters are in metres (world frame);
//   on velocity sensors in m/s (body frame); on the IMU in m/s^2 (and rad/s
//   for gyro parameters). Noise inflation and stuck also act on a pose's
//   attitude; the other faults act on its position only.
// - drift and moving_reference keep the position offset they built up after
//   they end (a map error does not heal); every other fault stops at its end.
// - Several faults on one sensor apply in file order.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <string>
#include <vector>

#include "lostplot/sim/config.h"
#include "lostplot/sim/random.h"
#include "lostplot/sim/sensors.h"

namespace lostplot::sim {

class FaultInjector {
 public:
  // `faults` must fit `scenario` (CheckFaultsFit). Each fault gets its own
  // random generator derived from `seed`.
  FaultInjector(const std::vector<FaultSpec>& faults,
                const ScenarioConfig& scenario, std::uint64_t seed);

  // Names of the faults active at t_s joined with '+', "" if none.
  std::string ActiveNames(double t_s) const;

  // The IMU faults' effect at t_s.
  ImuFaultEffect ImuEffect(double t_s) const;

  // Whether sensor `sensor`'s measurement taken at t_s is lost (dropout,
  // intermittent). Advances the intermittent chains; call once per sample.
  bool Lost(int sensor, double t_s);
  // How much older than its stamp the content of a measurement taken at t_s
  // is (time_offset), s.
  double ContentAge(int sensor, double t_s) const;
  // Extra transport latency beyond the nominal (delay), s.
  double ExtraLatency(int sensor, double t_s) const;
  // Factor on the sensor's white noise (noise_inflation).
  double NoiseFactor(int sensor, double t_s) const;

  // Applies the value faults to a measurement taken at t_s: `truth` is the
  // true value (position or body velocity), `world_q_body` the true
  // attitude, `guess` the estimator's own prediction of the value (a scan
  // matcher's initial guess: what a degenerate sensor falls back on along
  // its degenerate axis), `value` and `attitude` the noisy measurement to
  // change.
  void Apply(int sensor, double t_s, const Eigen::Vector3d& truth,
             const Eigen::Quaterniond& world_q_body,
             const Eigen::Vector3d& guess, Eigen::Vector3d* value,
             Eigen::Quaterniond* attitude);

  const std::vector<FaultSpec>& faults() const { return faults_; }

 private:
  struct Runtime {
    int sensor = -1;  // -1 for the IMU
    bool position_kind = true;
    Rng rng;
    bool started = false;
    Eigen::Vector3d start_value = Eigen::Vector3d::Zero();
    double start_t_s = 0.0;
    Eigen::Vector3d walk = Eigen::Vector3d::Zero();
    double walk_t_s = 0.0;
    bool lost_state = false;
  };

  std::vector<FaultSpec> faults_;
  std::vector<Runtime> runtime_;
  std::vector<double> sensor_dt_s_;
  // Last value and attitude each sensor delivered before a stuck fault.
  std::vector<Eigen::Vector3d> last_value_;
  std::vector<Eigen::Quaterniond> last_attitude_;
  std::vector<bool> has_last_;
};

}  // namespace lostplot::sim
