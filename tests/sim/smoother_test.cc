// Tests of the sliding-window smoother on synthetic IMU and measurements
// from a known trajectory (a helix with yaw rotation), so that the truth is
// exact.
#include "lostplot/sim/smoother.h"

#include <gtest/gtest.h>

#include <cmath>

#include "lostplot/sim/ekf.h"
#include "lostplot/sim/random.h"

namespace lostplot::sim {
namespace {

constexpr double kG = 9.81;
constexpr double kImuDt = 0.005;

// p(t) = (cos t, sin t, 0.3 sin 2t) m, yaw psi = 0.5 t rad.
struct Truth {
  Eigen::Vector3d p, v, a;
  Eigen::Quaterniond q;
  Eigen::Vector3d rate_body;
};
Truth At(double t) {
  Truth x;
  x.p = Eigen::Vector3d(std::cos(t), std::sin(t), 0.3 * std::sin(2 * t));
  x.v = Eigen::Vector3d(-std::sin(t), std::cos(t), 0.6 * std::cos(2 * t));
  x.a = Eigen::Vector3d(-std::cos(t), -std::sin(t), -1.2 * std::sin(2 * t));
  x.q =
      Eigen::Quaterniond(Eigen::AngleAxisd(0.5 * t, Eigen::Vector3d::UnitZ()));
  x.rate_body = Eigen::Vector3d(0, 0, 0.5);
  return x;
}
EkfState StateAt(double t) {
  const Truth x = At(t);
  EkfState s;
  s.position_m = x.p;
  s.velocity_mps = x.v;
  s.world_q_body = x.q;
  return s;
}

// Feeds IMU samples (taken at the middle of each period, so the EKF-style
// step is second-order accurate) plus `accel_bias`, and a measurement every
// `meas_every` IMU samples; returns the RMS body-velocity error after 2 s.
struct RunResult {
  double rmse_mps = 0.0;
  double dead_reckoning_rmse_mps = 0.0;
  Eigen::Vector3d accel_bias = Eigen::Vector3d::Zero();
  int max_window = 0;
  SmootherStats stats;
};
RunResult RunHelix(SensorKind kind, const Eigen::Vector3d& accel_bias,
                   double seconds, std::uint64_t seed) {
  SmootherConfig config;
  ImuConfig imu;
  SlidingWindowSmoother smoother(config, imu, kG);
  ErrorStateEkf dead_reckoning(EkfConfig(), imu, kG);
  smoother.Initialize(0.0, StateAt(0.0));
  dead_reckoning.Initialize(StateAt(0.0));
  Rng rng(seed);
  RunResult result;
  double sum = 0.0, dr_sum = 0.0;
  int count = 0;
  const int steps = static_cast<int>(seconds / kImuDt);
  for (int i = 1; i <= steps; ++i) {
    const double t = i * kImuDt;
    const Truth mid = At(t - 0.5 * kImuDt);
    const Eigen::Vector3d accel =
        mid.q.conjugate() * (mid.a - Eigen::Vector3d(0, 0, -kG)) + accel_bias;
    smoother.AddImu(accel, mid.rate_body, t);
    dead_reckoning.Propagate(accel, mid.rate_body, kImuDt);
    if (i % 10 == 0) {  // 20 Hz measurements
      const Truth x = At(t);
      Eigen::Vector3d noise(rng.Normal(1.0), rng.Normal(1.0), rng.Normal(1.0));
      switch (kind) {
        case SensorKind::kPose:
          smoother.AddPose(t, x.p + 0.01 * noise, x.q, 0.01, 0.005);
          break;
        case SensorKind::kPosition:
          smoother.AddPosition(t, x.p + 0.01 * noise, 0.01);
          break;
        case SensorKind::kBodyVelocity:
          smoother.AddBodyVelocity(t, x.q.conjugate() * x.v + 0.02 * noise,
                                   0.02);
          break;
      }
    }
    result.max_window = std::max(result.max_window, smoother.window_size());
    if (t > 2.0) {
      const Truth x = At(t);
      const Eigen::Vector3d v_body = x.q.conjugate() * x.v;
      sum += (smoother.VelocityBody() - v_body).squaredNorm();
      dr_sum += (dead_reckoning.VelocityBody() - v_body).squaredNorm();
      ++count;
    }
  }
  result.rmse_mps = std::sqrt(sum / count);
  result.dead_reckoning_rmse_mps = std::sqrt(dr_sum / count);
  result.accel_bias = smoother.state().accel_bias_mps2;
  result.stats = smoother.stats();
  return result;
}

TEST(SmootherTest, PerfectImuWithoutMeasurementsFollowsTheTruth) {
  // GIVEN the exact IMU of the helix and no measurements
  // WHEN the smoother only propagates
  SlidingWindowSmoother smoother(SmootherConfig(), ImuConfig(), kG);
  smoother.Initialize(0.0, StateAt(0.0));
  for (int i = 1; i <= 200; ++i) {
    const double t = i * kImuDt;
    const Truth mid = At(t - 0.5 * kImuDt);
    smoother.AddImu(mid.q.conjugate() * (mid.a - Eigen::Vector3d(0, 0, -kG)),
                    mid.rate_body, t);
  }
  // THEN after 1 s the velocity is within 5 mm/s and nothing was solved
  EXPECT_LT((smoother.state().velocity_mps - At(1.0).v).norm(), 5e-3);
  EXPECT_EQ(smoother.stats().solves, 0);
}

TEST(SmootherTest, PoseFactorsKeepVelocityAccurateDespiteAnAccelBias) {
  // GIVEN a 0.3 m/s^2 accelerometer bias unknown to both estimators
  const Eigen::Vector3d bias(0.3, -0.2, 0.1);
  // WHEN the smoother fuses 20 Hz poses for 8 s
  const RunResult r = RunHelix(SensorKind::kPose, bias, 8.0, 2);
  // THEN its velocity error stays small while dead reckoning diverges
  // (from 2 s on, while the bias estimate still converges)
  EXPECT_LT(r.rmse_mps, 0.1);
  EXPECT_GT(r.dead_reckoning_rmse_mps, 10.0 * r.rmse_mps);
  // AND it has estimated the bias (a real optimisation over the window)
  EXPECT_LT((r.accel_bias - bias).norm(), 0.1);
  // AND the window never exceeds its size; one solve per keyframe
  EXPECT_LE(r.max_window, SmootherConfig().window_keyframes);
  EXPECT_EQ(r.stats.solves, r.stats.keyframes - 1);
  EXPECT_GT(r.stats.iterations, r.stats.solves);
}

TEST(SmootherTest, PositionFactorsAlsoWork) {
  // GIVEN position-only (GNSS-like) measurements
  // WHEN the smoother runs 6 s
  const RunResult r =
      RunHelix(SensorKind::kPosition, Eigen::Vector3d::Zero(), 6.0, 3);
  // THEN the velocity error is small
  EXPECT_LT(r.rmse_mps, 0.05);
}

TEST(SmootherTest, DopplerVelocityFactorsTrackBodyVelocity) {
  // GIVEN body-frame velocity measurements (radar-like) and a bias
  const Eigen::Vector3d bias(0.2, 0.2, -0.1);
  // WHEN the smoother fuses them for 8 s
  const RunResult r = RunHelix(SensorKind::kBodyVelocity, bias, 8.0, 4);
  // THEN the body velocity is tracked to a few cm/s and beats dead reckoning
  EXPECT_LT(r.rmse_mps, 0.05);
  EXPECT_GT(r.dead_reckoning_rmse_mps, 5.0 * r.rmse_mps);
}

TEST(SmootherTest, OldMeasurementsAreDropped) {
  // GIVEN a smoother that has made a keyframe at 0.5 s
  SlidingWindowSmoother smoother(SmootherConfig(), ImuConfig(), kG);
  smoother.Initialize(0.0, StateAt(0.0));
  for (int i = 1; i <= 100; ++i) {
    const double t = i * kImuDt;
    const Truth mid = At(t - 0.5 * kImuDt);
    smoother.AddImu(mid.q.conjugate() * (mid.a - Eigen::Vector3d(0, 0, -kG)),
                    mid.rate_body, t);
  }
  smoother.AddPosition(0.5, At(0.5).p, 0.01);
  // WHEN a measurement older than that keyframe arrives
  smoother.AddPosition(0.2, At(0.2).p, 0.01);
  // THEN it is counted as dropped and makes no keyframe
  EXPECT_EQ(smoother.stats().dropped_measurements, 1);
  EXPECT_EQ(smoother.window_size(), 2);
}

TEST(SmootherTest, ConfigValidation) {
  SmootherConfig config;
  EXPECT_TRUE(config.Validate().ok());
  config.window_keyframes = 1;
  EXPECT_FALSE(config.Validate().ok());
  config = SmootherConfig();
  config.prior_velocity_sigma_mps = 0.0;
  EXPECT_FALSE(config.Validate().ok());
}

}  // namespace
}  // namespace lostplot::sim
