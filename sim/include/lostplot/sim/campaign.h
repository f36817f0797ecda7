// Campaigns: scenarios x faults x seeds (x output rates), run in parallel on
// std::threads, deterministic whatever the number of jobs.
//
// A campaign file (configs/campaigns/*.yaml) has `schema_version: 1`, a
// `name` and `groups`; each group lists `scenarios` and `faults` (paths
// relative to the campaign file; the fault `none` is a healthy run),
// `seeds`, and optionally `rates_hz` and `duration_s`. The optional
// top-level `imu_columns: true` adds the IMU consistency columns. Runs are numbered in
// group, scenario, fault, rate, seed order.
//
// Output in DIR: one stream per run under streams/, `index.csv` with
// columns run,scenario,fault,seed,file,healthy (file relative to DIR,
// healthy 1 for runs without faults) followed by rate_hz,duration_s,outcome,
// end_time_s,rmse_mps,faulty_fraction,velocity_nees,digest; and
// `summary.json` with totals. Neither holds wall times, so two campaigns with
// the same configuration are byte-identical.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "lostplot/base/status.h"
#include "lostplot/sim/config.h"
#include "lostplot/sim/simulation.h"

namespace lostplot::sim {

// One run of a campaign, fully resolved.
struct CampaignRun {
  int run = 0;
  std::string scenario_path;
  ScenarioConfig scenario;
  std::string fault_path;  // "" for a healthy run
  std::string fault_name;  // "none" or the fault file's stem
  std::vector<FaultSpec> faults;
  std::uint64_t seed = 1;
  double rate_hz = 0.0;  // output rate
  double duration_s = 0.0;
  std::string file;  // relative to the output folder
};

struct CampaignConfig {
  std::string source;
  std::string name;
  // The optional top-level key `imu_columns` (default false): every stream
  // gets the IMU consistency columns (SimulationOptions::imu_columns).
  bool imu_columns = false;
  std::vector<CampaignRun> runs;
  // Total simulated flight time, s.
  double TotalDuration() const;
};

// Reads a campaign and every scenario and fault file it names; errors name
// the file, the key and the value.
Status LoadCampaign(const std::string& path, CampaignConfig* campaign);

struct CampaignOptions {
  // Worker threads. Valid [1, 256].
  int jobs = 1;
  // Output folder; created if missing.
  std::string output_dir;
  // Called after each run with the number of runs finished so far and the
  // run's stream file; calls come one at a time (under a lock), from the
  // worker threads. May be empty. For progress lines only: it does not
  // change what is written.
  std::function<void(std::size_t done, const std::string& file)> on_run_done;
};

struct CampaignResult {
  std::vector<RunSummary> summaries;  // by run
  std::vector<std::string> digests;   // stream digests, by run
  double flight_s = 0.0;
  int crashed = 0, flyaway = 0;
  std::string campaign_digest;
};

// Runs every run of `campaign` and writes the folder described above.
Status RunCampaign(const CampaignConfig& campaign,
                   const CampaignOptions& options, CampaignResult* result);

// The building blocks of RunCampaign, for runners that place runs
// themselves (campaign shards, MPI ranks). RunCampaign is
// RunCampaignSelection over every run, then WriteCampaignIndex.

// One simulated run: its stream CSV exactly as RunCampaign writes it, the
// stream digest, and the run summary.
struct CampaignRunOutput {
  RunSummary summary;
  std::string csv;
  std::string digest;
};

// Simulates run `index` (0-based, < campaign.runs.size()) into `output`.
// Thread-safe for distinct outputs.
Status SimulateCampaignRun(const CampaignConfig& campaign, std::size_t index,
                           CampaignRunOutput* output);

// Checks the runs `selection` (0-based indexes) before anything is written:
// each index is in range and each scenario's airframe loads (LoadCampaign
// checked the rest), so that a campaign does not stop mid-way with streams
// but no index. RunCampaignSelection calls it; the MPI path calls it on rank
// 0.
Status CheckCampaignRuns(const CampaignConfig& campaign,
                         const std::vector<std::size_t>& selection);

// Runs the runs `selection` (0-based indexes) on options.jobs threads and
// writes their streams under options.output_dir; fills result->summaries and
// result->digests (sized to every run; entries not selected stay empty).
// Writes no index.
Status RunCampaignSelection(const CampaignConfig& campaign,
                            const CampaignOptions& options,
                            const std::vector<std::size_t>& selection,
                            CampaignResult* result);

// The header of index.csv (without the newline).
const char* CampaignIndexHeader();

// Appends the index.csv row of `run` (without the newline).
void AppendCampaignIndexRow(const CampaignRun& run, const RunSummary& summary,
                            const std::string& digest, std::string* index);

// The totals summary.json reports, added run by run in run order.
struct CampaignTotals {
  int runs = 0, healthy_runs = 0, crashed = 0, flyaway = 0;
  double flight_s = 0.0;  // Sum of the runs' end times, s.
  double healthy_label_windows = 0.0, healthy_faulty_windows = 0.0;
  double faulty_label_windows = 0.0, faulty_faulty_windows = 0.0;
  // Adds one run (healthy: a run without faults).
  void Add(bool healthy, const RunSummary& summary);
};

// Writes `index` (the whole index.csv text) as DIR/index.csv, then
// DIR/summary.json from `totals` and the campaign digest of DIR (which
// needs every stream the index lists to be in DIR).
Status WriteCampaignFiles(const std::string& campaign_name,
                          const std::string& index,
                          const CampaignTotals& totals,
                          const std::string& output_dir,
                          std::string* campaign_digest);

// Writes index.csv and summary.json of `output_dir` for every run of
// `campaign` from result->summaries and result->digests; sets the result's
// totals and campaign digest.
Status WriteCampaignIndex(const CampaignConfig& campaign,
                          const std::string& output_dir,
                          CampaignResult* result);

}  // namespace lostplot::sim
