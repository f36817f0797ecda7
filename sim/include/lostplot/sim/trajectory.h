// Reference trajectories: take-off, a pattern, landing.
//
// A pattern is a path p(phi) in the world frame (x east, y north, z up) with
// analytic first and second derivatives, travelled with a smooth rate
// phi_dot(t) that ramps from 0 to its nominal value over ramp_s and back to 0
// before landing, so the reference position, velocity and acceleration are
// continuous. Take-off rises from the ground below the path's start with a
// quintic (minimum-jerk) profile; landing descends the same way.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "lostplot/sim/config.h"

namespace lostplot::sim {

// The reference at one instant, world frame.
struct ReferenceState {
  Eigen::Vector3d position_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d velocity_mps = Eigen::Vector3d::Zero();
  Eigen::Vector3d acceleration_mps2 = Eigen::Vector3d::Zero();
  double yaw_rad = 0.0;
  // 0 on the ground before take-off, 1 take-off, 2 pattern, 3 landing,
  // 4 landed.
  int phase = 0;
};

class Trajectory {
 public:
  // Builds the reference for `config` over `duration_s` (take-off and
  // landing included). `start_xy_m` is where the vehicle stands; `seed`
  // draws the random waypoints. The configuration must be valid.
  Trajectory(const TrajectoryConfig& config, double duration_s,
             const Eigen::Vector2d& start_xy_m, std::uint64_t seed);

  // The reference at time t_s (s since the run's start). Allocates nothing.
  ReferenceState At(double t_s) const;

  // The pattern's path and its derivatives at phi (exposed for tests).
  void Path(double phi, Eigen::Vector3d* p, Eigen::Vector3d* dp,
            Eigen::Vector3d* ddp) const;

  // The nominal path rate, 1/s (d phi / dt at full speed).
  double nominal_rate() const { return rate_; }
  // Start of the pattern (after take-off) and of landing, s.
  double pattern_start_s() const { return pattern_start_s_; }
  double landing_start_s() const { return landing_start_s_; }

 private:
  // phi and its first two time derivatives at pattern time tau.
  void Phase(double tau, double* phi, double* phi_dot, double* phi_ddot) const;

  TrajectoryConfig config_;
  double duration_s_;
  double rate_ = 0.0;
  double pattern_start_s_ = 0.0;
  double landing_start_s_ = 0.0;
  double pattern_length_s_ = 0.0;
  double phi_end_ = 0.0;
  Eigen::Vector3d offset_m_ = Eigen::Vector3d::Zero();
  // Random waypoints (Catmull-Rom control points), world frame.
  std::vector<Eigen::Vector3d> points_;
  // Lawnmower: straight and arc pieces of the closed path, arc-length
  // parametrised, and their total length.
  struct Piece {
    bool arc = false;
    Eigen::Vector2d a = Eigen::Vector2d::Zero();    // start or centre
    Eigen::Vector2d dir = Eigen::Vector2d::Zero();  // straight: direction
    double radius = 0.0, angle0 = 0.0, sign = 1.0, length = 0.0;
  };
  static std::vector<Piece> LawnmowerPieces(double length_m, double spacing_m,
                                            int lines);
  std::vector<Piece> pieces_;
  double lawnmower_length_m_ = 0.0;
};

}  // namespace lostplot::sim
