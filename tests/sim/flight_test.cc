// The flight loop shared by RunSimulation and RunMultiEstimatorSimulation
// (sim/src/flight.h), GIVEN / WHEN / THEN.
#include "flight.h"

#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "lostplot/base/file_io.h"
#include "lostplot/sim/simulation.h"
#include "sim_test_util.h"
#include "test_util.h"

namespace lostplot::sim {
namespace {

void ExpectSameSamples(const VelocityStream& a, const VelocityStream& b) {
  EXPECT_EQ(a.t_s, b.t_s);
  EXPECT_EQ(a.vx_mps, b.vx_mps);
  EXPECT_EQ(a.vy_mps, b.vy_mps);
  EXPECT_EQ(a.vz_mps, b.vz_mps);
  EXPECT_EQ(a.vx_true_mps, b.vx_true_mps);
  EXPECT_EQ(a.vy_true_mps, b.vy_true_mps);
  EXPECT_EQ(a.vz_true_mps, b.vz_true_mps);
  EXPECT_EQ(a.label, b.label);
  EXPECT_EQ(a.fault, b.fault);
  EXPECT_EQ(a.extra_names, b.extra_names);
  EXPECT_EQ(a.extra_columns, b.extra_columns);
}

TEST(FlightTest, EachOfTwoIdenticalEstimatorsWritesRunSimulationsStream) {
  // GIVEN a figure-8 with spikes on its primary sensor, and RunSimulation's
  // stream of it
  const ScenarioConfig scenario = testing::Scenario("figure8");
  const std::vector<FaultSpec> faults = testing::Faults("spikes");
  SimulationOptions options;
  options.seed = 4;
  options.duration_s = 20.0;
  SimulationResult single;
  ASSERT_TRUE(RunSimulation(scenario, faults, options, &single).ok());
  ScenarioConfig shortened = scenario;
  shortened.duration_s = options.duration_s;
  // WHEN the loop flies it with two estimators, each RunSimulation's (an EKF
  // on every sensor, same initial-error stream, with the diagnostics)
  internal::Flight flight;
  ASSERT_TRUE(flight.Load(shortened, faults).ok());
  internal::EkfFlightEstimator first(shortened.ekf, shortened.imu,
                                     flight.gravity_mps2());
  internal::EkfFlightEstimator second(shortened.ekf, shortened.imu,
                                      flight.gravity_mps2());
  std::vector<VelocityStream> streams(2);
  std::vector<internal::FlightEstimatorSlot> slots(2);
  slots[0].estimator = &first;
  slots[1].estimator = &second;
  for (std::size_t e = 0; e < 2; ++e) {
    for (const SensorConfig& sensor : shortened.sensors)
      slots[e].sensors.push_back(sensor.name);
    slots[e].init_stream = "ekf_init";
    slots[e].output_rate_hz = shortened.output_rate_hz;
    slots[e].stream = &streams[e];
  }
  internal::FlightOptions flight_options;
  flight_options.seed = options.seed;
  flight_options.diagnostics = true;
  RunSummary summary;
  flight.Fly(flight_options, &slots, &summary);
  // THEN the flight is the same and each stream is RunSimulation's, sample
  // for sample (fault names, labels and diagnostics included)
  EXPECT_EQ(summary.outcome, single.summary.outcome);
  EXPECT_EQ(summary.physics_steps, single.summary.physics_steps);
  EXPECT_EQ(summary.tracking_rms_m, single.summary.tracking_rms_m);
  ASSERT_GT(single.stream.size(), 1000u);
  for (std::size_t e = 0; e < 2; ++e) {
    SCOPED_TRACE("estimator " + std::to_string(e));
    ExpectSameSamples(streams[e], single.stream);
    EXPECT_EQ(slots[e].velocity_rmse_mps, single.summary.velocity_rmse_mps);
    EXPECT_EQ(slots[e].state_nees_mean, single.summary.state_nees_mean);
    EXPECT_EQ(slots[e].labels.faulty, single.summary.faulty_windows);
  }
  // AND the spikes are named while they act
  std::size_t named = 0;
  for (const std::string& name : streams[0].fault) named += name == "spikes";
  EXPECT_GT(named, 0u);
}

TEST(FlightTest, WithoutDiagnosticsAStreamHasNoExtras) {
  // GIVEN the hover scenario and an EKF on its sensors
  ScenarioConfig scenario = testing::Scenario("hover");
  scenario.duration_s = 8.0;
  internal::Flight flight;
  ASSERT_TRUE(flight.Load(scenario, {}).ok());
  internal::EkfFlightEstimator ekf(scenario.ekf, scenario.imu,
                                   flight.gravity_mps2());
  VelocityStream stream;
  std::vector<internal::FlightEstimatorSlot> slots(1);
  slots[0].estimator = &ekf;
  slots[0].sensors = {scenario.sensors[0].name};
  slots[0].init_stream = "init";
  slots[0].output_rate_hz = 50.0;
  slots[0].stream = &stream;
  // WHEN it flies without the diagnostics
  RunSummary summary;
  flight.Fly(internal::FlightOptions(), &slots, &summary);
  // THEN the stream has samples at its own rate, labels and truth, but no
  // extra columns, NEES or tracking error
  EXPECT_EQ(summary.outcome, RunOutcome::kCompleted) << summary.detail;
  EXPECT_GT(stream.size(), 300u);
  EXPECT_NEAR(stream.t_s[1] - stream.t_s[0], 0.02, 1e-12);
  EXPECT_EQ(stream.label.size(), stream.size());
  EXPECT_TRUE(stream.extra_names.empty());
  EXPECT_TRUE(stream.extra_columns.empty());
  EXPECT_EQ(slots[0].state_nees_mean, 0.0);
  EXPECT_EQ(summary.tracking_rms_m, 0.0);
  EXPECT_GT(slots[0].labels.windows, 0u);
}

TEST(FlightTest, AnAirframeNotAtOneKilohertzIsAConfigErrorNamingTheFile) {
  // GIVEN the x500 model with a 2 ms timestep
  const lostplot::testing::TempDir dir;
  std::string model;
  ASSERT_TRUE(ReadFile(testing::SourcePath("models/x500.xml"), &model).ok());
  const std::string at_1khz = "timestep=\"0.001\"";
  ASSERT_NE(model.find(at_1khz), std::string::npos);
  model.replace(model.find(at_1khz), at_1khz.size(), "timestep=\"0.002\"");
  ASSERT_TRUE(WriteFileAtomically(dir.File("slow.xml"), model).ok());
  ScenarioConfig scenario = testing::Scenario("hover");
  scenario.airframe_path = dir.File("slow.xml");
  // WHEN a flight loads it
  internal::Flight flight;
  const Status status = flight.Load(scenario, {});
  // THEN it is a config error naming the file and the timestep
  EXPECT_EQ(status.code(), StatusCode::kConfigError);
  EXPECT_NE(status.message().find("slow.xml"), std::string::npos);
  EXPECT_NE(status.message().find("timestep must be 0.001 s"),
            std::string::npos)
      << status.message();
}

TEST(FlightTest, AFaultThatDoesNotFitIsReportedBeforeTheAirframeIsLoaded) {
  // GIVEN a fault on a sensor the scenario lacks, and no airframe file
  ScenarioConfig scenario = testing::Scenario("hover");
  scenario.airframe_path = "/nonexistent/airframe.xml";
  std::vector<FaultSpec> faults = testing::Faults("spikes");
  faults[0].sensor = "sonar";
  // WHEN a flight loads them
  internal::Flight flight;
  const Status status = flight.Load(scenario, faults);
  // THEN the error is the fault's
  EXPECT_FALSE(status.ok());
  EXPECT_NE(status.message().find("sensor 'sonar'"), std::string::npos)
      << status.message();
}

}  // namespace
}  // namespace lostplot::sim
