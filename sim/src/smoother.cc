#include "lostplot/sim/smoother.h"

#include <ceres/ceres.h>
#include <ceres/manifold.h>
#include <ceres/product_manifold.h>
#include <time.h>

#include <Eigen/Cholesky>
#include <chrono>
#include <cmath>
#include <string>

namespace lostplot::sim {
namespace {

using Matrix15d = Eigen::Matrix<double, 15, 15>;
using Matrix9d = Eigen::Matrix<double, 9, 9>;
using PoseManifold = ceres::ProductManifold<ceres::EuclideanManifold<3>,
                                            ceres::EigenQuaternionManifold>;

// Twice the vector part of q (sign chosen for w >= 0): the rotation vector
// of q to first order.
template <typename T>
Eigen::Matrix<T, 3, 1> SmallAngle(const Eigen::Quaternion<T>& q) {
  const T sign = q.w() < T(0) ? T(-2) : T(2);
  return sign * q.vec();
}

// The unit quaternion of a small rotation vector, to first order.
template <typename T>
Eigen::Quaternion<T> FromSmallAngle(const Eigen::Matrix<T, 3, 1>& phi) {
  Eigen::Quaternion<T> q(T(1), T(0.5) * phi.x(), T(0.5) * phi.y(),
                         T(0.5) * phi.z());
  q.normalize();
  return q;
}

// Square root of the information of a covariance: L^T with L L^T = P^-1.
template <int N>
Eigen::Matrix<double, N, N> SqrtInformation(
    const Eigen::Matrix<double, N, N>& covariance) {
  const Eigen::Matrix<double, N, N> information = covariance.inverse().eval();
  const Eigen::Matrix<double, N, N> symmetric =
      0.5 * (information + information.transpose());
  return Eigen::LLT<Eigen::Matrix<double, N, N>>(symmetric)
      .matrixL()
      .transpose();
}

// The calling thread's CPU time, s.
double ThreadCpuSeconds() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) +
         1e-9 * static_cast<double>(ts.tv_nsec);
}

}  // namespace

// Forster et al. 2017, eq. 35 (preintegrated measurements), eq. 63 (their
// covariance, error order [dtheta, dv, dp]) and appendix B (bias
// Jacobians), all at the bias linearisation point of keyframe i.
struct SlidingWindowSmoother::Preintegration {
  double dt_s = 0.0;
  Eigen::Quaterniond delta_q = Eigen::Quaterniond::Identity();
  Eigen::Vector3d delta_v = Eigen::Vector3d::Zero();
  Eigen::Vector3d delta_p = Eigen::Vector3d::Zero();
  Eigen::Matrix3d j_r_bg = Eigen::Matrix3d::Zero();
  Eigen::Matrix3d j_v_ba = Eigen::Matrix3d::Zero();
  Eigen::Matrix3d j_v_bg = Eigen::Matrix3d::Zero();
  Eigen::Matrix3d j_p_ba = Eigen::Matrix3d::Zero();
  Eigen::Matrix3d j_p_bg = Eigen::Matrix3d::Zero();
  Matrix9d covariance = Matrix9d::Zero();
  Eigen::Vector3d accel_bias_mps2 = Eigen::Vector3d::Zero();
  Eigen::Vector3d gyro_bias_rps = Eigen::Vector3d::Zero();
  Matrix15d sqrt_information = Matrix15d::Identity();

  // One IMU sample over dt_s with white noise densities na (m/s^2/sqrt(Hz))
  // and ng (rad/s/sqrt(Hz)).
  void Integrate(const Eigen::Vector3d& accel_mps2,
                 const Eigen::Vector3d& gyro_rps, double dt, double na,
                 double ng) {
    const Eigen::Matrix3d delta_r = delta_q.toRotationMatrix();
    const Eigen::Vector3d a = accel_mps2 - accel_bias_mps2;
    const Eigen::Vector3d w = gyro_rps - gyro_bias_rps;
    const Eigen::Matrix3d step_r = ExpSo3(w * dt);
    const Eigen::Matrix3d a_skew = Skew(a);
    // Noise propagation (eq. 63) with J_r ~ I over one period.
    Matrix9d a_mat = Matrix9d::Identity();
    a_mat.block<3, 3>(0, 0) = step_r.transpose();
    a_mat.block<3, 3>(3, 0) = -delta_r * a_skew * dt;
    a_mat.block<3, 3>(6, 0) = -0.5 * delta_r * a_skew * dt * dt;
    a_mat.block<3, 3>(6, 3) = Eigen::Matrix3d::Identity() * dt;
    covariance = (a_mat * covariance * a_mat.transpose()).eval();
    // Discrete noise sigma^2 / dt through B: gyro on dtheta (B = I dt),
    // accelerometer on dv (R dt) and dp (R dt^2 / 2).
    const double qg = ng * ng * dt;
    const double qa = na * na / dt;
    covariance.block<3, 3>(0, 0) += qg * Eigen::Matrix3d::Identity();
    Eigen::Matrix<double, 6, 3> b_a;
    b_a.topRows<3>() = delta_r * dt;
    b_a.bottomRows<3>() = 0.5 * delta_r * dt * dt;
    covariance.block<6, 6>(3, 3) += qa * b_a * b_a.transpose();
    // Bias Jacobians (appendix B), before the deltas move on.
    j_p_ba += j_v_ba * dt - 0.5 * delta_r * dt * dt;
    j_p_bg += j_v_bg * dt - 0.5 * delta_r * a_skew * j_r_bg * dt * dt;
    j_v_ba += -delta_r * dt;
    j_v_bg += -delta_r * a_skew * j_r_bg * dt;
    j_r_bg =
        (step_r.transpose() * j_r_bg - Eigen::Matrix3d::Identity() * dt).eval();
    // The preintegrated measurements (eq. 35).
    delta_p += delta_v * dt + 0.5 * delta_r * a * dt * dt;
    delta_v += delta_r * a * dt;
    delta_q = (delta_q * Eigen::Quaterniond(step_r)).normalized();
    dt_s += dt;
  }
};

namespace smoother_detail {

// The IMU factor between keyframes i and j: residuals of eq. 45 (order
// [r_theta, r_v, r_p]) with the first-order bias correction of eq. 44, plus
// the bias random walk b_j - b_i; whitened by the square-root information.
struct ImuFactor {
  ImuFactor(const Eigen::Quaterniond& delta_q, const Eigen::Vector3d& delta_v,
            const Eigen::Vector3d& delta_p, const Eigen::Matrix3d& jrg,
            const Eigen::Matrix3d& jva, const Eigen::Matrix3d& jvg,
            const Eigen::Matrix3d& jpa, const Eigen::Matrix3d& jpg,
            const Eigen::Vector3d& ba, const Eigen::Vector3d& bg, double dt_s,
            double gravity_mps2, const Matrix15d& sqrt_info)
      : delta_q_(delta_q),
        delta_v_(delta_v),
        delta_p_(delta_p),
        j_r_bg_(jrg),
        j_v_ba_(jva),
        j_v_bg_(jvg),
        j_p_ba_(jpa),
        j_p_bg_(jpg),
        ba_bar_(ba),
        bg_bar_(bg),
        dt_s_(dt_s),
        gravity_(0.0, 0.0, -gravity_mps2),
        sqrt_info_(sqrt_info) {}

  template <typename T>
  bool operator()(const T* pose_i, const T* sb_i, const T* pose_j,
                  const T* sb_j, T* residual) const {
    using Vec3 = Eigen::Matrix<T, 3, 1>;
    const Eigen::Map<const Vec3> p_i(pose_i), p_j(pose_j);
    const Eigen::Map<const Eigen::Quaternion<T>> q_i(pose_i + 3),
        q_j(pose_j + 3);
    const Eigen::Map<const Vec3> v_i(sb_i), ba_i(sb_i + 3), bg_i(sb_i + 6);
    const Eigen::Map<const Vec3> v_j(sb_j), ba_j(sb_j + 3), bg_j(sb_j + 6);
    const Vec3 dba = ba_i - ba_bar_.cast<T>();
    const Vec3 dbg = bg_i - bg_bar_.cast<T>();
    const T dt(dt_s_);
    const Vec3 g = gravity_.cast<T>();
    // Bias-corrected preintegrated measurements (eq. 44).
    const Eigen::Quaternion<T> corrected_q =
        delta_q_.cast<T>() * FromSmallAngle<T>(j_r_bg_.cast<T>() * dbg);
    const Vec3 corrected_v =
        delta_v_.cast<T>() + j_v_ba_.cast<T>() * dba + j_v_bg_.cast<T>() * dbg;
    const Vec3 corrected_p =
        delta_p_.cast<T>() + j_p_ba_.cast<T>() * dba + j_p_bg_.cast<T>() * dbg;
    // Residuals (eq. 45).
    const Eigen::Quaternion<T> q_i_inv = q_i.conjugate();
    Eigen::Matrix<T, 15, 1> r;
    r.template segment<3>(0) =
        SmallAngle<T>(corrected_q.conjugate() * (q_i_inv * q_j));
    r.template segment<3>(3) = q_i_inv * (v_j - v_i - g * dt) - corrected_v;
    r.template segment<3>(6) =
        q_i_inv * (p_j - p_i - v_i * dt - T(0.5) * g * dt * dt) - corrected_p;
    r.template segment<3>(9) = ba_j - ba_i;
    r.template segment<3>(12) = bg_j - bg_i;
    Eigen::Map<Eigen::Matrix<T, 15, 1>> out(residual);
    out = sqrt_info_.cast<T>() * r;
    return true;
  }

  Eigen::Quaterniond delta_q_;
  Eigen::Vector3d delta_v_, delta_p_;
  Eigen::Matrix3d j_r_bg_, j_v_ba_, j_v_bg_, j_p_ba_, j_p_bg_;
  Eigen::Vector3d ba_bar_, bg_bar_;
  double dt_s_;
  Eigen::Vector3d gravity_;
  Matrix15d sqrt_info_;
};

// A world pose measurement: position and attitude, whitened.
struct PoseFactor {
  template <typename T>
  bool operator()(const T* pose, T* residual) const {
    using Vec3 = Eigen::Matrix<T, 3, 1>;
    const Eigen::Map<const Vec3> p(pose);
    const Eigen::Map<const Eigen::Quaternion<T>> q(pose + 3);
    Eigen::Map<Eigen::Matrix<T, 6, 1>> r(residual);
    r.template head<3>() = (p - position_m.cast<T>()) / T(sigma_m);
    r.template tail<3>() =
        SmallAngle<T>(world_q_body.cast<T>().conjugate() * q) / T(sigma_rad);
    return true;
  }
  Eigen::Vector3d position_m;
  Eigen::Quaterniond world_q_body;
  double sigma_m, sigma_rad;
};

// A world position measurement, whitened.
struct PositionFactor {
  template <typename T>
  bool operator()(const T* pose, T* residual) const {
    const Eigen::Map<const Eigen::Matrix<T, 3, 1>> p(pose);
    Eigen::Map<Eigen::Matrix<T, 3, 1>> r(residual);
    r = (p - position_m.cast<T>()) / T(sigma_m);
    return true;
  }
  Eigen::Vector3d position_m;
  double sigma_m;
};

// A body-frame (Doppler) velocity measurement R^T v, whitened.
struct BodyVelocityFactor {
  template <typename T>
  bool operator()(const T* pose, const T* sb, T* residual) const {
    const Eigen::Map<const Eigen::Quaternion<T>> q(pose + 3);
    const Eigen::Map<const Eigen::Matrix<T, 3, 1>> v(sb);
    Eigen::Map<Eigen::Matrix<T, 3, 1>> r(residual);
    r = (q.conjugate() * v - velocity_body_mps.cast<T>()) / T(sigma_mps);
    return true;
  }
  Eigen::Vector3d velocity_body_mps;
  double sigma_mps;
};

// A Gaussian prior on a whole keyframe state, whitened by fixed sigmas.
struct PriorFactor {
  template <typename T>
  bool operator()(const T* pose, const T* sb, T* residual) const {
    using Vec3 = Eigen::Matrix<T, 3, 1>;
    const Eigen::Map<const Vec3> p(pose);
    const Eigen::Map<const Eigen::Quaternion<T>> q(pose + 3);
    Eigen::Map<Eigen::Matrix<T, 15, 1>> r(residual);
    r.template segment<3>(0) = (p - position_m.cast<T>()) / T(sigma[0]);
    r.template segment<3>(3) =
        SmallAngle<T>(world_q_body.cast<T>().conjugate() * q) / T(sigma[1]);
    for (int k = 0; k < 3; ++k) {
      r[6 + k] = (sb[k] - T(speed_bias[k])) / T(sigma[2]);
      r[9 + k] = (sb[3 + k] - T(speed_bias[3 + k])) / T(sigma[3]);
      r[12 + k] = (sb[6 + k] - T(speed_bias[6 + k])) / T(sigma[4]);
    }
    return true;
  }
  Eigen::Vector3d position_m;
  Eigen::Quaterniond world_q_body;
  double speed_bias[9];
  double sigma[5];  // position, attitude, velocity, accel bias, gyro bias
};

}  // namespace smoother_detail

using smoother_detail::BodyVelocityFactor;
using smoother_detail::ImuFactor;
using smoother_detail::PoseFactor;
using smoother_detail::PositionFactor;
using smoother_detail::PriorFactor;

struct SlidingWindowSmoother::MeasurementFactor {
  SensorKind kind = SensorKind::kPose;
  Eigen::Vector3d value = Eigen::Vector3d::Zero();
  Eigen::Quaterniond world_q_body = Eigen::Quaterniond::Identity();
  double sigma = 1.0, sigma_rad = 1.0;
};

struct SlidingWindowSmoother::Keyframe {
  double t_s = 0.0;
  // Position (3) then the quaternion in Eigen's storage order (x, y, z, w).
  double pose[7] = {0, 0, 0, 0, 0, 0, 1};
  // Velocity (world), accelerometer bias, gyroscope bias.
  double speed_bias[9] = {0, 0, 0, 0, 0, 0, 0, 0, 0};
  // From the previous keyframe to this one (null for the oldest).
  std::unique_ptr<Preintegration> preintegration;
  std::vector<MeasurementFactor> measurements;
  bool has_prior = false;
  PriorFactor prior;

  EkfState State() const {
    EkfState s;
    s.position_m = Eigen::Vector3d(pose[0], pose[1], pose[2]);
    s.world_q_body = Eigen::Quaterniond(pose[6], pose[3], pose[4], pose[5]);
    s.velocity_mps =
        Eigen::Vector3d(speed_bias[0], speed_bias[1], speed_bias[2]);
    s.accel_bias_mps2 =
        Eigen::Vector3d(speed_bias[3], speed_bias[4], speed_bias[5]);
    s.gyro_bias_rps =
        Eigen::Vector3d(speed_bias[6], speed_bias[7], speed_bias[8]);
    return s;
  }
  void SetState(const EkfState& s) {
    for (int k = 0; k < 3; ++k) {
      pose[k] = s.position_m[k];
      speed_bias[k] = s.velocity_mps[k];
      speed_bias[3 + k] = s.accel_bias_mps2[k];
      speed_bias[6 + k] = s.gyro_bias_rps[k];
    }
    const Eigen::Quaterniond q = s.world_q_body.normalized();
    pose[3] = q.x();
    pose[4] = q.y();
    pose[5] = q.z();
    pose[6] = q.w();
  }
};

Status SmootherConfig::Validate() const {
  auto bad = [](const std::string& field) {
    return Status::Config("smoother: " + field + " out of range");
  };
  if (window_keyframes < 2 || window_keyframes > 100)
    return bad("window_keyframes");
  if (!(keyframe_min_interval_s >= 0.0 && keyframe_min_interval_s <= 10.0))
    return bad("keyframe_min_interval_s");
  if (max_iterations < 1 || max_iterations > 100) return bad("max_iterations");
  for (double sigma : {prior_position_sigma_m, prior_velocity_sigma_mps,
                       prior_attitude_sigma_rad, prior_accel_bias_sigma_mps2,
                       prior_gyro_bias_sigma_rps}) {
    if (!(sigma > 0.0 && sigma <= 10.0)) return bad("prior sigma");
  }
  if (!(imu_noise_scale >= 0.1 && imu_noise_scale <= 100.0))
    return bad("imu_noise_scale");
  if (!(measurement_noise_scale >= 0.1 && measurement_noise_scale <= 100.0))
    return bad("measurement_noise_scale");
  return Status::Ok();
}

SlidingWindowSmoother::SlidingWindowSmoother(const SmootherConfig& config,
                                             const ImuConfig& imu,
                                             double gravity_mps2)
    : config_(config),
      gravity_mps2_(gravity_mps2),
      noise_(ImuNoise::Scaled(imu, config.imu_noise_scale)) {
  imu_since_keyframe_.reserve(1024);
}

SlidingWindowSmoother::~SlidingWindowSmoother() = default;

void SlidingWindowSmoother::Initialize(double t_s, const EkfState& state) {
  keyframes_.clear();
  imu_since_keyframe_.clear();
  auto keyframe = std::make_unique<Keyframe>();
  keyframe->t_s = t_s;
  keyframe->SetState(state);
  keyframe->has_prior = true;
  PriorFactor& prior = keyframe->prior;
  prior.position_m = state.position_m;
  prior.world_q_body = state.world_q_body.normalized();
  for (int k = 0; k < 9; ++k) prior.speed_bias[k] = keyframe->speed_bias[k];
  prior.sigma[0] = config_.prior_position_sigma_m;
  prior.sigma[1] = config_.prior_attitude_sigma_rad;
  prior.sigma[2] = config_.prior_velocity_sigma_mps;
  prior.sigma[3] = config_.prior_accel_bias_sigma_mps2;
  prior.sigma[4] = config_.prior_gyro_bias_sigma_rps;
  keyframes_.push_back(std::move(keyframe));
  last_imu_t_s_ = t_s;
  propagated_ = state;
  propagated_t_s_ = t_s;
  initialized_ = true;
  stats_.keyframes = 1;
}

void SlidingWindowSmoother::PropagateOne(const ImuRecord& sample, double dt_s) {
  // The same strapdown step as the EKF's nominal state (Sola eq. 260).
  const Eigen::Matrix3d rotation = propagated_.world_q_body.toRotationMatrix();
  const Eigen::Vector3d accel_body =
      sample.accel_mps2 - propagated_.accel_bias_mps2;
  rate_body_ = sample.gyro_rps - propagated_.gyro_bias_rps;
  accel_world_ = rotation * accel_body + Eigen::Vector3d(0, 0, -gravity_mps2_);
  propagated_.position_m +=
      propagated_.velocity_mps * dt_s + 0.5 * accel_world_ * dt_s * dt_s;
  propagated_.velocity_mps += accel_world_ * dt_s;
  propagated_.world_q_body =
      (propagated_.world_q_body * Eigen::Quaterniond(ExpSo3(rate_body_ * dt_s)))
          .normalized();
  propagated_t_s_ = sample.t_s;
}

void SlidingWindowSmoother::AddImu(const Eigen::Vector3d& accel_mps2,
                                   const Eigen::Vector3d& gyro_rps,
                                   double t_s) {
  if (!initialized_ || t_s <= last_imu_t_s_) return;
  const ImuRecord record{t_s, accel_mps2, gyro_rps};
  const double dt = t_s - last_imu_t_s_;
  imu_since_keyframe_.push_back(record);
  last_imu_t_s_ = t_s;
  PropagateOne(record, dt);
}

void SlidingWindowSmoother::Repropagate() {
  // From the latest optimised keyframe through the IMU samples after it.
  const Keyframe& latest = *keyframes_.back();
  propagated_ = latest.State();
  propagated_t_s_ = latest.t_s;
  double previous = latest.t_s;
  for (const ImuRecord& sample : imu_since_keyframe_) {
    PropagateOne(sample, sample.t_s - previous);
    previous = sample.t_s;
  }
}

void SlidingWindowSmoother::AddPose(double stamp_s,
                                    const Eigen::Vector3d& position_m,
                                    const Eigen::Quaterniond& world_q_body,
                                    double sigma_m, double sigma_rad) {
  MeasurementFactor f;
  f.kind = SensorKind::kPose;
  f.value = position_m;
  f.world_q_body = world_q_body.normalized();
  f.sigma = sigma_m * config_.measurement_noise_scale;
  f.sigma_rad = sigma_rad * config_.measurement_noise_scale;
  AddKeyframe(stamp_s, f);
}

void SlidingWindowSmoother::AddPosition(double stamp_s,
                                        const Eigen::Vector3d& position_m,
                                        double sigma_m) {
  MeasurementFactor f;
  f.kind = SensorKind::kPosition;
  f.value = position_m;
  f.sigma = sigma_m * config_.measurement_noise_scale;
  AddKeyframe(stamp_s, f);
}

void SlidingWindowSmoother::AddBodyVelocity(
    double stamp_s, const Eigen::Vector3d& velocity_body_mps,
    double sigma_mps) {
  MeasurementFactor f;
  f.kind = SensorKind::kBodyVelocity;
  f.value = velocity_body_mps;
  f.sigma = sigma_mps * config_.measurement_noise_scale;
  AddKeyframe(stamp_s, f);
}

void SlidingWindowSmoother::AddKeyframe(double stamp_s,
                                        const MeasurementFactor& factor) {
  if (!initialized_) return;
  Keyframe& latest = *keyframes_.back();
  // The IMU samples up to the stamp go into the new keyframe's
  // preintegration; the later ones stay for the next.
  std::size_t split = 0;
  while (split < imu_since_keyframe_.size() &&
         imu_since_keyframe_[split].t_s <= stamp_s + 1e-9) {
    ++split;
  }
  if (split == 0 || imu_since_keyframe_[split - 1].t_s - latest.t_s <
                        config_.keyframe_min_interval_s - 1e-9) {
    ++stats_.dropped_measurements;
    return;
  }
  auto keyframe = std::make_unique<Keyframe>();
  auto pre = std::make_unique<Preintegration>();
  const EkfState start = latest.State();
  pre->accel_bias_mps2 = start.accel_bias_mps2;
  pre->gyro_bias_rps = start.gyro_bias_rps;
  // Initial guess of the new keyframe: strapdown from the latest one.
  EkfState guess = start;
  double previous = latest.t_s;
  for (std::size_t i = 0; i < split; ++i) {
    const ImuRecord& s = imu_since_keyframe_[i];
    const double dt = s.t_s - previous;
    previous = s.t_s;
    pre->Integrate(s.accel_mps2, s.gyro_rps, dt, noise_.accel_density,
                   noise_.gyro_density);
  }
  const Eigen::Matrix3d r_i = start.world_q_body.toRotationMatrix();
  const Eigen::Vector3d g(0.0, 0.0, -gravity_mps2_);
  const double dt_ij = pre->dt_s;
  guess.position_m = start.position_m + start.velocity_mps * dt_ij +
                     0.5 * g * dt_ij * dt_ij + r_i * pre->delta_p;
  guess.velocity_mps = start.velocity_mps + g * dt_ij + r_i * pre->delta_v;
  guess.world_q_body = (start.world_q_body * pre->delta_q).normalized();
  // Covariance of [dtheta, dv, dp] plus the bias random walks over dt_ij.
  Matrix15d covariance = Matrix15d::Zero();
  covariance.topLeftCorner<9, 9>() = pre->covariance;
  covariance.block<3, 3>(9, 9) =
      noise_.accel_walk * noise_.accel_walk * dt_ij * Eigen::Matrix3d::Identity();
  covariance.block<3, 3>(12, 12) =
      noise_.gyro_walk * noise_.gyro_walk * dt_ij * Eigen::Matrix3d::Identity();
  covariance += 1e-12 * Matrix15d::Identity();
  pre->sqrt_information = SqrtInformation<15>(covariance);
  keyframe->t_s = previous;
  keyframe->SetState(guess);
  keyframe->preintegration = std::move(pre);
  keyframe->measurements.push_back(factor);
  imu_since_keyframe_.erase(imu_since_keyframe_.begin(),
                            imu_since_keyframe_.begin() + split);
  keyframes_.push_back(std::move(keyframe));
  ++stats_.keyframes;

  // Slide: drop the oldest keyframe; its successor gets a prior at its
  // current estimate and loses its IMU factor.
  while (static_cast<int>(keyframes_.size()) > config_.window_keyframes) {
    keyframes_.pop_front();
    Keyframe& oldest = *keyframes_.front();
    oldest.preintegration.reset();
    oldest.has_prior = true;
    PriorFactor& prior = oldest.prior;
    const EkfState s = oldest.State();
    prior.position_m = s.position_m;
    prior.world_q_body = s.world_q_body.normalized();
    for (int k = 0; k < 9; ++k) prior.speed_bias[k] = oldest.speed_bias[k];
    prior.sigma[0] = config_.prior_position_sigma_m;
    prior.sigma[1] = config_.prior_attitude_sigma_rad;
    prior.sigma[2] = config_.prior_velocity_sigma_mps;
    prior.sigma[3] = config_.prior_accel_bias_sigma_mps2;
    prior.sigma[4] = config_.prior_gyro_bias_sigma_rps;
  }
  Solve();
  Repropagate();
}

void SlidingWindowSmoother::Solve() {
  ceres::Problem::Options problem_options;
  problem_options.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  problem_options.enable_fast_removal = false;
  ceres::Problem problem(problem_options);
  static thread_local PoseManifold pose_manifold;
  Keyframe* previous = nullptr;
  for (auto& keyframe_ptr : keyframes_) {
    Keyframe& k = *keyframe_ptr;
    problem.AddParameterBlock(k.pose, 7, &pose_manifold);
    problem.AddParameterBlock(k.speed_bias, 9);
    if (k.has_prior) {
      problem.AddResidualBlock(
          new ceres::AutoDiffCostFunction<PriorFactor, 15, 7, 9>(
              new PriorFactor(k.prior)),
          nullptr, k.pose, k.speed_bias);
    }
    if (k.preintegration && previous != nullptr) {
      const Preintegration& p = *k.preintegration;
      problem.AddResidualBlock(
          new ceres::AutoDiffCostFunction<ImuFactor, 15, 7, 9, 7, 9>(
              new ImuFactor(p.delta_q, p.delta_v, p.delta_p, p.j_r_bg, p.j_v_ba,
                            p.j_v_bg, p.j_p_ba, p.j_p_bg, p.accel_bias_mps2,
                            p.gyro_bias_rps, p.dt_s, gravity_mps2_,
                            p.sqrt_information)),
          nullptr, previous->pose, previous->speed_bias, k.pose, k.speed_bias);
    }
    for (const MeasurementFactor& m : k.measurements) {
      switch (m.kind) {
        case SensorKind::kPose:
          problem.AddResidualBlock(
              new ceres::AutoDiffCostFunction<PoseFactor, 6, 7>(new PoseFactor{
                  m.value, m.world_q_body, m.sigma, m.sigma_rad}),
              nullptr, k.pose);
          break;
        case SensorKind::kPosition:
          problem.AddResidualBlock(
              new ceres::AutoDiffCostFunction<PositionFactor, 3, 7>(
                  new PositionFactor{m.value, m.sigma}),
              nullptr, k.pose);
          break;
        case SensorKind::kBodyVelocity:
          problem.AddResidualBlock(
              new ceres::AutoDiffCostFunction<BodyVelocityFactor, 3, 7, 9>(
                  new BodyVelocityFactor{m.value, m.sigma}),
              nullptr, k.pose, k.speed_bias);
          break;
      }
    }
    previous = &k;
  }
  ceres::Solver::Options options;
  options.linear_solver_type = ceres::DENSE_NORMAL_CHOLESKY;
  options.max_num_iterations = config_.max_iterations;
  options.num_threads = 1;
  options.logging_type = ceres::SILENT;
  options.minimizer_progress_to_stdout = false;
  ceres::Solver::Summary summary;
  const auto start = std::chrono::steady_clock::now();
  const double cpu_start = ThreadCpuSeconds();
  ceres::Solve(options, &problem, &summary);
  stats_.solve_cpu_s += ThreadCpuSeconds() - cpu_start;
  const double wall =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start)
          .count();
  ++stats_.solves;
  stats_.iterations += static_cast<long>(summary.iterations.size());
  stats_.solve_wall_s += wall;
  if (wall > stats_.max_solve_wall_s) stats_.max_solve_wall_s = wall;
  stats_.final_cost_sum += summary.final_cost;
}

Eigen::Vector3d SlidingWindowSmoother::VelocityBody() const {
  return propagated_.world_q_body.conjugate() * propagated_.velocity_mps;
}

}  // namespace lostplot::sim
