// Whole flights, GIVEN / WHEN / THEN.
#include "lostplot/sim/simulation.h"

#include <gtest/gtest.h>

#include <cmath>
#include <thread>

#include "lostplot/sim/digest.h"
#include "sim_test_util.h"

namespace lostplot::sim {
namespace {

SimulationResult Fly(const ScenarioConfig& scenario,
                     const std::vector<FaultSpec>& faults,
                     std::uint64_t seed = 1, double duration_s = 0.0) {
  SimulationOptions options;
  options.seed = seed;
  options.duration_s = duration_s;
  SimulationResult result;
  const Status status = RunSimulation(scenario, faults, options, &result);
  EXPECT_TRUE(status.ok()) << status.message();
  return result;
}

TEST(SimulationTest, HoverHoldsPosition) {
  // GIVEN the hover scenario (wind 0.5 m/s with turbulence)
  const ScenarioConfig scenario = testing::Scenario("hover");
  // WHEN it is flown on the EKF's estimate
  const SimulationResult r = Fly(scenario, {});
  // THEN it completes, holds its position within 0.15 m RMS, with a small
  // velocity error and no MuJoCo warning
  EXPECT_EQ(r.summary.outcome, RunOutcome::kCompleted) << r.summary.detail;
  EXPECT_LT(r.summary.tracking_rms_m, 0.15);
  EXPECT_LT(r.summary.velocity_rmse_mps, 0.05);
  EXPECT_EQ(r.summary.mujoco_warnings, 0);
  EXPECT_EQ(r.summary.faulty_windows, 0u);
  // AND the vehicle stands still in hover: true speed under 0.3 m/s there
  for (std::size_t i = 0; i < r.stream.size(); ++i) {
    if (r.stream.t_s[i] < 8.0 || r.stream.t_s[i] > 22.0) continue;
    const double speed =
        std::hypot(r.stream.vx_true_mps[i], r.stream.vy_true_mps[i]);
    ASSERT_LT(speed, 0.3) << "t = " << r.stream.t_s[i];
  }
}

TEST(SimulationTest, HealthyFigure8MeetsTheAccuracyTargets) {
  // GIVEN the healthy figure-8 (2 m/s mean, wind and turbulence)
  const ScenarioConfig scenario = testing::Scenario("figure8");
  // WHEN it is flown for its 60 s
  const SimulationResult r = Fly(scenario, {});
  // THEN the EKF velocity RMSE is under 0.1 m/s, fewer than 1 % of the label
  // windows are faulty and the NEES is consistent (3 dof: mean near 3; 15
  // dof: near 15)
  EXPECT_EQ(r.summary.outcome, RunOutcome::kCompleted);
  EXPECT_LT(r.summary.velocity_rmse_mps, 0.1);
  EXPECT_LT(r.summary.faulty_fraction(), 0.01);
  EXPECT_GT(r.summary.velocity_nees_mean, 1.5);
  EXPECT_LT(r.summary.velocity_nees_mean, 6.0);
  EXPECT_GT(r.summary.state_nees_mean, 7.5);
  EXPECT_LT(r.summary.state_nees_mean, 30.0);
  EXPECT_EQ(r.summary.mujoco_warnings, 0);
  // AND the stream has 100 Hz samples with truth, labels, fault, variance
  // and NIS columns
  const VelocityStream& s = r.stream;
  EXPECT_EQ(s.size(), 6000u);
  EXPECT_NEAR(s.t_s[1] - s.t_s[0], 0.01, 1e-12);
  ASSERT_TRUE(s.has_truth() && s.has_label() && s.has_fault());
  for (const char* name :
       {kVarVxColumn, kVarVyColumn, kVarVzColumn, kNisColumn, kNisDofColumn}) {
    ASSERT_NE(s.FindExtra(name), nullptr) << name;
  }
  const std::vector<double>& var_vx = *s.FindExtra(kVarVxColumn);
  const std::vector<double>& dof = *s.FindExtra(kNisDofColumn);
  for (std::size_t i = 100; i < s.size(); ++i) {
    ASSERT_GT(var_vx[i], 0.0);
    ASSERT_LT(var_vx[i], 0.01);
    ASSERT_EQ(dof[i], 6.0);  // pose updates
    ASSERT_EQ(s.fault[i], "");
  }
}

TEST(SimulationTest, SameSeedIsByteIdenticalOtherSeedDiffers) {
  // GIVEN the figure-8 with spikes
  const ScenarioConfig scenario = testing::Scenario("figure8");
  const std::vector<FaultSpec> faults = testing::Faults("spikes");
  // WHEN flown twice with seed 5 (once on another thread) and once with 6
  const std::string a = StreamDigest(Fly(scenario, faults, 5, 30.0).stream);
  std::string b;
  std::thread([&] {
    b = StreamDigest(Fly(scenario, faults, 5, 30.0).stream);
  }).join();
  const std::string c = StreamDigest(Fly(scenario, faults, 6, 30.0).stream);
  // THEN the first two are byte-identical and the third differs
  EXPECT_EQ(a, b);
  EXPECT_NE(a, c);
}

TEST(SimulationTest, FlyawayEndsTheRunCleanlyAndIsRecorded) {
  // GIVEN a scenario with a 1 m flyaway limit and a 5 m pose bias step
  ScenarioConfig scenario = testing::Scenario("figure8");
  scenario.flyaway_distance_m = 1.0;
  FaultSpec jump;
  jump.name = "jump";
  jump.type = FaultType::kBiasStep;
  jump.sensor = "vo";
  jump.start_s = 10.0;
  jump.duration_s = 20.0;
  jump.vector = Eigen::Vector3d(5.0, 0.0, 0.0);
  // WHEN flown on the estimate
  const SimulationResult r = Fly(scenario, {jump}, 1, 30.0);
  // THEN the run ends early as a flyaway, and the stream says so
  EXPECT_EQ(r.summary.outcome, RunOutcome::kFlyaway);
  EXPECT_LT(r.summary.end_time_s, 15.0);
  EXPECT_GT(r.summary.end_time_s, 10.0);
  EXPECT_NEAR(r.stream.t_s.back(), r.summary.end_time_s, 0.02);
  bool recorded = false;
  for (const std::string& c : r.stream.comments) {
    recorded = recorded || c.find("outcome: flyaway") != std::string::npos;
  }
  EXPECT_TRUE(recorded);
}

TEST(SimulationTest, FlyingOnTruthIgnoresTheEstimatorsFaults) {
  // GIVEN the figure-8 with a slow pose drift
  ScenarioConfig scenario = testing::Scenario("figure8");
  const std::vector<FaultSpec> drift = testing::Faults("drift");
  // WHEN flown on the estimate and on the truth
  const SimulationResult on_estimate = Fly(scenario, drift, 1, 30.0);
  scenario.controller.fly_on_truth = true;
  const SimulationResult on_truth = Fly(scenario, drift, 1, 30.0);
  // THEN the drift moves the vehicle only when it flies on the estimate,
  // while the estimate is as wrong in both
  EXPECT_GT(on_estimate.summary.tracking_rms_m,
            2.0 * on_truth.summary.tracking_rms_m);
  EXPECT_GT(on_truth.summary.faulty_windows, 20u);
}

TEST(SimulationTest, OutputRateAndSmallAirframe) {
  // GIVEN the Crazyflie scenario at a 30 Hz output rate
  const ScenarioConfig scenario = testing::Scenario("crazyflie");
  SimulationOptions options;
  options.output_rate_hz = 30.0;
  SimulationResult r;
  ASSERT_TRUE(RunSimulation(scenario, {}, options, &r).ok());
  // THEN it flies its circle healthily at 30 samples per second
  EXPECT_EQ(r.summary.outcome, RunOutcome::kCompleted);
  EXPECT_NEAR(static_cast<double>(r.stream.size()), 30.0 * scenario.duration_s,
              2.0);
  EXPECT_LT(r.summary.velocity_rmse_mps, 0.1);
  EXPECT_LT(r.summary.tracking_rms_m, 0.2);
  EXPECT_EQ(r.summary.mujoco_warnings, 0);
}

TEST(SimulationTest, EveryScenarioCompletesHealthy) {
  for (const char* name : {"lawnmower", "aggressive", "circle", "waypoints"}) {
    // GIVEN a bundled scenario WHEN flown for 30 s healthy
    const SimulationResult r = Fly(testing::Scenario(name), {}, 3, 30.0);
    // THEN it completes with a small error and no MuJoCo warning
    EXPECT_EQ(r.summary.outcome, RunOutcome::kCompleted)
        << name << ": " << r.summary.detail;
    EXPECT_LT(r.summary.velocity_rmse_mps, 0.1) << name;
    EXPECT_LT(r.summary.faulty_fraction(), 0.01) << name;
    EXPECT_EQ(r.summary.mujoco_warnings, 0) << name;
  }
}

TEST(SimulationTest, BadAirframeIsAnError) {
  ScenarioConfig scenario = testing::Scenario("hover");
  scenario.airframe_path = "/nonexistent/airframe.xml";
  SimulationResult r;
  const Status status = RunSimulation(scenario, {}, SimulationOptions(), &r);
  EXPECT_FALSE(status.ok());
  EXPECT_NE(status.message().find("/nonexistent/airframe.xml"),
            std::string::npos);
}

}  // namespace
}  // namespace lostplot::sim
