#include "lostplot/sim/faults.h"

#include <algorithm>
#include <cmath>

#include "lostplot/sim/ekf.h"

namespace lostplot::sim {

FaultInjector::FaultInjector(const std::vector<FaultSpec>& faults,
                             const ScenarioConfig& scenario, std::uint64_t seed)
    : faults_(faults) {
  for (const SensorConfig& s : scenario.sensors)
    sensor_dt_s_.push_back(1.0 / s.rate_hz);
  last_value_.assign(scenario.sensors.size(), Eigen::Vector3d::Zero());
  last_attitude_.assign(scenario.sensors.size(),
                        Eigen::Quaterniond::Identity());
  has_last_.assign(scenario.sensors.size(), false);
  for (std::size_t i = 0; i < faults.size(); ++i) {
    Runtime r;
    r.rng = Rng(DeriveSeed(seed, "fault" + std::to_string(i)));
    for (std::size_t s = 0; s < scenario.sensors.size(); ++s) {
      if (scenario.sensors[s].name ==
          ResolveSensorName(scenario, faults[i].sensor)) {
        r.sensor = static_cast<int>(s);
        r.position_kind = scenario.sensors[s].kind != SensorKind::kBodyVelocity;
      }
    }
    runtime_.push_back(r);
  }
}

std::string FaultInjector::ActiveNames(double t_s) const {
  std::string names;
  for (const FaultSpec& f : faults_) {
    if (!f.Active(t_s)) continue;
    if (!names.empty()) names += '+';
    names += f.name;
  }
  return names;
}

ImuFaultEffect FaultInjector::ImuEffect(double t_s) const {
  ImuFaultEffect e;
  for (std::size_t i = 0; i < faults_.size(); ++i) {
    const FaultSpec& f = faults_[i];
    if (runtime_[i].sensor != -1 || !f.Active(t_s)) continue;
    switch (f.type) {
      case FaultType::kNoiseInflation:
        e.noise_factor *= f.factor;
        break;
      case FaultType::kHeavyTailedNoise:
        e.heavy_tail_scale = f.scale;
        e.heavy_tail_dof = f.dof;
        break;
      case FaultType::kSpikes:
        e.spike_probability = f.probability;
        e.spike_magnitude = f.magnitude;
        break;
      case FaultType::kBiasStep:
        e.accel_offset_mps2 += f.vector;
        break;
      case FaultType::kDrift:
        e.accel_offset_mps2 += f.vector * (t_s - f.start_s);
        break;
      case FaultType::kScale:
        e.scale *= f.factor;
        break;
      case FaultType::kStuck:
        e.stuck = true;
        break;
      case FaultType::kImuVibration:
        e.vibration_accel_mps2 += f.accel_amplitude;
        e.vibration_gyro_rps += f.gyro_amplitude;
        break;
      case FaultType::kImuBiasStep:
        e.accel_offset_mps2 += f.vector;
        e.gyro_offset_rps += f.gyro;
        break;
      default:
        break;
    }
  }
  return e;
}

bool FaultInjector::Lost(int sensor, double t_s) {
  bool lost = false;
  for (std::size_t i = 0; i < faults_.size(); ++i) {
    const FaultSpec& f = faults_[i];
    Runtime& r = runtime_[i];
    if (r.sensor != sensor || !f.Active(t_s)) continue;
    if (f.type == FaultType::kDropout) lost = true;
    if (f.type == FaultType::kIntermittent) {
      // Gilbert-Elliott chain per measurement: mean loss burst burst_s, loss
      // fraction loss_fraction in steady state.
      const double dt = sensor_dt_s_[sensor];
      const double leave_loss = std::min(1.0, dt / f.burst_s);
      const double enter_loss =
          f.loss_fraction >= 1.0 ? 1.0
                                 : std::min(1.0, leave_loss * f.loss_fraction /
                                                     (1.0 - f.loss_fraction));
      const double u = r.rng.Uniform();
      r.lost_state = r.lost_state ? u >= leave_loss : u < enter_loss;
      lost = lost || r.lost_state;
    }
  }
  return lost;
}

double FaultInjector::ContentAge(int sensor, double t_s) const {
  double age = 0.0;
  for (std::size_t i = 0; i < faults_.size(); ++i) {
    const FaultSpec& f = faults_[i];
    if (runtime_[i].sensor == sensor && f.Active(t_s) &&
        f.type == FaultType::kTimeOffset) {
      age += f.offset_s;
    }
  }
  return age;
}

double FaultInjector::ExtraLatency(int sensor, double t_s) const {
  double extra = 0.0;
  for (std::size_t i = 0; i < faults_.size(); ++i) {
    const FaultSpec& f = faults_[i];
    if (runtime_[i].sensor == sensor && f.Active(t_s) &&
        f.type == FaultType::kDelay) {
      extra += f.extra_latency_s;
    }
  }
  return extra;
}

double FaultInjector::NoiseFactor(int sensor, double t_s) const {
  double factor = 1.0;
  for (std::size_t i = 0; i < faults_.size(); ++i) {
    const FaultSpec& f = faults_[i];
    if (runtime_[i].sensor == sensor && f.Active(t_s) &&
        f.type == FaultType::kNoiseInflation) {
      factor *= f.factor;
    }
  }
  return factor;
}

void FaultInjector::Apply(int sensor, double t_s, const Eigen::Vector3d& truth,
                          const Eigen::Quaterniond& world_q_body,
                          const Eigen::Vector3d& guess, Eigen::Vector3d* value,
                          Eigen::Quaterniond* attitude) {
  bool stuck = false;
  for (std::size_t i = 0; i < faults_.size(); ++i) {
    const FaultSpec& f = faults_[i];
    Runtime& r = runtime_[i];
    if (r.sensor != sensor) continue;
    const bool active = f.Active(t_s);
    // Faults that leave a lasting position offset.
    const bool lasting =
        r.position_kind && t_s >= f.end_s() &&
        (f.type == FaultType::kDrift || f.type == FaultType::kMovingReference);
    if (!active && !lasting) continue;
    const double elapsed = std::min(t_s, f.end_s()) - f.start_s;
    if (!r.started) {
      r.started = true;
      r.start_value = *value;
      r.start_t_s = t_s;
      r.walk_t_s = t_s;
    }
    switch (f.type) {
      case FaultType::kHeavyTailedNoise:
        for (int k = 0; k < 3; ++k)
          (*value)[k] += r.rng.StudentT(f.dof, f.scale);
        break;
      case FaultType::kUniformGarbage:
        if (r.rng.Uniform() < f.probability) {
          for (int k = 0; k < 3; ++k) {
            (*value)[k] = truth[k] + r.rng.Uniform(-f.half_range, f.half_range);
          }
        }
        break;
      case FaultType::kSpikes:
        if (r.rng.Uniform() < f.probability) {
          Eigen::Vector3d dir(r.rng.Normal(), r.rng.Normal(), r.rng.Normal());
          *value += f.magnitude * dir.normalized();
        }
        break;
      case FaultType::kBiasStep:
        *value += f.vector;
        break;
      case FaultType::kDrift:
        *value += f.vector * elapsed;
        break;
      case FaultType::kScale:
        if (r.position_kind) {
          *value = r.start_value + f.factor * (*value - r.start_value);
        } else {
          *value *= f.factor;
        }
        break;
      case FaultType::kStuck:
        stuck = true;
        break;
      case FaultType::kDegeneracy: {
        // The component along the axis carries no information: the sensor
        // returns the estimator's prediction there (a scan matcher that
        // stays at its initial guess), or that guess wandering (a wrong
        // solution along the axis).
        const Eigen::Vector3d& axis = f.vector;
        double along = axis.dot(guess);
        if (!f.frozen) {
          const double dt = std::max(0.0, t_s - r.walk_t_s);
          r.walk_t_s = t_s;
          r.walk.x() += r.rng.Normal(f.sigma * std::sqrt(dt));
          along += r.walk.x();
        }
        *value += axis * (along - axis.dot(*value));
        break;
      }
      case FaultType::kMovingReference:
        if (r.position_kind) {
          *value -= f.vector * elapsed;
        } else {
          // A velocity sensor sees motion relative to the moving frame.
          *value -= world_q_body.conjugate() * f.vector;
        }
        break;
      default:
        break;
    }
  }
  if (stuck && has_last_[sensor]) {
    *value = last_value_[sensor];
    *attitude = last_attitude_[sensor];
    return;
  }
  if (!stuck) {
    last_value_[sensor] = *value;
    last_attitude_[sensor] = *attitude;
    has_last_[sensor] = true;
  }
}

}  // namespace lostplot::sim
