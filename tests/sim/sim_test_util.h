// Helpers shared by the simulation tests: bundled config paths and a
// scenario loader that fails the test on error.
#pragma once

#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "lostplot/sim/config.h"

namespace lostplot::sim::testing {

inline std::string SourcePath(const std::string& relative) {
  return std::string(LOSTPLOT_SOURCE_DIR) + "/" + relative;
}

inline ScenarioConfig Scenario(const std::string& name) {
  ScenarioConfig scenario;
  const Status status =
      LoadScenario(SourcePath("configs/sim/" + name + ".yaml"), &scenario);
  EXPECT_TRUE(status.ok()) << status.message();
  return scenario;
}

inline std::vector<FaultSpec> Faults(const std::string& name) {
  std::vector<FaultSpec> faults;
  const Status status =
      LoadFaults(SourcePath("configs/faults/" + name + ".yaml"), &faults);
  EXPECT_TRUE(status.ok()) << status.message();
  return faults;
}

// Every bundled fault file, one per fault type (degeneracy twice: frozen and
// wrong).
inline const std::vector<std::string>& AllFaultFiles() {
  static const std::vector<std::string> names = {
      "noise_inflation", "heavy_tailed_noise",
      "uniform_garbage", "spikes",
      "bias_step",       "drift",
      "scale",           "stuck",
      "dropout",         "delay",
      "time_offset",     "intermittent",
      "imu_vibration",   "imu_bias_step",
      "degeneracy",      "degeneracy_wrong",
      "moving_reference"};
  return names;
}

}  // namespace lostplot::sim::testing
