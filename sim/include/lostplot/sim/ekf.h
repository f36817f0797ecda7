// A 15-state error-state extended Kalman filter driven by an IMU
// (J. Sola, "Quaternion kinematics for the error-state Kalman filter", 2017,
// sections 5 and 6; local attitude error, R = R_hat Exp(dtheta)).
//
// Nominal state: world position p (m), world velocity v (m/s), attitude
// world_R_body as a unit quaternion, accelerometer bias b_a (m/s^2) and
// gyroscope bias b_g (rad/s). Error state, in this order:
// [dp, dv, dtheta, db_a, db_g], 15 values. World frame: z up, gravity
// (0, 0, -g). The IMU measures a_m = R^T (a - g_vec) + b_a + n_a and
// w_m = w + b_g + n_g (body frame), with Kalibr's noise densities.
//
// Updates: world position, world attitude, body-frame velocity, each with
// its age (how long ago it was taken), compensated to first order. Each
// update records its normalised innovation squared (NIS) and dimension; with
// chi-square gating an update whose NIS exceeds the quantile is rejected.
//
// Allocation: none after construction (fixed-size Eigen). Not thread-safe.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "lostplot/sim/config.h"

namespace lostplot::sim {

// The filter's nominal state.
struct EkfState {
  Eigen::Vector3d position_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d velocity_mps = Eigen::Vector3d::Zero();
  Eigen::Quaterniond world_q_body = Eigen::Quaterniond::Identity();
  Eigen::Vector3d accel_bias_mps2 = Eigen::Vector3d::Zero();
  Eigen::Vector3d gyro_bias_rps = Eigen::Vector3d::Zero();
};

// What an update did.
struct UpdateResult {
  bool accepted = false;
  double nis = 0.0;  // r^T S^-1 r
  int dof = 0;       // dim r
};

// The chi-square quantile with `dof` degrees of freedom (1..30) at
// `probability` in (0, 1), by bisection on the regularised lower incomplete
// gamma function (accurate to 1e-9 relative).
double ChiSquareQuantile(int dof, double probability);

// The SO(3) exponential and logarithm (rotation vectors, rad).
Eigen::Matrix3d ExpSo3(const Eigen::Vector3d& phi_rad);
Eigen::Vector3d LogSo3(const Eigen::Matrix3d& rotation);
Eigen::Matrix3d Skew(const Eigen::Vector3d& v);

class ErrorStateEkf {
 public:
  using Covariance = Eigen::Matrix<double, 15, 15>;
  static constexpr int kPosition = 0, kVelocity = 3, kAttitude = 6,
                       kAccelBias = 9, kGyroBias = 12;

  // `imu` gives the noise densities the filter assumes (times
  // config.imu_noise_scale); `gravity_mps2` is g (positive).
  ErrorStateEkf(const EkfConfig& config, const ImuConfig& imu,
                double gravity_mps2);

  // Sets the state and the diagonal initial covariance from the config.
  void Initialize(const EkfState& state);

  // Propagates over dt_s (s, > 0) with one IMU sample (body frame).
  void Propagate(const Eigen::Vector3d& accel_mps2,
                 const Eigen::Vector3d& gyro_rps, double dt_s);

  // Updates with a world position taken age_s ago, noise sigma (m, 1 sigma
  // per axis). `sensor` (0..7) keys the gating timeout.
  UpdateResult UpdatePosition(int sensor, const Eigen::Vector3d& position_m,
                              double sigma_m, double age_s, double time_s);
  // Updates with a world position and attitude taken age_s ago.
  UpdateResult UpdatePose(int sensor, const Eigen::Vector3d& position_m,
                          const Eigen::Quaterniond& world_q_body,
                          double sigma_m, double sigma_rad, double age_s,
                          double time_s);
  // Updates with a body-frame velocity taken age_s ago.
  UpdateResult UpdateBodyVelocity(int sensor,
                                  const Eigen::Vector3d& velocity_body_mps,
                                  double sigma_mps, double age_s,
                                  double time_s);

  const EkfState& state() const { return state_; }
  const Covariance& covariance() const { return covariance_; }
  // The world acceleration and body rate of the last propagation.
  const Eigen::Vector3d& acceleration_world_mps2() const {
    return accel_world_;
  }
  const Eigen::Vector3d& angular_rate_body_rps() const { return rate_body_; }

  // Body-frame velocity R^T v, m/s, and its covariance J P J^T with
  // J = [0, R^T, [R^T v]x, 0, 0], (m/s)^2.
  Eigen::Vector3d VelocityBody() const;
  Eigen::Matrix3d VelocityBodyCovariance() const;

  // The NIS and dimension of the latest update (accepted or not); 0, 0
  // before the first.
  double last_nis() const { return last_nis_; }
  int last_dof() const { return last_dof_; }
  long updates_accepted() const { return accepted_; }
  long updates_rejected() const { return rejected_; }

 private:
  // The shared Kalman update with residual r, Jacobian H (rows x 15) and
  // measurement covariance R.
  template <int Rows>
  UpdateResult Update(int sensor, const Eigen::Matrix<double, Rows, 1>& r,
                      const Eigen::Matrix<double, Rows, 15>& h,
                      const Eigen::Matrix<double, Rows, Rows>& noise,
                      double time_s);
  void Inject(const Eigen::Matrix<double, 15, 1>& dx);

  EkfConfig config_;
  double gravity_mps2_;
  ImuNoise noise_;  // the IMU noise assumed (scaled)
  double gate_[7] = {0, 0, 0, 0, 0, 0, 0};  // by dof
  EkfState state_;
  Covariance covariance_ = Covariance::Identity();
  Eigen::Vector3d accel_world_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d rate_body_ = Eigen::Vector3d::Zero();
  double last_nis_ = 0.0;
  int last_dof_ = 0;
  long accepted_ = 0, rejected_ = 0;
  double last_accept_s_[8] = {0, 0, 0, 0, 0, 0, 0, 0};
};

}  // namespace lostplot::sim
