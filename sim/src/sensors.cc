#include "lostplot/sim/sensors.h"

#include <algorithm>
#include <cmath>

namespace lostplot::sim {

TruthHistory::TruthHistory(std::size_t capacity, double dt_s)
    : ring_(capacity), dt_s_(dt_s) {}

void TruthHistory::Push(const TruthSample& sample) {
  ring_[next_] = sample;
  next_ = (next_ + 1) % ring_.size();
  if (size_ < ring_.size()) ++size_;
}

const TruthSample& TruthHistory::At(double t_s) const {
  // The newest sample is at next_ - 1; step back by whole physics steps.
  const std::size_t newest = (next_ + ring_.size() - 1) % ring_.size();
  const double back = (ring_[newest].t_s - t_s) / dt_s_;
  long steps = std::lround(back);
  steps = std::clamp(steps, 0L, static_cast<long>(size_) - 1);
  return ring_[(newest + ring_.size() - static_cast<std::size_t>(steps)) %
               ring_.size()];
}

ImuModel::ImuModel(const ImuConfig& config, double physics_dt_s,
                   std::uint64_t seed)
    : config_(config),
      decimation_(
          static_cast<int>(std::lround(1.0 / (config.rate_hz * physics_dt_s)))),
      output_dt_s_(decimation_ * physics_dt_s),
      rng_(seed) {
  // Turn-on biases.
  for (int i = 0; i < 3; ++i) {
    accel_bias_[i] = rng_.Normal(config.accelerometer_turn_on_bias_sigma);
    gyro_bias_[i] = rng_.Normal(config.gyroscope_turn_on_bias_sigma);
  }
}

bool ImuModel::Step(double t_s, const Eigen::Vector3d& specific_force_body,
                    const Eigen::Vector3d& rate_body,
                    const double blade_phase_rad[4],
                    const double rotor_speed_ratio[4],
                    const ImuFaultEffect& effect, ImuSample* out) {
  const bool due = step_ % decimation_ == 0;
  ++step_;
  if (!due) return false;
  // The internal sample at this instant: blade-pass vibration from the four
  // rotors (each on its own axis mix), not filtered before decimation.
  const double vib_a =
      config_.vibration_accel_amplitude + effect.vibration_accel_mps2;
  const double vib_g =
      config_.vibration_gyro_amplitude + effect.vibration_gyro_rps;
  Eigen::Vector3d vibration_a = Eigen::Vector3d::Zero();
  Eigen::Vector3d vibration_g = Eigen::Vector3d::Zero();
  if (vib_a > 0.0 || vib_g > 0.0) {
    for (int k = 0; k < 4; ++k) {
      const double s = std::sin(blade_phase_rad[k]);
      const double c = std::cos(blade_phase_rad[k]);
      // Mostly vertical (z) for the accelerometer, in-plane for the gyro.
      const Eigen::Vector3d dir_a(0.35 * c, 0.35 * s, 1.0);
      const Eigen::Vector3d dir_g(s, c, 0.3 * s);
      const double strength = rotor_speed_ratio[k] * rotor_speed_ratio[k];
      vibration_a += 0.25 * vib_a * strength * s * dir_a;
      vibration_g += 0.25 * vib_g * strength * c * dir_g;
    }
  }
  // Bias random walk and white noise at the output rate (Kalibr: discrete
  // sigma = density / sqrt(dt), walk sigma = density * sqrt(dt)).
  const double dt = output_dt_s_;
  const double na =
      config_.accelerometer_noise_density / std::sqrt(dt) * effect.noise_factor;
  const double ng =
      config_.gyroscope_noise_density / std::sqrt(dt) * effect.noise_factor;
  const double wa = config_.accelerometer_random_walk * std::sqrt(dt);
  const double wg = config_.gyroscope_random_walk * std::sqrt(dt);
  Eigen::Vector3d accel, gyro;
  for (int i = 0; i < 3; ++i) {
    accel_bias_[i] += rng_.Normal(wa);
    gyro_bias_[i] += rng_.Normal(wg);
    accel[i] = effect.scale * specific_force_body[i] + vibration_a[i] +
               accel_bias_[i] + effect.accel_offset_mps2[i] + rng_.Normal(na);
    gyro[i] = effect.scale * rate_body[i] + vibration_g[i] + gyro_bias_[i] +
              effect.gyro_offset_rps[i] + rng_.Normal(ng);
    if (effect.heavy_tail_scale > 0.0) {
      accel[i] += rng_.StudentT(effect.heavy_tail_dof, effect.heavy_tail_scale);
    }
  }
  if (effect.spike_probability > 0.0 &&
      rng_.Uniform() < effect.spike_probability) {
    Eigen::Vector3d dir(rng_.Normal(), rng_.Normal(), rng_.Normal());
    accel += effect.spike_magnitude * dir.normalized();
  }
  // Saturation.
  for (int i = 0; i < 3; ++i) {
    accel[i] = std::clamp(accel[i], -config_.accelerometer_saturation,
                          config_.accelerometer_saturation);
    gyro[i] = std::clamp(gyro[i], -config_.gyroscope_saturation,
                         config_.gyroscope_saturation);
  }
  if (effect.stuck && has_last_) {
    out->t_s = t_s;
    out->accel_mps2 = last_.accel_mps2;
    out->gyro_rps = last_.gyro_rps;
    return true;
  }
  out->t_s = t_s;
  out->accel_mps2 = accel;
  out->gyro_rps = gyro;
  last_ = *out;
  has_last_ = true;
  return true;
}

}  // namespace lostplot::sim
