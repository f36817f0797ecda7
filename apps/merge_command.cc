// lostplot merge: calibration statistics (calibrate --stats-out) into one
// config or one statistics file, or campaign shard indexes (campaign
// --shard) into the campaign's index.csv and summary.json.
#include <memory>
#include <string>
#include <vector>

#include "commands.h"
#include "distributed.h"
#include "lostplot/calib/calibration_stats.h"
#include "lostplot/calib/stats_inputs.h"
#include "lostplot/detector/detector_config.h"
#include "lostplot/base/file_io.h"
#include "lostplot/base/number_format.h"
#include "lostplot/sim/campaign_shard.h"

namespace lostplot::cli {
namespace {

struct MergeArgs {
  std::vector<std::string> parts;
  std::string output;
  std::string stats_out;
  std::string name;
  std::string cutoff = "detectable";
  double fp_rate = 0.015;
  std::string threshold_pooling = "next-flight";
  std::string extrapolated_threshold = "scaled";
};

Status MergeCampaign(const MergeArgs& args) {
  const std::string::size_type slash = args.output.find_last_of('/');
  const std::string dir =
      slash == std::string::npos ? "." : args.output.substr(0, slash);
  const std::string base =
      slash == std::string::npos ? args.output : args.output.substr(slash + 1);
  if (base != "index.csv") {
    return Status::Invalid(
        "merge of campaign shards: -o must name DIR/index.csv "
        "(summary.json is written beside it), got '" +
        args.output + "'");
  }
  Status status = CheckOutputPaths(
      Named("input", args.parts),
      {{"-o", args.output}, {"summary.json", dir + "/summary.json"}});
  if (!status.ok()) return status;
  sim::ShardMergeSummary summary;
  status = sim::MergeCampaignShards(args.parts, dir, &summary);
  if (!status.ok()) return status;
  Info("merge: campaign " + summary.campaign_name + ", " +
       std::to_string(summary.shards) + " shards, " +
       std::to_string(summary.runs) + " runs, digest " +
       summary.campaign_digest + " -> " + args.output);
  return Status::Ok();
}

// The config's imu block from the statistics' IMU block (calib/imu_stats.h)
// when every input was scored by the IMU channel; otherwise the channel
// stays off and a note says why.
Status MergeImuBlock(const calib::CalibrationStats& merged, DetectorConfig* config) {
  const calib::ImuStats* imu = merged.imu();
  if (imu == nullptr || imu->inputs() == 0) return Status::Ok();  // velocity only
  if (imu->inputs() < static_cast<std::int64_t>(merged.inputs().size())) {
    Info("merge: the IMU channel is off (" + std::to_string(imu->inputs()) + " of the " +
         std::to_string(merged.inputs().size()) + " inputs have IMU columns)");
    return Status::Ok();
  }
  calib::ImuStatsSummary summary;
  LOSTPLOT_RETURN_IF_ERROR(calib::ImuSpecFromStats(merged, *config, &config->imu, &summary));
  Info("merge: imu channel: " + std::to_string(summary.windows) +
       " healthy windows, threshold " + FormatNumber(config->imu.threshold) + ", joint " +
       FormatNumber(config->imu.joint_threshold) +
       " (union of the channels' ratios; medians within " +
       FormatNumber(summary.median_error_bound * 100.0) + " %, thresholds within " +
       FormatNumber(summary.threshold_error_bound * 100.0) + " % of an exact calibration's)");
  return Status::Ok();
}

Status MergeStats(const MergeArgs& args) {
  if (args.output.empty() && args.stats_out.empty()) {
    return Status::Invalid(
        "merge: give -o CONFIG.yaml and/or --stats-out FILE");
  }
  Status status = CheckOutputPaths(
      Named("input", args.parts),
      {{"-o", args.output}, {"--stats-out", args.stats_out}});
  if (!status.ok()) return status;
  std::unique_ptr<calib::CalibrationStats> merged;
  status = calib::MergeStatsFiles(args.parts, &merged);
  if (!status.ok()) return status;
  const std::string stats_text =
      args.stats_out.empty() ? std::string() : merged->Format();
  if (args.output.empty()) return WriteOutput(args.stats_out, stats_text);
  calib::CalibratorOptions options;
  options.estimator = args.name;
  options.bin_width_mps = merged->geometry().bin_width_mps;
  options.fp_rate = args.fp_rate;
  options.tool_version = LOSTPLOT_VERSION;
  options.created_utc = UtcNowText();
  status = ParseCutoffSpec(args.cutoff, &options.cutoff);
  if (!status.ok()) return status;
  status = ParseThresholdOptions(args.threshold_pooling, args.extrapolated_threshold, &options);
  if (!status.ok()) return status;
  status = options.Validate();
  if (!status.ok()) return status;
  DetectorConfig config;
  calib::StatsConfigSummary summary;
  status = merged->ToConfig(options, &config, &summary);
  if (!status.ok()) return status;
  if (!summary.pooling_note.empty()) Warning("merge: " + FlagWording(summary.pooling_note));
  status = MergeImuBlock(*merged, &config);
  if (!status.ok()) return status;
  status = config.Validate();
  if (!status.ok()) return status;
  // Both outputs whole, or neither replaced.
  const std::string config_text = FormatDetectorConfig(config);
  status = WriteOutputs(
      {{args.stats_out, stats_text}, {args.output, config_text}});
  if (!status.ok()) return status;
  Info("merge: " + std::to_string(args.parts.size()) + " statistics, " +
       std::to_string(merged->inputs().size()) + " inputs, " +
       std::to_string(summary.windows) + " healthy windows, " +
       FormatNumber(merged->flight_time_s()) + " s of flight; threshold " +
       FormatNumber(config.threshold_m2_s2) + " (m/s)^2 within " +
       FormatNumber(summary.threshold_error_bound * 100.0) +
       " % of an exact calibration, " +
       std::to_string(summary.marginal_cutoff_bins) +
       " marginal cut-off bins, " +
       std::to_string(summary.out_of_range_quantiles) +
       " quantiles outside the histogram");
  if (config.cutoff.rule == CutoffRule::kDetectable && summary.detectable.bin >= 0) {
    Info("merge: detectable cut-off " + FormatNumber(config.bins.front().cutoff_hz) +
         " Hz chosen by " +
         (summary.detectable.per_flight
              ? "the per-flight minimax regret over " +
                    std::to_string(summary.detectable.flights) + " flights"
              : std::string("the envelope rule")));
  }
  return Status::Ok();
}

Status RunMerge(const MergeArgs& args) {
  std::string first;
  Status status = ReadFile(args.parts.front(), &first);
  if (!status.ok()) return Status::Input(status.message());
  if (sim::LooksLikeShardIndex(first)) return MergeCampaign(args);
  if (calib::LooksLikeStats(first)) return MergeStats(args);
  return Status::Input(args.parts.front() +
                       ": neither calibration statistics (calibrate "
                       "--stats-out) nor a campaign shard index (campaign "
                       "--shard)");
}

}  // namespace

void AddMergeCommand(CLI::App* app, Runner* runner) {
  auto args = std::make_shared<MergeArgs>();
  CLI::App* command = app->add_subcommand(
      "merge", "Merge calibration statistics or campaign shard indexes");
  command->footer(
      "Calibration statistics (calibrate --stats-out PART):\n"
      "  lostplot merge PART... -o CONFIG.yaml [--stats-out ALL]\n"
      "  counts add exactly: the result equals one process over every input;\n"
      "  the config's thresholds lie within 10^(0.5/100) - 1 (1.16 %) of an\n"
      "  exact `calibrate`, its cut-offs equal (marginal bins only with another\n"
      "  histogram or a per-bin rule).\n"
      "Campaign shards (campaign --shard I/N -o DIR):\n"
      "  lostplot merge DIR/index.shard-*-of-N.csv -o DIR/index.csv\n"
      "  writes index.csv and summary.json byte-identical to one process; the\n"
      "  streams must be in DIR.");
  command
      ->add_option("parts", args->parts,
                   "Statistics files or shard indexes (all of one kind)")
      ->required();
  command->add_option("-o,--output", args->output,
                      "Config YAML, or DIR/index.csv for campaign shards");
  command->add_option("--stats-out", args->stats_out,
                      "Also write the merged statistics");
  command->add_option("--name", args->name, "Estimator name to record");
  command
      ->add_option("--cutoff", args->cutoff,
                   "detectable | detectable-envelope | relative[:FRACTION] | absolute[:POWER] | fixed:HZ")
      ->capture_default_str();
  command
      ->add_option("--threshold-pooling", args->threshold_pooling,
                   "next-flight | windows (the paper) | flights")
      ->capture_default_str();
  command
      ->add_option("--extrapolated-threshold", args->extrapolated_threshold,
                   "scaled (x speed^2 beyond the calibrated speeds) | global")
      ->capture_default_str();
  command
      ->add_option("--fp-rate", args->fp_rate,
                   "Healthy fraction the threshold lets through, (0, 0.5]")
      ->capture_default_str();
  command->callback([args, runner] {
    // Library messages name option fields; the user typed flags.
    *runner = [args]() -> Status { return WithFlagNames(RunMerge(*args)); };
  });
}

}  // namespace lostplot::cli
