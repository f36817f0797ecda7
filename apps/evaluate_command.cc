// lostplot evaluate: precision, recall, PR-AUC, events and the cut-off sweep
// of a config on labelled logs (the paper's Table I).
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "commands.h"
#include "progress.h"
#include "lostplot/detector/detector_config.h"
#include "lostplot/base/number_format.h"
#include "lostplot/evaluation/evaluation.h"
#include "lostplot/evaluation/evaluation_json.h"

namespace lostplot::cli {
namespace {

using evaluation::BaselineEvaluation;
using evaluation::Evaluation;
using evaluation::SweepRow;

// The printed tables of the baselines: the comparison, then recall and
// median latency by fault.
std::string BaselinesText(const BaselineEvaluation& b) {
  std::string t;
  t += "\ndetector          threshold  PR-AUC  precision  recall     FPR  "
       "events  detected  median latency [s]\n";
  for (const auto& s : b.summaries) {
    t += s.name + std::string(s.name.size() < 16 ? 16 - s.name.size() : 1, ' ') +
         PadLeft(Sci(s.threshold), 11) + PadLeft(Fixed(s.pr_auc), 8) +
         PadLeft(Fixed(s.metrics.precision), 11) + PadLeft(Fixed(s.metrics.recall), 8) +
         PadLeft(Fixed(s.metrics.false_positive_rate, 4), 8) +
         PadLeft(std::to_string(s.events.count), 8) +
         PadLeft(std::to_string(s.events.detected), 10) +
         PadLeft(Fixed(s.events.median_latency_s, 2), 20) + "\n";
  }
  for (const auto& [name, reason] : b.skipped) {
    t += "skipped " + name + ": " + reason + "\n";
  }
  if (!b.imu_on) {
    t += "skipped imu, spectral_imu, nis_imu (the IMU channel is off): " +
         b.imu_reason + "\n";
  } else {
    t += "imu, spectral_imu, nis_imu: " + b.imu_calibration + "\n";
  }
  if (!b.by_fault.empty()) {
    t += "\nby fault: window recall / median event latency [s]\nfault                   windows";
    for (const auto& d : b.summaries) t += PadLeft(d.name, 19);
    t += "\n";
    for (const auto& row : b.by_fault) {
      std::string name = row.fault.size() > 22 ? row.fault.substr(0, 22) : row.fault;
      t += name + std::string(24 - name.size(), ' ') +
           PadLeft(std::to_string(row.faulty_windows), 7);
      for (std::size_t d = 0; d < row.recall.size(); ++d) {
        t += PadLeft(Fixed(row.recall[d], 2) + " / " +
                      Fixed(row.median_latency_s[d], 2), 19);
      }
      t += "\n";
    }
  }
  return t;
}

// The printed tables: the headline numbers, the paper's Table I (the
// sweep) and, when scored, the baselines.
std::string EvaluationText(const Evaluation& e) {
  const calib::BinaryMetrics& metrics = e.metrics;
  std::string text;
  text += "evaluate: " + std::to_string(e.inputs.size()) + " inputs, " +
          std::to_string(metrics.windows) + " labelled windows (" +
          std::to_string(metrics.positives) + " faulty), " +
          std::to_string(e.unknown_windows) + " unknown left out\n";
  text += "config: precision " + Fixed(metrics.precision) + ", recall " +
          Fixed(metrics.recall) + ", F1 " + Fixed(metrics.f1) + ", FPR " +
          Fixed(metrics.false_positive_rate, 4) + ", PR-AUC " + Fixed(e.pr_auc) + "\n";
  text += "best F1: threshold " + Sci(e.best_f1.threshold) + " (m/s)^2, precision " +
          Fixed(e.best_f1.precision) + ", recall " + Fixed(e.best_f1.recall) + ", F1 " +
          Fixed(e.best_f1.f1) + "\n";
  text += "events: " + std::to_string(e.events.count) + ", detected " +
          std::to_string(e.events.detected) + ", median latency " +
          Fixed(e.events.median_latency_s, 2) + " s, p90 " +
          Fixed(e.events.p90_latency_s, 2) + " s\n";
  text += "rule      f_co [Hz]   th_f1 (m/s)^2  PR-AUC  precision  recall   "
          "th_fp (m/s)^2  precision  recall (at fp-rate " +
          FormatNumber(e.fp_rate) + ")\n";
  for (const SweepRow& row : e.sweep) {
    std::string f_co = row.rule == "fixed" ? FormatNumber(row.cutoff_hz)
                       : row.rule == "relative"
                           ? FormatNumber(100.0 * row.parameter) + "%"
                           : Sci(row.parameter);
    text += row.rule + std::string(10 - row.rule.size(), ' ') + PadLeft(f_co, 9);
    if (!row.ok) {
      text += "   (" + row.note + ")\n";
      continue;
    }
    const calib::ScoreEvaluation& s = row.score;
    text += PadLeft(Sci(s.best.threshold), 16) + PadLeft(Fixed(s.pr_auc), 8) +
            PadLeft(Fixed(s.best.precision), 11) + PadLeft(Fixed(s.best.recall), 8) +
            PadLeft(Sci(s.fp_threshold), 15) + PadLeft(Fixed(s.fp_precision), 11) +
            PadLeft(Fixed(s.fp_recall), 8) + "\n";
  }
  if (e.baselines) text += BaselinesText(*e.baselines);
  return text;
}

struct EvaluateArgs {
  std::vector<std::string> inputs;
  InputOptions input_options;
  std::string config_path;
  std::string sweep = "4,10,12,25,30,45";
  std::string pr_curve;
  std::string json;
  bool baselines = false;
  std::vector<std::string> healthy;
};

Status Run(const EvaluateArgs& args) {
  std::vector<NamedPath> inputs = Named("input", args.inputs);
  const std::vector<NamedPath> healthy_paths = Named("--healthy", args.healthy);
  inputs.insert(inputs.end(), healthy_paths.begin(), healthy_paths.end());
  inputs.push_back({"--config", args.config_path});
  Status status = CheckOutputPaths(
      inputs, {{"--pr-curve", args.pr_curve}, {"--json", args.json}});
  if (!status.ok()) return status;
  DetectorConfig config;
  status = LoadDetectorConfig(args.config_path, &config);
  if (!status.ok()) return status;
  evaluation::EvaluationRequest request;
  if (!ParseNumberList(args.sweep, &request.sweep_hz)) {
    return Status::Invalid("--sweep-cutoff '" + args.sweep +
                           "': expected comma-separated cut-offs in Hz");
  }
  Progress progress("evaluate", static_cast<double>(args.inputs.size()), "files");
  request.config_name = args.config_path;
  request.inputs = args.inputs;
  // The CLI reads every input from its file, one at a time.
  const auto read_file = [&args](const std::string& path,
                                 std::shared_ptr<const VelocityStream>* stream) {
    auto loaded = std::make_shared<VelocityStream>();
    const Status s = LoadStream(path, args.input_options, loaded.get());
    if (s.ok()) *stream = std::move(loaded);
    return s;
  };
  request.load_input = [&](std::size_t i, const std::string& path,
                           std::shared_ptr<const VelocityStream>* stream) {
    progress.Update(static_cast<double>(i), path);
    return read_file(path, stream);
  };
  request.baselines = args.baselines;
  request.healthy = args.healthy;
  request.load_healthy = [&](std::size_t, const std::string& path,
                             std::shared_ptr<const VelocityStream>* stream) {
    return read_file(path, stream);
  };
  Evaluation result;
  status = evaluation::Evaluate(request, config, &result);
  progress.Finish();
  if (!status.ok()) return status;

  // Outputs all-or-nothing: both whole, or neither replaced.
  // The table goes to stderr when an output takes standard output.
  const bool json_to_stdout = args.json == "-" || args.pr_curve == "-";
  status = WriteOutputs({{args.pr_curve, evaluation::PrCurveCsv(result.pr_curve)},
                         {args.json, evaluation::EvaluationJson(result)}});
  if (!status.ok()) return status;
  if (!GlobalVerbosity().quiet) {
    const std::string text = EvaluationText(result);
    std::fputs(text.c_str(), json_to_stdout ? stderr : stdout);
    std::fflush(json_to_stdout ? stderr : stdout);
  }
  return Status::Ok();
}

}  // namespace

void AddEvaluateCommand(CLI::App* app, Runner* runner) {
  auto args = std::make_shared<EvaluateArgs>();
  CLI::App* command = app->add_subcommand(
      "evaluate", "Precision, recall, PR-AUC and cut-off sweep on labelled logs");
  command->footer(
      "Inputs need a 'label' column or truth columns (0.2 m/s rule over 0.1 s).\n"
      "Each window takes the label of the 0.1 s label window ending at t_end;\n"
      "unknown windows are left out. pr_auc equals sklearn's\n"
      "average_precision_score. The sweep has one row per fixed cut-off and one\n"
      "each for the label-free relative and absolute rules (learned from the\n"
      "windows labelled healthy), with the best-F1 threshold th_f1.");
  command->add_option("inputs", args->inputs, "Labelled velocity logs")
      ->required();
  AddInputOptions(command, &args->input_options);
  command->add_option("--config", args->config_path, "Detector config YAML")
      ->required();
  command->add_option("--sweep-cutoff", args->sweep,
                      "Fixed cut-offs to sweep, Hz (comma separated)")
      ->capture_default_str();
  command->add_option("--pr-curve", args->pr_curve,
                      "PR curve CSV: threshold,precision,recall");
  command->add_option("--json", args->json, "Metrics JSON");
  CLI::Option* baselines = command->add_flag("--baselines", args->baselines,
                    "Also score the covariance, NIS and velocity-jump "
                    "baselines (and spectral OR NIS) on the same windows, "
                    "with a by-fault table");
  command->add_option("--healthy", args->healthy,
                      "With --baselines: healthy runs to calibrate the "
                      "baselines on (default: the config's calibration "
                      "inputs); give them after the inputs")
      ->needs(baselines);
  command->callback([args, runner] {
    *runner = [args]() -> Status { return Run(*args); };
  });
}

}  // namespace lostplot::cli
