#include "lostplot/sim/dynamics.h"

#include <mujoco/mujoco.h>

#include <Eigen/LU>
#include <algorithm>
#include <cmath>

namespace lostplot::sim {
namespace {

constexpr double kPi = 3.14159265358979323846;

Status ReadNumeric(const mjModel* model, const std::string& airframe,
                   const char* name, int size, double* out) {
  const int id = mj_name2id(model, mjOBJ_NUMERIC, name);
  if (id < 0) {
    return Status::Config(airframe + ": MJCF <custom> has no numeric '" +
                          std::string(name) + "'");
  }
  if (model->numeric_size[id] != size) {
    return Status::Config(airframe + ": MJCF numeric '" + std::string(name) +
                          "' must have " + std::to_string(size) + " values");
  }
  for (int i = 0; i < size; ++i) {
    out[i] = model->numeric_data[model->numeric_adr[id] + i];
    if (!std::isfinite(out[i]) || out[i] < 0.0) {
      return Status::Config(airframe + ": MJCF numeric '" + std::string(name) +
                            "' must be finite and non-negative");
    }
  }
  return Status::Ok();
}

}  // namespace

double Airframe::HoverRotorSpeed(double gravity_mps2) const {
  return std::sqrt(mass_kg * gravity_mps2 / (4.0 * thrust_coefficient));
}

Status ReadAirframe(const mjModel* model, const std::string& name,
                    Airframe* airframe) {
  const int body = mj_name2id(model, mjOBJ_BODY, "body");
  if (body < 0) return Status::Config(name + ": MJCF has no body named 'body'");
  Airframe a;
  a.name = name;
  a.mass_kg = model->body_mass[body];
  a.inertia_kgm2 = Eigen::Vector3d(model->body_inertia[3 * body],
                                   model->body_inertia[3 * body + 1],
                                   model->body_inertia[3 * body + 2]);
  double arm_x = 0.0, arm_y = 0.0, drag_area[3];
  struct Field {
    const char* key;
    int size;
    double* out;
  };
  const Field fields[] = {
      {"arm_x_m", 1, &arm_x},
      {"arm_y_m", 1, &arm_y},
      {"thrust_coefficient", 1, &a.thrust_coefficient},
      {"moment_constant_m", 1, &a.moment_constant_m},
      {"max_rotor_speed_rps", 1, &a.max_rotor_speed_rps},
      {"motor_time_constant_up_s", 1, &a.time_constant_up_s},
      {"motor_time_constant_down_s", 1, &a.time_constant_down_s},
      {"rotor_drag_coefficient", 1, &a.rotor_drag_coefficient},
      {"blades_per_rotor", 1, &a.blades_per_rotor},
      {"drag_area_m2", 3, drag_area},
      {"air_density_kgpm3", 1, &a.air_density_kgpm3},
  };
  for (const Field& f : fields) {
    Status status = ReadNumeric(model, name, f.key, f.size, f.out);
    if (!status.ok()) return status;
  }
  if (!(a.mass_kg > 0.0) || !(a.thrust_coefficient > 0.0) ||
      !(a.max_rotor_speed_rps > 0.0) || !(a.time_constant_up_s > 0.0) ||
      !(a.time_constant_down_s > 0.0)) {
    return Status::Config(
        name +
        ": mass, thrust_coefficient, "
        "max_rotor_speed_rps and motor time constants must be "
        "positive");
  }
  a.drag_area_m2 = Eigen::Vector3d(drag_area[0], drag_area[1], drag_area[2]);
  // X configuration, PX4 numbering: front-right and back-left spin
  // counter-clockwise (seen from above), front-left and back-right clockwise.
  a.rotor_position_m = {
      Eigen::Vector3d(arm_x, -arm_y, 0.0), Eigen::Vector3d(-arm_x, arm_y, 0.0),
      Eigen::Vector3d(arm_x, arm_y, 0.0), Eigen::Vector3d(-arm_x, -arm_y, 0.0)};
  a.rotor_direction = {1.0, 1.0, -1.0, -1.0};
  // Standing height: the body's initial height in the model (feet on the
  // ground).
  a.standing_height_m = model->body_pos[3 * body + 2];
  *airframe = a;
  return Status::Ok();
}

DrydenWind::DrydenWind(const WindConfig& config, std::uint64_t seed)
    : config_(config), rng_(seed) {}

Eigen::Vector3d DrydenWind::Step(double dt_s, double speed_mps) {
  if (config_.turbulence_sigma_mps <= 0.0) return config_.mean_mps;
  const double v = std::max(speed_mps, 1.0);
  const double tau = config_.length_scale_m / v;  // L / V, s
  const double sigma = config_.turbulence_sigma_mps;
  // Longitudinal: first-order filter of unit-density white noise, written so
  // that its stationary standard deviation is sigma: du = -u/tau dt +
  // sigma sqrt(2/tau) dW.
  u_ += -u_ / tau * dt_s + sigma * std::sqrt(2.0 * dt_s / tau) * rng_.Normal();
  // Lateral and vertical: y = z + sqrt(3) tau z' with
  // z'' = -(2 / tau) z' - z / tau^2 + k n, i.e. y / n = k tau^2 (1 +
  // sqrt(3) tau s) / (1 + tau s)^2. For unit white noise n the variance of y
  // is k^2 tau^3 (the integral of (1 + 3x^2) / (1 + x^2)^2 is 2 pi), so
  // k = sigma tau^(-3/2) gives sigma^2.
  auto second_order = [&](Eigen::Vector2d* state) {
    const double noise = rng_.Normal() / std::sqrt(dt_s);
    const double k = sigma / (tau * std::sqrt(tau));
    const double z = (*state)[0], zd = (*state)[1];
    const double zdd = -2.0 / tau * zd - z / (tau * tau) + k * noise;
    (*state)[1] = zd + zdd * dt_s;
    (*state)[0] = z + (*state)[1] * dt_s;
    return (*state)[0] + std::sqrt(3.0) * tau * (*state)[1];
  };
  const double lateral = second_order(&v_);
  const double vertical = second_order(&w_);
  return config_.mean_mps + Eigen::Vector3d(u_, lateral, vertical);
}

RotorDynamics::RotorDynamics(const Airframe& airframe) : airframe_(airframe) {
  // Allocation: [T, tau_x, tau_y, tau_z] = A [T_1..T_4].
  Eigen::Matrix4d a;
  for (int i = 0; i < 4; ++i) {
    const Eigen::Vector3d& r = airframe.rotor_position_m[i];
    a(0, i) = 1.0;
    a(1, i) = r.y();
    a(2, i) = -r.x();
    a(3, i) = -airframe.rotor_direction[i] * airframe.moment_constant_m;
  }
  allocation_inverse_ = a.inverse();
}

void RotorDynamics::SetSpeeds(double speed_rps) { speed_rps_.fill(speed_rps); }

void RotorDynamics::Step(const std::array<double, 4>& command_rps,
                         double dt_s) {
  for (int i = 0; i < 4; ++i) {
    const double command =
        std::clamp(command_rps[i], 0.0, airframe_.max_rotor_speed_rps);
    const double tau = command > speed_rps_[i] ? airframe_.time_constant_up_s
                                               : airframe_.time_constant_down_s;
    // Exact discretisation of the first-order lag.
    speed_rps_[i] = command + (speed_rps_[i] - command) * std::exp(-dt_s / tau);
  }
}

void RotorDynamics::ForceTorque(const Eigen::Vector3d& air_velocity_body_mps,
                                Eigen::Vector3d* force_body_n,
                                Eigen::Vector3d* torque_body_nm) const {
  Eigen::Vector3d force = Eigen::Vector3d::Zero();
  Eigen::Vector3d torque = Eigen::Vector3d::Zero();
  // Rotor drag acts on the velocity perpendicular to the rotor axis (PX4's
  // gazebo motor model): F = -c w v_perp.
  const Eigen::Vector3d v_perp(air_velocity_body_mps.x(),
                               air_velocity_body_mps.y(), 0.0);
  for (int i = 0; i < 4; ++i) {
    const double w = speed_rps_[i];
    const double thrust = airframe_.thrust_coefficient * w * w;
    const Eigen::Vector3d rotor_force =
        Eigen::Vector3d(0.0, 0.0, thrust) -
        airframe_.rotor_drag_coefficient * w * v_perp;
    force += rotor_force;
    torque += airframe_.rotor_position_m[i].cross(rotor_force);
    torque.z() -=
        airframe_.rotor_direction[i] * airframe_.moment_constant_m * thrust;
  }
  // Parasitic drag, 0.5 rho Cd A |v| v per axis.
  for (int k = 0; k < 3; ++k) {
    const double v = air_velocity_body_mps[k];
    force[k] -= 0.5 * airframe_.air_density_kgpm3 * airframe_.drag_area_m2[k] *
                std::fabs(v) * v;
  }
  *force_body_n = force;
  *torque_body_nm = torque;
}

std::array<double, 4> RotorDynamics::Mix(
    double thrust_n, const Eigen::Vector3d& torque_nm) const {
  const double max_thrust = airframe_.thrust_coefficient *
                            airframe_.max_rotor_speed_rps *
                            airframe_.max_rotor_speed_rps;
  Eigen::Vector4d wrench(thrust_n, torque_nm.x(), torque_nm.y(), torque_nm.z());
  Eigen::Vector4d thrusts = allocation_inverse_ * wrench;
  // Saturation: keep the collective thrust and roll/pitch first by scaling
  // the torque part down until every rotor fits.
  if (thrusts.minCoeff() < 0.0 || thrusts.maxCoeff() > max_thrust) {
    const Eigen::Vector4d base =
        allocation_inverse_ * Eigen::Vector4d(thrust_n, 0, 0, 0);
    const Eigen::Vector4d delta = thrusts - base;
    double scale = 1.0;
    for (int i = 0; i < 4; ++i) {
      if (delta[i] > 1e-12) {
        scale =
            std::min(scale, std::max(0.0, (max_thrust - base[i]) / delta[i]));
      } else if (delta[i] < -1e-12) {
        scale = std::min(scale, std::max(0.0, -base[i] / delta[i]));
      }
    }
    thrusts = base + scale * delta;
  }
  std::array<double, 4> speeds;
  for (int i = 0; i < 4; ++i) {
    speeds[i] = std::sqrt(std::clamp(thrusts[i], 0.0, max_thrust) /
                          airframe_.thrust_coefficient);
  }
  return speeds;
}

double RotorDynamics::BladePassHz() const {
  double sum = 0.0;
  for (double w : speed_rps_) sum += w;
  return airframe_.blades_per_rotor * sum / 4.0 / (2.0 * kPi);
}

}  // namespace lostplot::sim
