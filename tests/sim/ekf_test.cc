#include "lostplot/sim/ekf.h"

#include <gtest/gtest.h>

#include <cmath>

#include "lostplot/sim/random.h"

namespace lostplot::sim {
namespace {

constexpr double kG = 9.81;

TEST(EkfMathTest, ChiSquareQuantilesMatchTables) {
  EXPECT_NEAR(ChiSquareQuantile(1, 0.95), 3.841459, 1e-5);
  EXPECT_NEAR(ChiSquareQuantile(3, 0.95), 7.814728, 1e-5);
  EXPECT_NEAR(ChiSquareQuantile(6, 0.999), 22.457744, 1e-4);
}

TEST(EkfMathTest, So3ExpAndLogAreInverse) {
  const Eigen::Vector3d phi(0.3, -0.2, 1.1);
  EXPECT_LT((LogSo3(ExpSo3(phi)) - phi).norm(), 1e-12);
  const Eigen::Matrix3d r = ExpSo3(phi);
  EXPECT_LT((r * r.transpose() - Eigen::Matrix3d::Identity()).norm(), 1e-12);
  EXPECT_LT((Skew(phi) * phi).norm(), 1e-15);
}

TEST(EkfTest, PerfectImuAtRestKeepsTheState) {
  ErrorStateEkf ekf(EkfConfig(), ImuConfig(), kG);
  EkfState start;
  start.position_m = Eigen::Vector3d(1, 2, 3);
  ekf.Initialize(start);
  for (int i = 0; i < 200; ++i) {
    ekf.Propagate(Eigen::Vector3d(0, 0, kG), Eigen::Vector3d::Zero(), 0.005);
  }
  EXPECT_LT((ekf.state().position_m - start.position_m).norm(), 1e-12);
  EXPECT_LT(ekf.state().velocity_mps.norm(), 1e-12);
  // Uncertainty grows without updates.
  EXPECT_GT(ekf.covariance()(0, 0), 0.05 * 0.05);
}

TEST(EkfTest, ConstantAccelerationIsIntegratedExactly) {
  ErrorStateEkf ekf(EkfConfig(), ImuConfig(), kG);
  ekf.Initialize(EkfState());
  // 1 m/s^2 along x for 2 s: v = 2, p = 2.
  for (int i = 0; i < 400; ++i) {
    ekf.Propagate(Eigen::Vector3d(1, 0, kG), Eigen::Vector3d::Zero(), 0.005);
  }
  EXPECT_NEAR(ekf.state().velocity_mps.x(), 2.0, 1e-9);
  EXPECT_NEAR(ekf.state().position_m.x(), 2.0, 1e-9);
  EXPECT_LT((ekf.VelocityBody() - Eigen::Vector3d(2, 0, 0)).norm(), 1e-9);
}

TEST(EkfTest, PoseUpdatesConvergeAndNisIsConsistent) {
  // GIVEN a filter at rest with a wrong initial position and noisy pose
  // measurements of the truth
  EkfConfig config;
  config.initial_position_sigma_m = 0.5;
  ErrorStateEkf ekf(config, ImuConfig(), kG);
  EkfState start;
  start.position_m = Eigen::Vector3d(0.4, -0.3, 0.2);
  ekf.Initialize(start);
  Rng rng(4);
  const ImuConfig imu;
  double nis_sum = 0.0;
  int nis_count = 0;
  for (int k = 0; k < 4000; ++k) {
    const double dt = 0.005;
    // An IMU with its white noise (no bias).
    Eigen::Vector3d a(0, 0, kG), w = Eigen::Vector3d::Zero();
    for (int i = 0; i < 3; ++i) {
      a[i] += rng.Normal(imu.accelerometer_noise_density / std::sqrt(dt));
      w[i] += rng.Normal(imu.gyroscope_noise_density / std::sqrt(dt));
    }
    ekf.Propagate(a, w, dt);
    if (k % 8 == 0) {
      Eigen::Vector3d p, tilt;
      for (int i = 0; i < 3; ++i) {
        p[i] = rng.Normal(0.02);
        tilt[i] = rng.Normal(0.01);
      }
      const UpdateResult r = ekf.UpdatePose(
          0, p, Eigen::Quaterniond(ExpSo3(tilt)), 0.02, 0.01, 0.0, k * dt);
      EXPECT_TRUE(r.accepted);
      EXPECT_EQ(r.dof, 6);
      if (k > 800) {
        nis_sum += r.nis;
        ++nis_count;
      }
    }
  }
  // THEN the estimate converges to the truth and the NIS averages its dof
  EXPECT_LT(ekf.state().position_m.norm(), 0.05);
  EXPECT_LT(ekf.state().velocity_mps.norm(), 0.05);
  EXPECT_NEAR(nis_sum / nis_count, 6.0, 0.6);
  EXPECT_GT(ekf.last_nis(), 0.0);
  EXPECT_EQ(ekf.last_dof(), 6);
  EXPECT_LT(ekf.VelocityBodyCovariance().trace(), 3 * 0.05 * 0.05);
}

TEST(EkfTest, BodyVelocityUpdateObservesVelocity) {
  ErrorStateEkf ekf(EkfConfig(), ImuConfig(), kG);
  EkfState start;
  start.velocity_mps = Eigen::Vector3d(0.3, 0.0, 0.0);
  ekf.Initialize(start);
  for (int k = 0; k < 50; ++k) {
    ekf.Propagate(Eigen::Vector3d(0, 0, kG), Eigen::Vector3d::Zero(), 0.005);
    ekf.UpdateBodyVelocity(0, Eigen::Vector3d::Zero(), 0.01, 0.0, k * 0.005);
  }
  EXPECT_LT(ekf.state().velocity_mps.norm(), 0.01);
}

TEST(EkfTest, GatingRejectsOutliersAndRecoversAfterTheTimeout) {
  EkfConfig config;
  config.chi2_gating = true;
  config.gate_timeout_s = 1.0;
  ErrorStateEkf ekf(config, ImuConfig(), kG);
  ekf.Initialize(EkfState());
  const Eigen::Vector3d outlier(10.0, 0.0, 0.0);
  ekf.Propagate(Eigen::Vector3d(0, 0, kG), Eigen::Vector3d::Zero(), 0.005);
  UpdateResult r =
      ekf.UpdatePosition(0, Eigen::Vector3d::Zero(), 0.02, 0.0, 0.1);
  EXPECT_TRUE(r.accepted);
  r = ekf.UpdatePosition(0, outlier, 0.02, 0.0, 0.5);
  EXPECT_FALSE(r.accepted);
  EXPECT_GT(r.nis, ChiSquareQuantile(3, config.gate_probability));
  EXPECT_EQ(ekf.updates_rejected(), 1);
  EXPECT_LT(ekf.state().position_m.norm(), 1e-9);
  // After a second without an accepted update, the next one is taken.
  r = ekf.UpdatePosition(0, outlier, 0.02, 0.0, 1.2);
  EXPECT_TRUE(r.accepted);
  EXPECT_GT(ekf.state().position_m.x(), 1.0);
}

}  // namespace
}  // namespace lostplot::sim
