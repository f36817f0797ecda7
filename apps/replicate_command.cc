// lostplot replicate: the flights of the paper's experiment in simulation
// (issue 9): a campaign of multi-estimator flights, each estimator writing
// its own labelled stream. scripts/replicate runs the rest (consensus
// labels, calibration, evaluation, Table I).
#include <memory>

#include "commands.h"
#include "lostplot/base/number_format.h"
#ifdef LOSTPLOT_HAVE_REPLICATE
#include "lostplot/sim/multi_campaign.h"
#endif

namespace lostplot::cli {
namespace {

struct ReplicateArgs {
  std::string campaign;
  std::string output;
  int jobs = 2;
};

Status RunReplicate(const ReplicateArgs& args) {
#ifndef LOSTPLOT_HAVE_REPLICATE
  (void)args;
  return Status::Unavailable(
      "replicate: built without Ceres (the smoother); install libceres-dev");
#else
  sim::MultiCampaign campaign;
  Status status = sim::LoadMultiCampaign(args.campaign, &campaign);
  if (!status.ok()) return status;
  Info("replicate: " + campaign.name + ": " +
       std::to_string(campaign.flights.size()) + " flights, " +
       FormatNumber(campaign.TotalDuration()) + " s of flight, " +
       std::to_string(campaign.estimators.size()) + " estimators each, " +
       std::to_string(args.jobs) + " jobs");
  sim::MultiCampaignSummary summary;
  status = sim::RunMultiCampaign(campaign, args.jobs, args.output, &summary);
  if (!status.ok()) return status;
  std::string smoothers;
  for (std::size_t e = 0; e < campaign.estimators.size(); ++e) {
    if (summary.smoother_solves[e] == 0) continue;
    smoothers +=
        "; " + campaign.estimators[e] + " smoother " +
        FormatNumber(1e3 * summary.smoother_solve_cpu_s[e] /
                     summary.smoother_solves[e]) +
        " ms CPU per update (" +
        FormatNumber(1e3 * summary.smoother_solve_wall_s[e] /
                     summary.smoother_solves[e]) +
        " ms wall), " +
        FormatNumber(summary.flight_s / summary.smoother_solve_cpu_s[e]) +
        "x real time";
  }
  Info("replicate: " + FormatNumber(summary.flight_s) + " s flown in " +
       FormatNumber(summary.wall_s) + " s wall, " +
       std::to_string(summary.crashed) + " crashed, " +
       std::to_string(summary.flyaway) + " flyaways" + smoothers + " -> " +
       args.output + "/index.csv");
  return Status::Ok();
#endif
}

}  // namespace

void AddReplicateCommand(CLI::App* app, Runner* runner) {
  auto args = std::make_shared<ReplicateArgs>();
  CLI::App* command = app->add_subcommand(
      "replicate",
      "Fly a campaign of multi-estimator flights (the paper's experiment in "
      "simulation) and write one labelled stream per estimator and flight");
  command->footer(
      "CAMPAIGN: configs/campaigns/replication.yaml (sim/include/lostplot/sim/"
      "multi_campaign.h).\nOutput in DIR: streams/FFF_ESTIMATOR.csv (stream "
      "CSV with truth, label, fault)\nand index.csv. scripts/replicate runs "
      "the whole replication: these flights,\nconsensus labels, calibration, "
      "evaluation and Table I.");
  command->add_option("campaign", args->campaign, "Campaign YAML")->required();
  command->add_option("-o,--output", args->output, "Output folder")->required();
  command->add_option("-j,--jobs", args->jobs, "Worker threads")
      ->check(CLI::Range(1, 256))
      ->capture_default_str();
  command->callback([args, runner] {
    *runner = [args]() -> Status { return RunReplicate(*args); };
  });
}

}  // namespace lostplot::cli
