// A campaign of multi-estimator flights (issue 9): configs/campaigns/
// replication.yaml. The file has `schema_version: 1`, a `name`, a
// `scenario` (a multi-estimator scenario file, multi_estimator.h, relative to
// the campaign file) and `flights`, each with a `seed`, optional
// `duration_s`, `speed_mps` and `fly_on` (overriding the scenario's: the
// estimator the controller flies on, so that a flight can fly on a healthy
// one while another's sensor fails), and `faults` (a
// list in the fault-file syntax of config.h, each naming the scenario sensor
// it hits). Flights run in parallel on std::threads; the output is
// deterministic whatever the number of jobs.
//
// Output in DIR: streams/F_E.csv per flight F (three digits) and estimator
// E, and index.csv with columns flight,seed,estimator,file,duration_s,
// outcome,rmse_mps,faulty_windows,label_windows,smoother_solves,
// smoother_ms_per_update (thread CPU time per solve; the only column that
// varies between runs; 0 for EKF estimators).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "lostplot/base/status.h"
#include "lostplot/sim/multi_estimator.h"

namespace lostplot::sim {

struct MultiFlight {
  int flight = 0;
  std::uint64_t seed = 1;
  MultiScenarioConfig config;
  std::vector<FaultSpec> faults;
};

struct MultiCampaign {
  std::string source;
  std::string name;
  // The optional top-level key `imu_columns` (default false): every stream
  // gets the IMU consistency columns (SimulationOptions::imu_columns).
  bool imu_columns = false;
  std::vector<MultiFlight> flights;
  // Estimator names, in scenario order.
  std::vector<std::string> estimators;
  // Total flight time, s.
  double TotalDuration() const;
};

// Reads a multi-estimator campaign; errors name the file and the key.
Status LoadMultiCampaign(const std::string& path, MultiCampaign* campaign);

struct MultiCampaignSummary {
  double flight_s = 0.0;
  double wall_s = 0.0;
  int crashed = 0, flyaway = 0;
  // Per estimator (campaign order): solves and solve wall time summed.
  std::vector<long> smoother_solves;
  std::vector<double> smoother_solve_wall_s;
  std::vector<double> smoother_solve_cpu_s;
};

// Runs every flight with `jobs` threads (valid [1, 256]) and writes the
// folder described above.
Status RunMultiCampaign(const MultiCampaign& campaign, int jobs,
                        const std::string& output_dir,
                        MultiCampaignSummary* summary);

}  // namespace lostplot::sim
