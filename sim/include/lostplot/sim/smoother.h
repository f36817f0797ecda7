// A sliding-window (fixed-lag) smoother on Ceres: keyframe states with IMU
// preintegration factors between them and the factors of one exteroceptive
// sensor (pose, position or body-frame Doppler velocity), re-optimised by
// Levenberg-Marquardt at every keyframe.
//
// IMU preintegration follows C. Forster, L. Carlone, F. Dellaert and
// D. Scaramuzza, "On-Manifold Preintegration for Real-Time Visual-Inertial
// Odometry", IEEE T-RO 33(1), 2017: the preintegrated measurements (eq. 35),
// their covariance by the iterative noise propagation (eq. 63, appendix A),
// the first-order bias correction (eq. 44, Jacobians of appendix B) and the
// residuals (eq. 45). The rotation residual is taken as twice the vector part
// of the error quaternion, which equals Log of eq. 45 to first order (as in
// VINS-Mono), and the right Jacobian of SO(3) over one IMU period is taken as
// the identity (|w dt| < 0.02 rad at 200 Hz and 4 rad/s).
//
// Keyframes: one per accepted measurement, placed at the IMU sample nearest
// before the time the measurement was taken (its stamp), at most one per
// keyframe_min_interval_s. The window holds the last window_keyframes
// keyframes; when it is full the oldest keyframe and its IMU factor are
// dropped and the new oldest keyframe gets a Gaussian prior at its current
// estimate with the fixed standard deviations below (the "drop with a prior"
// variant of marginalisation: cheaper than a Schur complement and, unlike it,
// never over-confident). Biases are constant between keyframes up to their
// random walk (a 6-dof bias factor in the IMU factor).
//
// Output: between keyframes the latest optimised state is propagated with
// every IMU sample since it, so the velocity can be read at any rate.
//
// Allocation: solving builds a new small Ceres problem per keyframe (heap).
// Not thread-safe; separate instances are independent.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <deque>
#include <memory>
#include <vector>

#include "lostplot/base/status.h"
#include "lostplot/sim/config.h"
#include "lostplot/sim/ekf.h"
#include "lostplot/sim/sensors.h"

namespace lostplot::sim {

// The smoother's tuning. Every field has a default, a unit and a range.
struct SmootherConfig {
  // Keyframes in the window. Valid [2, 100].
  int window_keyframes = 10;
  // Shortest time between keyframes, s; measurements arriving sooner are
  // dropped. Valid [0, 10].
  double keyframe_min_interval_s = 0.0;
  // Levenberg-Marquardt iterations per keyframe. Valid [1, 100].
  int max_iterations = 4;
  // Standard deviations of the prior put on the oldest keyframe when an
  // older one is dropped (and on the first keyframe). Valid (0, 10].
  double prior_position_sigma_m = 0.05;
  double prior_velocity_sigma_mps = 0.05;
  double prior_attitude_sigma_rad = 0.02;
  double prior_accel_bias_sigma_mps2 = 0.02;
  double prior_gyro_bias_sigma_rps = 0.002;
  // Factors on the IMU and measurement noise the smoother assumes (1 = the
  // true values). Valid [0.1, 100].
  double imu_noise_scale = 1.0;
  double measurement_noise_scale = 1.0;

  // Returns an error naming the first invalid field.
  Status Validate() const;
};

// What the smoother did so far. Times are measured around Ceres::Solve: wall
// time, and the calling thread's CPU time (which a loaded machine does not
// inflate).
struct SmootherStats {
  long keyframes = 0;
  long solves = 0;
  long iterations = 0;
  long dropped_measurements = 0;
  double solve_wall_s = 0.0;      // Sum over solves, s.
  double max_solve_wall_s = 0.0;  // Longest single solve, s.
  double solve_cpu_s = 0.0;       // Thread CPU time over solves, s.
  double final_cost_sum = 0.0;    // Sum of the final Ceres costs.
};

class SlidingWindowSmoother {
 public:
  // `imu` gives the noise densities assumed (times imu_noise_scale);
  // `gravity_mps2` is g (positive, world z up). `config` must be valid.
  SlidingWindowSmoother(const SmootherConfig& config, const ImuConfig& imu,
                        double gravity_mps2);
  ~SlidingWindowSmoother();
  SlidingWindowSmoother(const SlidingWindowSmoother&) = delete;
  SlidingWindowSmoother& operator=(const SlidingWindowSmoother&) = delete;

  // Starts with one keyframe at t_s holding `state` (its biases included)
  // and the configured prior on it.
  void Initialize(double t_s, const EkfState& state);

  // Takes one IMU sample stamped t_s (s, after the previous one), used over
  // the interval since the previous sample as the EKF does.
  void AddImu(const Eigen::Vector3d& accel_mps2,
              const Eigen::Vector3d& gyro_rps, double t_s);

  // Measurements taken at stamp_s (<= the latest IMU time); each makes a
  // keyframe at the IMU sample nearest before stamp_s and re-optimises the
  // window. Sigmas are 1 sigma per axis (m, rad, m/s), before
  // measurement_noise_scale. A measurement older than the latest keyframe
  // is dropped (counted in stats).
  void AddPose(double stamp_s, const Eigen::Vector3d& position_m,
               const Eigen::Quaterniond& world_q_body, double sigma_m,
               double sigma_rad);
  void AddPosition(double stamp_s, const Eigen::Vector3d& position_m,
                   double sigma_m);
  void AddBodyVelocity(double stamp_s, const Eigen::Vector3d& velocity_body_mps,
                       double sigma_mps);

  // The latest optimised keyframe propagated with the IMU to the latest IMU
  // time, and that time, s.
  const EkfState& state() const { return propagated_; }
  double state_time_s() const { return propagated_t_s_; }
  // The world acceleration and body rate of the last propagation step.
  const Eigen::Vector3d& acceleration_world_mps2() const {
    return accel_world_;
  }
  const Eigen::Vector3d& angular_rate_body_rps() const { return rate_body_; }
  // Body-frame velocity R^T v of state(), m/s.
  Eigen::Vector3d VelocityBody() const;

  const SmootherStats& stats() const { return stats_; }
  int window_size() const { return static_cast<int>(keyframes_.size()); }

 private:
  struct Preintegration;
  struct Keyframe;
  struct MeasurementFactor;
  struct ImuRecord {
    double t_s;
    Eigen::Vector3d accel_mps2, gyro_rps;
  };

  void AddKeyframe(double stamp_s, const MeasurementFactor& factor);
  void Solve();
  void Repropagate();
  void PropagateOne(const ImuRecord& sample, double dt_s);

  SmootherConfig config_;
  double gravity_mps2_;
  ImuNoise noise_;  // the IMU noise assumed (scaled)
  std::deque<std::unique_ptr<Keyframe>> keyframes_;
  // IMU samples since the latest keyframe (the first one's interval starts
  // at the keyframe), and the time of the sample before them.
  std::vector<ImuRecord> imu_since_keyframe_;
  double last_imu_t_s_ = 0.0;
  bool initialized_ = false;
  EkfState propagated_;
  double propagated_t_s_ = 0.0;
  Eigen::Vector3d accel_world_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d rate_body_ = Eigen::Vector3d::Zero();
  SmootherStats stats_;
};

}  // namespace lostplot::sim
