#include "lostplot/sim/ekf.h"

#include <Eigen/Cholesky>
#include <Eigen/LU>
#include <cmath>

namespace lostplot::sim {
namespace {

// Regularised lower incomplete gamma P(a, x) by its series (x >= 0).
double LowerGammaP(double a, double x) {
  if (x <= 0.0) return 0.0;
  double term = 1.0 / a, sum = term;
  for (int n = 1; n < 5000; ++n) {
    term *= x / (a + n);
    sum += term;
    if (term < sum * 1e-16) break;
  }
  return std::exp(-x + a * std::log(x) - std::lgamma(a)) * sum;
}

}  // namespace

double ChiSquareQuantile(int dof, double probability) {
  // Bisection on the CDF P(dof/2, x/2).
  double low = 0.0, high = 10.0 * dof + 100.0;
  for (int i = 0; i < 200; ++i) {
    const double mid = 0.5 * (low + high);
    if (LowerGammaP(0.5 * dof, 0.5 * mid) < probability) {
      low = mid;
    } else {
      high = mid;
    }
  }
  return 0.5 * (low + high);
}

Eigen::Matrix3d Skew(const Eigen::Vector3d& v) {
  Eigen::Matrix3d m;
  m << 0.0, -v.z(), v.y(), v.z(), 0.0, -v.x(), -v.y(), v.x(), 0.0;
  return m;
}

Eigen::Matrix3d ExpSo3(const Eigen::Vector3d& phi_rad) {
  const double angle = phi_rad.norm();
  const Eigen::Matrix3d k = Skew(phi_rad);
  if (angle < 1e-8) return Eigen::Matrix3d::Identity() + k + 0.5 * k * k;
  // Rodrigues' formula.
  return Eigen::Matrix3d::Identity() + std::sin(angle) / angle * k +
         (1.0 - std::cos(angle)) / (angle * angle) * k * k;
}

Eigen::Vector3d LogSo3(const Eigen::Matrix3d& rotation) {
  const Eigen::AngleAxisd aa(rotation);
  return aa.angle() * aa.axis();
}

ErrorStateEkf::ErrorStateEkf(const EkfConfig& config, const ImuConfig& imu,
                             double gravity_mps2)
    : config_(config),
      gravity_mps2_(gravity_mps2),
      noise_(ImuNoise::Scaled(imu, config.imu_noise_scale)) {
  for (int dof = 1; dof <= 6; ++dof) {
    gate_[dof] = ChiSquareQuantile(dof, config.gate_probability);
  }
}

void ErrorStateEkf::Initialize(const EkfState& state) {
  state_ = state;
  covariance_.setZero();
  auto set = [&](int at, double sigma) {
    covariance_.block<3, 3>(at, at) =
        sigma * sigma * Eigen::Matrix3d::Identity();
  };
  set(kPosition, config_.initial_position_sigma_m);
  set(kVelocity, config_.initial_velocity_sigma_mps);
  set(kAttitude, config_.initial_attitude_sigma_rad);
  set(kAccelBias, config_.initial_accel_bias_sigma_mps2);
  set(kGyroBias, config_.initial_gyro_bias_sigma_rps);
}

void ErrorStateEkf::Propagate(const Eigen::Vector3d& accel_mps2,
                              const Eigen::Vector3d& gyro_rps, double dt_s) {
  // Nominal state (Sola eq. 260).
  const Eigen::Matrix3d rotation = state_.world_q_body.toRotationMatrix();
  const Eigen::Vector3d accel_body = accel_mps2 - state_.accel_bias_mps2;
  const Eigen::Vector3d rate_body = gyro_rps - state_.gyro_bias_rps;
  const Eigen::Vector3d gravity(0.0, 0.0, -gravity_mps2_);
  accel_world_ = rotation * accel_body + gravity;
  rate_body_ = rate_body;
  const Eigen::Matrix3d step_rotation = ExpSo3(rate_body * dt_s);
  state_.position_m +=
      state_.velocity_mps * dt_s + 0.5 * accel_world_ * dt_s * dt_s;
  state_.velocity_mps += accel_world_ * dt_s;
  state_.world_q_body =
      (state_.world_q_body * Eigen::Quaterniond(step_rotation)).normalized();

  // Error-state transition F (Sola eq. 269), applied by blocks: only the
  // blocks that differ from identity cost work.
  //   dp' = dp + dv dt
  //   dv' = dv - R [a]x dtheta dt - R dba dt
  //   dtheta' = Exp(w dt)^T dtheta - dbg dt
  Eigen::Matrix<double, 15, 15> f = Eigen::Matrix<double, 15, 15>::Identity();
  f.block<3, 3>(kPosition, kVelocity) = Eigen::Matrix3d::Identity() * dt_s;
  f.block<3, 3>(kVelocity, kAttitude) = -rotation * Skew(accel_body) * dt_s;
  f.block<3, 3>(kVelocity, kAccelBias) = -rotation * dt_s;
  f.block<3, 3>(kAttitude, kAttitude) = step_rotation.transpose();
  f.block<3, 3>(kAttitude, kGyroBias) = -Eigen::Matrix3d::Identity() * dt_s;
  covariance_ = (f * covariance_ * f.transpose()).eval();
  // Process noise (Sola eq. 262), Kalibr densities: white noise n^2 dt, bias
  // random walks w^2 dt.
  const double qv = noise_.accel_density * noise_.accel_density * dt_s;
  const double qt = noise_.gyro_density * noise_.gyro_density * dt_s;
  const double qa = noise_.accel_walk * noise_.accel_walk * dt_s;
  const double qg = noise_.gyro_walk * noise_.gyro_walk * dt_s;
  for (int i = 0; i < 3; ++i) {
    covariance_(kVelocity + i, kVelocity + i) += qv;
    covariance_(kAttitude + i, kAttitude + i) += qt;
    covariance_(kAccelBias + i, kAccelBias + i) += qa;
    covariance_(kGyroBias + i, kGyroBias + i) += qg;
  }
  covariance_ = 0.5 * (covariance_ + covariance_.transpose()).eval();
}

template <int Rows>
UpdateResult ErrorStateEkf::Update(
    int sensor, const Eigen::Matrix<double, Rows, 1>& r,
    const Eigen::Matrix<double, Rows, 15>& h,
    const Eigen::Matrix<double, Rows, Rows>& noise, double time_s) {
  UpdateResult result;
  const Eigen::Matrix<double, 15, Rows> ph = covariance_ * h.transpose();
  const Eigen::Matrix<double, Rows, Rows> s = h * ph + noise;
  const Eigen::LLT<Eigen::Matrix<double, Rows, Rows>> llt(s);
  result.dof = Rows;
  result.nis = r.dot(llt.solve(r));
  last_nis_ = result.nis;
  last_dof_ = Rows;
  // Chi-square gate, with a timeout so that a gated filter recovers.
  if (config_.chi2_gating && result.nis > gate_[Rows] &&
      time_s - last_accept_s_[sensor] < config_.gate_timeout_s) {
    ++rejected_;
    return result;
  }
  const Eigen::Matrix<double, 15, Rows> k =
      llt.solve(ph.transpose()).transpose();
  const Eigen::Matrix<double, 15, 1> dx = k * r;
  // Joseph form keeps P symmetric positive definite.
  Eigen::Matrix<double, 15, 15> ikh =
      Eigen::Matrix<double, 15, 15>::Identity() - k * h;
  covariance_ =
      (ikh * covariance_ * ikh.transpose() + k * noise * k.transpose()).eval();
  Inject(dx);
  last_accept_s_[sensor] = time_s;
  ++accepted_;
  result.accepted = true;
  return result;
}

void ErrorStateEkf::Inject(const Eigen::Matrix<double, 15, 1>& dx) {
  state_.position_m += dx.segment<3>(kPosition);
  state_.velocity_mps += dx.segment<3>(kVelocity);
  const Eigen::Vector3d dtheta = dx.segment<3>(kAttitude);
  state_.world_q_body =
      (state_.world_q_body * Eigen::Quaterniond(ExpSo3(dtheta))).normalized();
  state_.accel_bias_mps2 += dx.segment<3>(kAccelBias);
  state_.gyro_bias_rps += dx.segment<3>(kGyroBias);
  // Reset (Sola eq. 287): G = diag(I, I, I - [dtheta / 2]x, I, I).
  Eigen::Matrix<double, 15, 15> g = Eigen::Matrix<double, 15, 15>::Identity();
  g.block<3, 3>(kAttitude, kAttitude) -= Skew(0.5 * dtheta);
  covariance_ = (g * covariance_ * g.transpose()).eval();
  covariance_ = 0.5 * (covariance_ + covariance_.transpose()).eval();
}

UpdateResult ErrorStateEkf::UpdatePosition(int sensor,
                                           const Eigen::Vector3d& position_m,
                                           double sigma_m, double age_s,
                                           double time_s) {
  // z = p(t - age) ~ p - v age + a age^2 / 2.
  const Eigen::Vector3d predicted = state_.position_m -
                                    state_.velocity_mps * age_s +
                                    0.5 * accel_world_ * age_s * age_s;
  Eigen::Matrix<double, 3, 15> h = Eigen::Matrix<double, 3, 15>::Zero();
  h.block<3, 3>(0, kPosition).setIdentity();
  h.block<3, 3>(0, kVelocity) = -age_s * Eigen::Matrix3d::Identity();
  const double sigma = sigma_m * config_.measurement_noise_scale;
  const Eigen::Matrix3d noise = sigma * sigma * Eigen::Matrix3d::Identity();
  return Update<3>(sensor, position_m - predicted, h, noise, time_s);
}

UpdateResult ErrorStateEkf::UpdatePose(int sensor,
                                       const Eigen::Vector3d& position_m,
                                       const Eigen::Quaterniond& world_q_body,
                                       double sigma_m, double sigma_rad,
                                       double age_s, double time_s) {
  const Eigen::Matrix3d rotation = state_.world_q_body.toRotationMatrix();
  const Eigen::Matrix3d back = ExpSo3(-rate_body_ * age_s);
  const Eigen::Matrix3d predicted_rotation = rotation * back;
  Eigen::Matrix<double, 6, 1> r;
  r.head<3>() = position_m - (state_.position_m - state_.velocity_mps * age_s +
                              0.5 * accel_world_ * age_s * age_s);
  r.tail<3>() =
      LogSo3(predicted_rotation.transpose() * world_q_body.toRotationMatrix());
  Eigen::Matrix<double, 6, 15> h = Eigen::Matrix<double, 6, 15>::Zero();
  h.block<3, 3>(0, kPosition).setIdentity();
  h.block<3, 3>(0, kVelocity) = -age_s * Eigen::Matrix3d::Identity();
  // R_true(t - age) = R Exp(dtheta) back, so the residual moves by
  // back^T dtheta.
  h.block<3, 3>(3, kAttitude) = back.transpose();
  const double sp = sigma_m * config_.measurement_noise_scale;
  const double sa = sigma_rad * config_.measurement_noise_scale;
  Eigen::Matrix<double, 6, 6> noise = Eigen::Matrix<double, 6, 6>::Zero();
  noise.diagonal() << sp * sp, sp * sp, sp * sp, sa * sa, sa * sa, sa * sa;
  return Update<6>(sensor, r, h, noise, time_s);
}

UpdateResult ErrorStateEkf::UpdateBodyVelocity(
    int sensor, const Eigen::Vector3d& velocity_body_mps, double sigma_mps,
    double age_s, double time_s) {
  // z = R(t - age)^T v(t - age), R(t - age) = R Exp(-w age),
  // v(t - age) = v - a age.
  const Eigen::Matrix3d rotation = state_.world_q_body.toRotationMatrix();
  const Eigen::Matrix3d forward = ExpSo3(rate_body_ * age_s);
  const Eigen::Vector3d past_velocity =
      state_.velocity_mps - accel_world_ * age_s;
  const Eigen::Vector3d body = rotation.transpose() * past_velocity;
  const Eigen::Vector3d predicted = forward * body;
  Eigen::Matrix<double, 3, 15> h = Eigen::Matrix<double, 3, 15>::Zero();
  h.block<3, 3>(0, kVelocity) = forward * rotation.transpose();
  h.block<3, 3>(0, kAttitude) = forward * Skew(body);
  const double sigma = sigma_mps * config_.measurement_noise_scale;
  const Eigen::Matrix3d noise = sigma * sigma * Eigen::Matrix3d::Identity();
  return Update<3>(sensor, velocity_body_mps - predicted, h, noise, time_s);
}

Eigen::Vector3d ErrorStateEkf::VelocityBody() const {
  return state_.world_q_body.conjugate() * state_.velocity_mps;
}

Eigen::Matrix3d ErrorStateEkf::VelocityBodyCovariance() const {
  const Eigen::Matrix3d rt = state_.world_q_body.toRotationMatrix().transpose();
  Eigen::Matrix<double, 3, 6> j;
  j.leftCols<3>() = rt;
  j.rightCols<3>() = Skew(rt * state_.velocity_mps);
  // Velocity and attitude blocks are adjacent (3..8).
  return j * covariance_.block<6, 6>(kVelocity, kVelocity) * j.transpose();
}

}  // namespace lostplot::sim
