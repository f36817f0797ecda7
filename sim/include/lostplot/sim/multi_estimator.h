// One flight, several estimators (issue 9): the same MuJoCo flight and the
// same IMU feed several estimators side by side, each fusing its own
// exteroceptive sensor(s): an error-state EKF (ekf.h) or the sliding-window
// smoother (smoother.h). The controller flies on one chosen estimator; faults
// act on sensors, so a fault on one sensor degrades only the estimators that
// fuse it, as in the paper's data. Each estimator writes its own stream with
// the columns of simulation.h (t, vx,vy,vz, *_true, label, fault) at its own
// output rate; its `fault` column names only the faults acting on its own
// sensors or on the IMU, and its label is its own error against the truth.
//
// The loop is the one RunSimulation (simulation.h) runs, with the estimator
// stage repeated per estimator (sim/src/flight.h; RunSimulation is its
// one-estimator case); the physics, sensors and faults are shared.
//
// A multi-estimator scenario file is an ordinary scenario file (config.h)
// with two more top-level keys:
//   estimators:            # list, at least one
//     - name: rovio        # stream name, unique (text)
//       backend: ekf       # ekf | smoother
//       sensors: [vo]      # scenario sensor names this estimator fuses
//       output_rate_hz: 30 # its stream's rate, Hz, [1, 1000]
//   fly_on: rovio          # the estimator the controller flies on
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "lostplot/base/status.h"
#include "lostplot/detector/stream.h"
#include "lostplot/sim/config.h"
#include "lostplot/sim/simulation.h"
#include "lostplot/sim/smoother.h"

namespace lostplot::sim {

enum class EstimatorBackend { kEkf, kSmoother };

// One estimator of a multi-estimator flight.
struct EstimatorSpec {
  // Unique name, used in stream names (text, no '/').
  std::string name;
  EstimatorBackend backend = EstimatorBackend::kEkf;
  // Names of the scenario sensors it fuses (at least one).
  std::vector<std::string> sensors;
  // Output rate of its stream, Hz. Valid [1, 1000].
  double output_rate_hz = 100.0;
  // Smoother tuning (backend smoother only).
  SmootherConfig smoother;
};

struct MultiScenarioConfig {
  ScenarioConfig scenario;
  std::vector<EstimatorSpec> estimators;
  // Index into `estimators` of the one the controller flies on.
  int fly_on = 0;

  // Returns an error naming the first invalid field.
  Status Validate() const;
};

// Parses a multi-estimator scenario file (the keys above plus every key of
// a scenario file).
Status LoadMultiScenario(const std::string& path, MultiScenarioConfig* config);
Status ParseMultiScenario(const std::string& text, const std::string& source,
                          const std::string& base_dir,
                          MultiScenarioConfig* config);

// What one estimator did in a flight.
struct EstimatorSummary {
  std::string name;
  std::size_t samples = 0;
  double velocity_rmse_mps = 0.0;
  std::size_t label_windows = 0, faulty_windows = 0;
  // Smoother only: keyframes, solves and their wall time.
  SmootherStats smoother;
};

struct MultiSimulationResult {
  // One stream per estimator, in the order of MultiScenarioConfig::estimators.
  std::vector<VelocityStream> streams;
  std::vector<EstimatorSummary> estimators;
  // Outcome, end time, physics steps and total wall time of the flight (the
  // per-estimator fields of RunSummary are left at zero).
  RunSummary summary;
};

// Runs one flight with every estimator. `options.output_rate_hz` is ignored
// (each estimator has its own rate); `options.duration_s` overrides the
// scenario's when positive. Deterministic in the configuration and seed.
Status RunMultiEstimatorSimulation(const MultiScenarioConfig& config,
                                   const std::vector<FaultSpec>& faults,
                                   const SimulationOptions& options,
                                   MultiSimulationResult* result);

}  // namespace lostplot::sim
