#include "lostplot/sim/dynamics.h"

#include <gtest/gtest.h>

#include <cmath>

namespace lostplot::sim {
namespace {

// The x500's parameters as in models/x500.xml.
Airframe X500() {
  Airframe a;
  a.mass_kg = 2.064;
  a.inertia_kgm2 = Eigen::Vector3d(0.0217, 0.0217, 0.040);
  const double arm = 0.174;
  a.rotor_position_m = {
      Eigen::Vector3d(arm, -arm, 0), Eigen::Vector3d(-arm, arm, 0),
      Eigen::Vector3d(arm, arm, 0), Eigen::Vector3d(-arm, -arm, 0)};
  a.rotor_direction = {1.0, 1.0, -1.0, -1.0};
  a.thrust_coefficient = 8.54858e-6;
  a.moment_constant_m = 0.016;
  a.max_rotor_speed_rps = 1000.0;
  a.time_constant_up_s = 0.0125;
  a.time_constant_down_s = 0.025;
  a.rotor_drag_coefficient = 8.06428e-5;
  a.drag_area_m2 = Eigen::Vector3d(0.02, 0.02, 0.04);
  return a;
}

TEST(DynamicsTest, HoverSpeedBalancesWeightWithoutTorque) {
  const Airframe a = X500();
  RotorDynamics rotors(a);
  rotors.SetSpeeds(a.HoverRotorSpeed(9.81));
  Eigen::Vector3d force, torque;
  rotors.ForceTorque(Eigen::Vector3d::Zero(), &force, &torque);
  EXPECT_NEAR(force.z(), a.mass_kg * 9.81, 1e-9);
  EXPECT_NEAR(torque.norm(), 0.0, 1e-12);
  EXPECT_NEAR(a.HoverRotorSpeed(9.81), 769.6, 0.5);
}

TEST(DynamicsTest, MixerInvertsTheAllocation) {
  const Airframe a = X500();
  RotorDynamics rotors(a);
  const Eigen::Vector3d torque(0.3, -0.2, 0.05);
  rotors.SetSpeeds(0.0);
  const std::array<double, 4> speeds = rotors.Mix(22.0, torque);
  // Apply the speeds at once (time constant negligible over 1 s).
  for (int i = 0; i < 2000; ++i) rotors.Step(speeds, 0.001);
  Eigen::Vector3d force, out_torque;
  rotors.ForceTorque(Eigen::Vector3d::Zero(), &force, &out_torque);
  EXPECT_NEAR(force.z(), 22.0, 1e-6);
  EXPECT_LT((out_torque - torque).norm(), 1e-6);
}

TEST(DynamicsTest, MotorLagHasItsTimeConstants) {
  const Airframe a = X500();
  RotorDynamics rotors(a);
  rotors.SetSpeeds(0.0);
  // One time constant up: 1 - 1/e of the step.
  for (int i = 0; i < 125; ++i) rotors.Step({500, 500, 500, 500}, 1e-4);
  EXPECT_NEAR(rotors.speeds_rps()[0], 500.0 * (1.0 - std::exp(-1.0)), 1e-6);
  // Commands are clamped to the maximum speed.
  for (int i = 0; i < 10000; ++i) rotors.Step({5000, 0, 0, 0}, 1e-3);
  EXPECT_NEAR(rotors.speeds_rps()[0], 1000.0, 1e-6);
  EXPECT_NEAR(rotors.speeds_rps()[1], 0.0, 1e-6);
}

TEST(DynamicsTest, DragOpposesAirspeed) {
  const Airframe a = X500();
  RotorDynamics rotors(a);
  rotors.SetSpeeds(a.HoverRotorSpeed(9.81));
  Eigen::Vector3d force, torque;
  rotors.ForceTorque(Eigen::Vector3d(5.0, 0.0, 0.0), &force, &torque);
  // Rotor drag 4 w c v plus parasitic 0.5 rho CdA v^2.
  const double expected =
      4 * a.HoverRotorSpeed(9.81) * a.rotor_drag_coefficient * 5.0 +
      0.5 * 1.225 * 0.02 * 25.0;
  EXPECT_NEAR(force.x(), -expected, 1e-9);
}

TEST(DynamicsTest, DrydenTurbulenceHasItsIntensityAndMean) {
  WindConfig config;
  config.mean_mps = Eigen::Vector3d(2.0, -1.0, 0.0);
  config.turbulence_sigma_mps = 0.5;
  config.length_scale_m = 20.0;
  DrydenWind wind(config, 9);
  Eigen::Vector3d sum = Eigen::Vector3d::Zero(), sum2 = Eigen::Vector3d::Zero();
  const int n = 2000000;  // 2000 s at 1 kHz, 100 correlation times at 5 m/s
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector3d w = wind.Step(0.001, 5.0) - config.mean_mps;
    sum += w;
    sum2 += w.cwiseProduct(w);
  }
  for (int k = 0; k < 3; ++k) {
    EXPECT_NEAR(sum[k] / n, 0.0, 0.1) << k;
    EXPECT_NEAR(std::sqrt(sum2[k] / n), 0.5, 0.08) << k;
  }
  // No turbulence: the mean exactly.
  config.turbulence_sigma_mps = 0.0;
  DrydenWind calm(config, 9);
  EXPECT_EQ(calm.Step(0.001, 3.0), config.mean_mps);
}

}  // namespace
}  // namespace lostplot::sim
