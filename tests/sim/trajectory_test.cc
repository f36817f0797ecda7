#include "lostplot/sim/trajectory.h"

#include <gtest/gtest.h>

#include <cmath>

namespace lostplot::sim {
namespace {

TrajectoryConfig Pattern(TrajectoryType type) {
  TrajectoryConfig c;
  c.type = type;
  c.speed_mps = 2.0;
  c.size_m = 5.0;
  c.spacing_m = 2.0;
  return c;
}

TEST(TrajectoryTest, ReferenceIsContinuousAndVelocityIsTheDerivative) {
  for (TrajectoryType type :
       {TrajectoryType::kHover, TrajectoryType::kCircle,
        TrajectoryType::kFigure8, TrajectoryType::kLawnmower,
        TrajectoryType::kWaypoints}) {
    const Trajectory trajectory(Pattern(type), 60.0, Eigen::Vector2d(1.0, 2.0),
                                5);
    const double dt = 1e-4;
    for (double t = 0.01; t < 59.9; t += 0.37) {
      const ReferenceState a = trajectory.At(t - dt), b = trajectory.At(t + dt);
      const ReferenceState mid = trajectory.At(t);
      const Eigen::Vector3d numeric = (b.position_m - a.position_m) / (2 * dt);
      EXPECT_LT((numeric - mid.velocity_mps).norm(), 1e-3)
          << "type " << static_cast<int>(type) << " t " << t;
      const Eigen::Vector3d numeric_acc =
          (b.velocity_mps - a.velocity_mps) / (2 * dt);
      // Lawnmower curvature jumps at the ends of its arcs.
      if (type != TrajectoryType::kLawnmower) {
        EXPECT_LT((numeric_acc - mid.acceleration_mps2).norm(), 2e-2)
            << "type " << static_cast<int>(type) << " t " << t;
      }
    }
  }
}

TEST(TrajectoryTest, TakesOffFromTheStartAndLandsOnTheGround) {
  const Trajectory trajectory(Pattern(TrajectoryType::kFigure8), 40.0,
                              Eigen::Vector2d(1.0, 2.0), 1);
  const ReferenceState start = trajectory.At(0.0);
  EXPECT_NEAR(start.position_m.x(), 1.0, 1e-9);
  EXPECT_NEAR(start.position_m.y(), 2.0, 1e-9);
  EXPECT_NEAR(start.position_m.z(), 0.0, 1e-9);
  EXPECT_NEAR(trajectory.At(3.0).position_m.z(), 2.0,
              1e-9);  // default altitude
  const ReferenceState end = trajectory.At(40.0);
  EXPECT_NEAR(end.position_m.z(), 0.0, 1e-9);
  EXPECT_EQ(end.phase, 4);
  EXPECT_NEAR(end.velocity_mps.norm(), 0.0, 1e-9);
}

TEST(TrajectoryTest, PatternsFlyAtTheirNominalMeanSpeed) {
  for (TrajectoryType type : {TrajectoryType::kCircle, TrajectoryType::kFigure8,
                              TrajectoryType::kLawnmower}) {
    const Trajectory trajectory(Pattern(type), 200.0, Eigen::Vector2d::Zero(),
                                1);
    double sum = 0.0;
    int n = 0;
    for (double t = 20.0; t < 180.0; t += 0.05, ++n) {
      sum += trajectory.At(t).velocity_mps.norm();
    }
    EXPECT_NEAR(sum / n, 2.0, 0.05) << static_cast<int>(type);
  }
}

TEST(TrajectoryTest, WaypointsDependOnTheSeed) {
  const Trajectory a(Pattern(TrajectoryType::kWaypoints), 60.0,
                     Eigen::Vector2d::Zero(), 1);
  const Trajectory b(Pattern(TrajectoryType::kWaypoints), 60.0,
                     Eigen::Vector2d::Zero(), 1);
  const Trajectory c(Pattern(TrajectoryType::kWaypoints), 60.0,
                     Eigen::Vector2d::Zero(), 2);
  EXPECT_EQ(a.At(20.0).position_m, b.At(20.0).position_m);
  EXPECT_GT((a.At(20.0).position_m - c.At(20.0).position_m).norm(), 1e-3);
}

}  // namespace
}  // namespace lostplot::sim
