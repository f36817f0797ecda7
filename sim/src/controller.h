// The position controller: geometric tracking on SE(3) (T. Lee, M. Leok,
// N. H. McClamroch, "Geometric tracking control of a quadrotor UAV on
// SE(3)", CDC 2010, eqs. 15-19) with an integral on the position error and a
// tilt limit. It flies on whatever state it is given: the EKF's estimate, as
// a real robot does, or the truth.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "lostplot/sim/config.h"
#include "lostplot/sim/dynamics.h"
#include "lostplot/sim/trajectory.h"

namespace lostplot::sim {

// The state the controller sees, world frame.
struct ControlState {
  Eigen::Vector3d position_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d velocity_mps = Eigen::Vector3d::Zero();
  Eigen::Matrix3d world_R_body = Eigen::Matrix3d::Identity();
  Eigen::Vector3d rate_body_rps = Eigen::Vector3d::Zero();
};

// The controller's output: collective thrust and body torques.
struct ControlOutput {
  double thrust_n = 0.0;
  Eigen::Vector3d torque_nm = Eigen::Vector3d::Zero();
};

class PositionController {
 public:
  PositionController(const ControllerConfig& config, const Airframe& airframe,
                     double gravity_mps2);
  // Computes the command for `reference` at `state`, advancing the integral
  // by dt_s. On the ground (phase 0 or 4) it commands zero thrust.
  ControlOutput Compute(const ReferenceState& reference,
                        const ControlState& state, double dt_s);

 private:
  ControllerConfig config_;
  Airframe airframe_;
  double gravity_mps2_;
  Eigen::Vector3d integral_ = Eigen::Vector3d::Zero();
};

}  // namespace lostplot::sim
