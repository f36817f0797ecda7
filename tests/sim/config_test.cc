#include "lostplot/sim/config.h"

#include <gtest/gtest.h>

#include "sim_test_util.h"

namespace lostplot::sim {
namespace {

using testing::SourcePath;

TEST(ConfigTest, EveryBundledScenarioLoadsAndValidates) {
  for (const char* name : {"hover", "figure8", "lawnmower", "aggressive",
                           "circle", "waypoints", "crazyflie"}) {
    ScenarioConfig scenario;
    const Status status = LoadScenario(
        SourcePath(std::string("configs/sim/") + name + ".yaml"), &scenario);
    EXPECT_TRUE(status.ok()) << status.message();
    EXPECT_EQ(scenario.name, name);
    EXPECT_FALSE(scenario.sensors.empty());
  }
}

TEST(ConfigTest, EveryBundledFaultFileLoadsAndFitsFigure8) {
  const ScenarioConfig scenario = testing::Scenario("figure8");
  std::vector<bool> seen(16, false);
  for (const std::string& name : testing::AllFaultFiles()) {
    std::vector<FaultSpec> faults;
    const Status status =
        LoadFaults(SourcePath("configs/faults/" + name + ".yaml"), &faults);
    ASSERT_TRUE(status.ok()) << status.message();
    ASSERT_FALSE(faults.empty());
    EXPECT_TRUE(CheckFaultsFit(scenario, faults).ok()) << name;
    for (const FaultSpec& f : faults) seen[static_cast<int>(f.type)] = true;
  }
  // One file per fault type.
  for (int type = 0; type < 16; ++type) {
    EXPECT_TRUE(seen[type]) << FaultTypeName(static_cast<FaultType>(type));
  }
}

TEST(ConfigTest, UnknownKeyIsAnErrorNamingKeyAndFile) {
  ScenarioConfig scenario;
  const Status status = ParseScenario(
      "schema_version: 1\nname: x\nimu:\n  rate_hz: 200\n  colour: red\n"
      "sensors:\n  - {name: vo, type: pose}\n",
      "test.yaml", ".", &scenario);
  ASSERT_FALSE(status.ok());
  EXPECT_EQ(status.code(), StatusCode::kConfigError);
  EXPECT_NE(status.message().find("test.yaml"), std::string::npos)
      << status.message();
  EXPECT_NE(status.message().find("imu.colour"), std::string::npos)
      << status.message();
  EXPECT_NE(status.message().find("line 5"), std::string::npos)
      << status.message();
}

TEST(ConfigTest, AListOrNullKeyIsAConfigErrorNotAnInternalOne) {
  for (const char* text : {"schema_version: 1\n? [x]\n: 1\nname: x\n",
                           "schema_version: 1\nname: x\nimu:\n  ~: 200\n"}) {
    ScenarioConfig scenario;
    const Status status = ParseScenario(text, "test.yaml", ".", &scenario);
    ASSERT_FALSE(status.ok()) << text;
    EXPECT_EQ(status.code(), StatusCode::kConfigError);
    EXPECT_NE(status.message().find("test.yaml: line "), std::string::npos)
        << status.message();
    EXPECT_NE(status.message().find("map keys must be plain names"),
              std::string::npos) << status.message();
  }
}

TEST(ConfigTest, OutOfRangeValueIsAnErrorNamingKeyAndValue) {
  ScenarioConfig scenario;
  const Status status = ParseScenario(
      "schema_version: 1\nname: x\noutput_rate_hz: 5000\n"
      "sensors:\n  - {name: vo, type: pose}\n",
      "test.yaml", ".", &scenario);
  ASSERT_FALSE(status.ok());
  EXPECT_NE(status.message().find("output_rate_hz"), std::string::npos)
      << status.message();
  EXPECT_NE(status.message().find("5000"), std::string::npos)
      << status.message();
}

TEST(ConfigTest, SchemaVersionIsRequired) {
  ScenarioConfig scenario;
  Status status =
      ParseScenario("name: x\nsensors:\n  - {name: vo, type: pose}\n",
                    "test.yaml", ".", &scenario);
  EXPECT_FALSE(status.ok());
  EXPECT_NE(status.message().find("schema_version"), std::string::npos);
  status = ParseScenario("schema_version: 2\nname: x\n", "test.yaml", ".",
                         &scenario);
  EXPECT_FALSE(status.ok());
  EXPECT_NE(status.message().find("unsupported value 2"), std::string::npos)
      << status.message();
}

TEST(ConfigTest, ImuRateMustDivideThePhysicsRate) {
  ScenarioConfig scenario;
  const Status status = ParseScenario(
      "schema_version: 1\nname: x\nimu: {rate_hz: 300}\nsensors:\n  - {name: "
      "vo, type: pose}\n",
      "test.yaml", ".", &scenario);
  ASSERT_FALSE(status.ok());
  EXPECT_NE(status.message().find("imu.rate_hz"), std::string::npos)
      << status.message();
}

TEST(ConfigTest, FaultErrorsNameTheKey) {
  std::vector<FaultSpec> faults;
  Status status = ParseFaults(
      "schema_version: 1\nfaults:\n  - {type: sparks, sensor: vo, start_s: 1, "
      "duration_s: 1}\n",
      "f.yaml", &faults);
  ASSERT_FALSE(status.ok());
  EXPECT_NE(status.message().find("sparks"), std::string::npos)
      << status.message();
  // A parameter of another type is an unknown key here.
  status = ParseFaults(
      "schema_version: 1\nfaults:\n  - type: drift\n    sensor: vo\n    "
      "start_s: 1\n"
      "    duration_s: 1\n    parameters: {factor: 2}\n",
      "f.yaml", &faults);
  ASSERT_FALSE(status.ok());
  EXPECT_NE(status.message().find("faults[0].parameters.factor"),
            std::string::npos)
      << status.message();
  status = ParseFaults(
      "schema_version: 1\nfaults:\n  - type: spikes\n    sensor: vo\n    "
      "start_s: 1\n"
      "    duration_s: 1\n    parameters: {probability: 1.5, magnitude: 1}\n",
      "f.yaml", &faults);
  ASSERT_FALSE(status.ok());
  EXPECT_NE(status.message().find("1.5"), std::string::npos)
      << status.message();
}

TEST(ConfigTest, FaultsMustFitTheScenario) {
  const ScenarioConfig scenario = testing::Scenario("figure8");
  FaultSpec fault;
  fault.name = "x";
  fault.type = FaultType::kDropout;
  fault.sensor = "radar";
  Status status = CheckFaultsFit(scenario, {fault});
  ASSERT_FALSE(status.ok());
  EXPECT_NE(status.message().find("radar"), std::string::npos)
      << status.message();
  fault.sensor = "imu";
  EXPECT_FALSE(CheckFaultsFit(scenario, {fault}).ok());  // no IMU dropout
  fault.type = FaultType::kImuVibration;
  EXPECT_TRUE(CheckFaultsFit(scenario, {fault}).ok());
  fault.sensor = "primary";
  EXPECT_FALSE(
      CheckFaultsFit(scenario, {fault}).ok());  // vibration is IMU only
  EXPECT_EQ(ResolveSensorName(scenario, "primary"), "vo");
}

}  // namespace
}  // namespace lostplot::sim
