// lostplot campaign: scenarios x faults x seeds, run in parallel, one stream
// per run plus index.csv and summary.json.
#include <chrono>
#include <cmath>
#include <memory>

#include "commands.h"
#include "progress.h"
#include "distributed.h"
#include "lostplot/base/number_format.h"
#include "lostplot/sim/campaign.h"

namespace lostplot::cli {
namespace {

struct CampaignArgs {
  std::string config;
  int jobs = 1;
  std::string output_dir;
  std::string shard;
};

Status RunCampaignCommand(const CampaignArgs& args) {
  sim::CampaignConfig campaign;
  Status status = sim::LoadCampaign(args.config, &campaign);
  if (!status.ok()) return status;
  // A shard, or MPI ranks: apps/distributed.h.
  if (UseDistributedPath(args.shard)) {
    return RunCampaignDistributed(campaign, args.jobs, args.output_dir,
                                  args.shard);
  }
  Info("campaign " + campaign.name + ": " +
       std::to_string(campaign.runs.size()) + " runs, " +
       FormatNumber(campaign.TotalDuration()) + " s of flight, " +
       std::to_string(args.jobs) + " jobs");
  sim::CampaignOptions options;
  options.jobs = args.jobs;
  options.output_dir = args.output_dir;
  // Runs done, on a terminal (apps/progress.h).
  Progress progress("campaign", static_cast<double>(campaign.runs.size()),
                    "runs");
  options.on_run_done = [&progress](std::size_t done, const std::string& file) {
    progress.Update(static_cast<double>(done), file);
  };
  sim::CampaignResult result;
  const auto start = std::chrono::steady_clock::now();
  status = sim::RunCampaign(campaign, options, &result);
  progress.Finish();
  if (!status.ok()) return status;
  const double wall_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start)
          .count();
  for (std::size_t i = 0; i < campaign.runs.size(); ++i) {
    const sim::RunSummary& s = result.summaries[i];
    Detail("run " + std::to_string(campaign.runs[i].run) + " " +
           campaign.runs[i].file + ": " + sim::RunOutcomeName(s.outcome) +
           ", RMSE " + FormatNumber(s.velocity_rmse_mps) +
           " m/s, faulty windows " + std::to_string(s.faulty_windows) + "/" +
           std::to_string(s.label_windows));
    if (s.mujoco_warnings > 0) {
      Warning("run " + std::to_string(campaign.runs[i].run) +
              ": MuJoCo raised " + std::to_string(s.mujoco_warnings) +
              " warnings");
    }
  }
  Info("campaign " + campaign.name + ": " + FormatNumber(result.flight_s) +
       " s of flight in " + FormatNumber(std::round(wall_s * 100) / 100) +
       " s (" + FormatNumber(std::round(result.flight_s / wall_s)) +
       "x real time), " + std::to_string(result.crashed) + " crashed, " +
       std::to_string(result.flyaway) + " flyaways, digest " +
       result.campaign_digest + " -> " + args.output_dir + "/index.csv");
  return Status::Ok();
}

}  // namespace

void AddCampaignCommand(CLI::App* app, Runner* runner) {
  auto args = std::make_shared<CampaignArgs>();
  CLI::App* command = app->add_subcommand(
      "campaign",
      "Run a simulation campaign (scenarios x faults x seeds) in parallel");
  command->footer(
      "Writes DIR/streams/*.csv (one stream per run), DIR/index.csv with "
      "columns\n"
      "run,scenario,fault,seed,file,healthy (file relative to DIR, healthy 1 "
      "for\n"
      "runs without faults) then "
      "rate_hz,duration_s,outcome,end_time_s,rmse_mps,\n"
      "faulty_fraction,velocity_nees,digest, and DIR/summary.json. The output "
      "does\n"
      "not depend on --jobs.");
  command
      ->add_option("--config", args->config,
                   "Campaign YAML (configs/campaigns/NAME.yaml)")
      ->required();
  command->add_option("--jobs", args->jobs, "Parallel runs")
      ->check(CLI::Range(1, 256))
      ->capture_default_str();
  command->add_option("-o,--output", args->output_dir, "Output folder")
      ->required();
  command->add_option("--shard", args->shard,
                      "Run only shard I/N (0 <= I < N): runs I, I+N, ...; "
                      "merge the shards' indexes with lostplot merge");
  command->callback([args, runner] {
    *runner = [args]() -> Status { return RunCampaignCommand(*args); };
  });
}

}  // namespace lostplot::cli
