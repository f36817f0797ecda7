// Tests of flights with several estimators side by side (issue 9).
#include "lostplot/sim/multi_estimator.h"

#include <gtest/gtest.h>

#include <string>

#include "lostplot/base/file_io.h"
#include "sim_test_util.h"

namespace lostplot::sim {
namespace {

using testing::SourcePath;

MultiScenarioConfig ThreeEstimators() {
  MultiScenarioConfig config;
  const Status status = LoadMultiScenario(
      SourcePath("configs/sim/three_estimators.yaml"), &config);
  EXPECT_TRUE(status.ok()) << status.message();
  return config;
}

FaultSpec NoiseOn(const std::string& sensor) {
  FaultSpec f;
  f.name = "noise_" + sensor;
  f.type = FaultType::kNoiseInflation;
  f.sensor = sensor;
  f.start_s = 8.0;
  f.duration_s = 5.0;
  f.factor = 40.0;
  return f;
}

TEST(MultiEstimatorConfigTest, ReadsTheBundledScenario) {
  const MultiScenarioConfig config = ThreeEstimators();
  ASSERT_EQ(config.estimators.size(), 3u);
  EXPECT_EQ(config.estimators[0].backend, EstimatorBackend::kEkf);
  EXPECT_EQ(config.estimators[1].backend, EstimatorBackend::kSmoother);
  EXPECT_EQ(config.estimators[1].sensors[0], "lidar");
  EXPECT_EQ(config.fly_on, 1);
  EXPECT_DOUBLE_EQ(config.estimators[2].output_rate_hz, 200.0);
}

TEST(MultiEstimatorConfigTest, RejectsUnknownSensorsKeysAndPilots) {
  std::string text;
  ASSERT_TRUE(
      ReadFile(SourcePath("configs/sim/three_estimators.yaml"), &text).ok());
  MultiScenarioConfig config;
  auto replaced = [&](const std::string& from, const std::string& to) {
    std::string t = text;
    t.replace(t.find(from), from.size(), to);
    return t;
  };
  EXPECT_FALSE(ParseMultiScenario(replaced("sensors: [vo]", "sensors: [sonar]"),
                                  "x.yaml", SourcePath("configs/sim"), &config)
                   .ok());
  EXPECT_FALSE(ParseMultiScenario(replaced("fly_on: dlio", "fly_on: nobody"),
                                  "x.yaml", SourcePath("configs/sim"), &config)
                   .ok());
  EXPECT_FALSE(ParseMultiScenario(replaced("backend: ekf", "backend: particle"),
                                  "x.yaml", SourcePath("configs/sim"), &config)
                   .ok());
  const Status status =
      ParseMultiScenario(replaced("max_iterations: 3", "max_iters: 3"),
                         "x.yaml", SourcePath("configs/sim"), &config);
  EXPECT_FALSE(status.ok());
  EXPECT_NE(status.message().find("max_iters"), std::string::npos);
}

TEST(MultiEstimatorTest, AFaultOnOneSensorDegradesOnlyItsEstimator) {
  // GIVEN the three-estimator flight and a noise fault on the radar only
  const MultiScenarioConfig config = ThreeEstimators();
  const std::vector<FaultSpec> faults = {NoiseOn("radar")};
  SimulationOptions options;
  options.seed = 5;
  options.duration_s = 20.0;
  // WHEN it flies
  MultiSimulationResult result;
  const Status status =
      RunMultiEstimatorSimulation(config, faults, options, &result);
  ASSERT_TRUE(status.ok()) << status.message();
  ASSERT_EQ(result.summary.outcome, RunOutcome::kCompleted)
      << result.summary.detail;
  // THEN each estimator wrote its own stream at its own rate
  ASSERT_EQ(result.streams.size(), 3u);
  const double rates[3] = {30.0, 100.0, 200.0};
  for (int e = 0; e < 3; ++e) {
    EXPECT_NEAR(static_cast<double>(result.streams[e].size()), 20.0 * rates[e],
                rates[e] * 0.6)
        << result.estimators[e].name;
    EXPECT_EQ(result.streams[e].label.size(), result.streams[e].size());
  }
  // AND only the radar estimator has faulty windows and the fault column
  EXPECT_EQ(result.estimators[0].faulty_windows, 0u);
  EXPECT_EQ(result.estimators[1].faulty_windows, 0u);
  EXPECT_GT(result.estimators[2].faulty_windows, 5u);
  auto has_fault = [](const VelocityStream& s) {
    for (const std::string& f : s.fault)
      if (!f.empty()) return true;
    return false;
  };
  EXPECT_FALSE(has_fault(result.streams[0]));
  EXPECT_FALSE(has_fault(result.streams[1]));
  EXPECT_TRUE(has_fault(result.streams[2]));
  // AND the healthy estimators are accurate, the smoothers really solved
  EXPECT_LT(result.estimators[0].velocity_rmse_mps, 0.1);
  EXPECT_LT(result.estimators[1].velocity_rmse_mps, 0.1);
  EXPECT_GT(result.estimators[1].smoother.solves, 150);
  EXPECT_GT(result.estimators[2].smoother.solves, 300);
}

TEST(MultiEstimatorTest, SameSeedSameStreams) {
  // GIVEN the same configuration and seed twice
  const MultiScenarioConfig config = ThreeEstimators();
  SimulationOptions options;
  options.seed = 9;
  options.duration_s = 10.0;
  MultiSimulationResult a, b;
  // WHEN both fly
  ASSERT_TRUE(RunMultiEstimatorSimulation(config, {}, options, &a).ok());
  ASSERT_TRUE(RunMultiEstimatorSimulation(config, {}, options, &b).ok());
  // THEN every stream is identical
  for (int e = 0; e < 3; ++e) {
    EXPECT_EQ(a.streams[e].vx_mps, b.streams[e].vx_mps);
    EXPECT_EQ(a.streams[e].vz_mps, b.streams[e].vz_mps);
  }
}

}  // namespace
}  // namespace lostplot::sim
