#include "controller.h"

#include <algorithm>
#include <cmath>

namespace lostplot::sim {
namespace {

Eigen::Vector3d Vee(const Eigen::Matrix3d& m) {
  return Eigen::Vector3d(m(2, 1), m(0, 2), m(1, 0));
}

}  // namespace

PositionController::PositionController(const ControllerConfig& config,
                                       const Airframe& airframe,
                                       double gravity_mps2)
    : config_(config), airframe_(airframe), gravity_mps2_(gravity_mps2) {}

ControlOutput PositionController::Compute(const ReferenceState& reference,
                                          const ControlState& state,
                                          double dt_s) {
  ControlOutput out;
  if (reference.phase == 0 || reference.phase == 4) {
    integral_.setZero();
    return out;
  }
  // Position loop: commanded acceleration (Lee et al. eq. 15, per unit mass)
  // with an integral, clamped against wind-up.
  const Eigen::Vector3d e_p = state.position_m - reference.position_m;
  const Eigen::Vector3d e_v = state.velocity_mps - reference.velocity_mps;
  integral_ += e_p * dt_s;
  for (int i = 0; i < 3; ++i)
    integral_[i] = std::clamp(integral_[i], -2.0, 2.0);
  Eigen::Vector3d accel =
      -config_.position_gain * e_p - config_.velocity_gain * e_v -
      config_.integral_gain * integral_ + reference.acceleration_mps2 +
      Eigen::Vector3d(0.0, 0.0, gravity_mps2_);
  // Tilt limit: keep the horizontal part within tan(max_tilt) of the
  // vertical part, and the vertical part at least 0.3 g.
  accel.z() = std::max(accel.z(), 0.3 * gravity_mps2_);
  const double horizontal = std::hypot(accel.x(), accel.y());
  const double limit = std::tan(config_.max_tilt_rad) * accel.z();
  if (horizontal > limit) {
    accel.x() *= limit / horizontal;
    accel.y() *= limit / horizontal;
  }
  const Eigen::Vector3d b3 = state.world_R_body.col(2);
  out.thrust_n = airframe_.mass_kg * accel.dot(b3);
  if (out.thrust_n < 0.0) out.thrust_n = 0.0;
  // Desired attitude (eq. 16-17): b3 along the commanded acceleration, b1
  // towards the reference yaw.
  const Eigen::Vector3d b3d = accel.normalized();
  const Eigen::Vector3d b1c(std::cos(reference.yaw_rad),
                            std::sin(reference.yaw_rad), 0.0);
  const Eigen::Vector3d b2d = b3d.cross(b1c).normalized();
  const Eigen::Vector3d b1d = b2d.cross(b3d);
  Eigen::Matrix3d rd;
  rd.col(0) = b1d;
  rd.col(1) = b2d;
  rd.col(2) = b3d;
  // Attitude loop (eq. 18-19) with zero desired rate.
  const Eigen::Matrix3d& r = state.world_R_body;
  const Eigen::Vector3d e_r =
      0.5 * Vee(rd.transpose() * r - r.transpose() * rd);
  const Eigen::Vector3d& w = state.rate_body_rps;
  const Eigen::Vector3d j = airframe_.inertia_kgm2;
  const Eigen::Vector3d angular =
      -config_.attitude_gain * e_r - config_.rate_gain * w;
  out.torque_nm = j.cwiseProduct(angular) + w.cross(j.cwiseProduct(w));
  return out;
}

}  // namespace lostplot::sim
