// The vehicle's forces: rotors with motor lag, thrust = k_f w^2, reaction
// torque, rotor drag, parasitic drag and wind (constant plus Dryden
// turbulence). MuJoCo integrates the rigid body; this unit computes the
// body-frame force and torque applied to it every physics step.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <string>

#include "lostplot/base/status.h"
#include "lostplot/sim/config.h"
#include "lostplot/sim/random.h"

struct mjModel_;

namespace lostplot::sim {

// Airframe parameters, read from the MJCF model's body inertial and its
// <custom> numeric fields (models/*.xml give each value's source).
struct Airframe {
  std::string name;
  double mass_kg = 0.0;
  Eigen::Vector3d inertia_kgm2 = Eigen::Vector3d::Zero();  // diagonal
  // Rotor positions (body frame) and spin directions (+1 counter-clockwise
  // seen from above, reaction torque -k_m T about z).
  std::array<Eigen::Vector3d, 4> rotor_position_m;
  std::array<double, 4> rotor_direction{};
  double thrust_coefficient = 0.0;   // k_f, N/(rad/s)^2
  double moment_constant_m = 0.0;    // k_m, m
  double max_rotor_speed_rps = 0.0;  // rad/s
  double time_constant_up_s = 0.0;
  double time_constant_down_s = 0.0;
  double rotor_drag_coefficient = 0.0;  // N/((rad/s)(m/s))
  double blades_per_rotor = 2.0;
  Eigen::Vector3d drag_area_m2 = Eigen::Vector3d::Zero();  // Cd A per axis
  double air_density_kgpm3 = 1.225;
  // Height of the centre of mass above the ground when standing, m.
  double standing_height_m = 0.0;
  // The rotor speed that holds the vehicle in hover, rad/s.
  double HoverRotorSpeed(double gravity_mps2) const;
};

// Reads the airframe from a compiled MuJoCo model (body "body").
Status ReadAirframe(const mjModel_* model, const std::string& name,
                    Airframe* airframe);

// Dryden turbulence (MIL-F-8785C, low altitude, simplified to a common
// length scale and intensity on all axes): the longitudinal component is
// H_u(s) = sigma sqrt(2 L / (pi V)) / (1 + (L/V) s) and the lateral and
// vertical ones H(s) = sigma sqrt(L / (pi V)) (1 + sqrt(3) (L/V) s) /
// (1 + (L/V) s)^2, driven by unit white noise and integrated at the physics
// rate. V is the vehicle's airspeed, at least 1 m/s. Components are taken
// along the world axes.
class DrydenWind {
 public:
  DrydenWind(const WindConfig& config, std::uint64_t seed);
  // Advances by dt_s at airspeed `speed_mps`; returns the wind, world frame.
  Eigen::Vector3d Step(double dt_s, double speed_mps);

 private:
  WindConfig config_;
  Rng rng_;
  double u_ = 0.0;               // first-order state
  Eigen::Vector2d v_{0.0, 0.0};  // second-order states (lateral)
  Eigen::Vector2d w_{0.0, 0.0};  // second-order states (vertical)
};

// Motors and aerodynamics. Not thread-safe; one per run.
class RotorDynamics {
 public:
  explicit RotorDynamics(const Airframe& airframe);

  // Sets the rotors' speeds at once (for a start in hover).
  void SetSpeeds(double speed_rps);
  // Advances the first-order motor lag (time constant up or down) towards
  // `command_rps` (clamped to [0, max]) over dt_s.
  void Step(const std::array<double, 4>& command_rps, double dt_s);

  // Body-frame force and torque from rotors and drag, given the vehicle's
  // velocity relative to the air in the body frame (m/s).
  void ForceTorque(const Eigen::Vector3d& air_velocity_body_mps,
                   Eigen::Vector3d* force_body_n,
                   Eigen::Vector3d* torque_body_nm) const;

  // Rotor speeds for a collective thrust (N) and body torques (N m), clamped
  // (the mixer: thrust_i = k_f w_i^2).
  std::array<double, 4> Mix(double thrust_n,
                            const Eigen::Vector3d& torque_nm) const;

  const std::array<double, 4>& speeds_rps() const { return speed_rps_; }
  // Mean blade-pass frequency, Hz (blades w / 2 pi).
  double BladePassHz() const;

 private:
  Airframe airframe_;
  std::array<double, 4> speed_rps_{};
  Eigen::Matrix4d allocation_inverse_;  // [T tx ty tz] -> thrust_i
};

}  // namespace lostplot::sim
