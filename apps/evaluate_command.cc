// lostplot evaluate: precision, recall, PR-AUC, events and the cut-off sweep
// of a config on labelled logs (the paper's Table I).
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "commands.h"
#include "evaluation.h"
#include "progress.h"
#include "lostplot/detector/detector_config.h"

namespace lostplot::cli {
namespace {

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
  Progress progress("evaluate", static_cast<double>(args.inputs.size()), "files");
  EvaluationRequest request;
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
  request.sweep = args.sweep;
  request.baselines = args.baselines;
  request.healthy = args.healthy;
  request.load_healthy = [&](std::size_t, const std::string& path,
                             std::shared_ptr<const VelocityStream>* stream) {
    return read_file(path, stream);
  };
  EvaluationResult result;
  status = Evaluate(request, config, &result);
  progress.Finish();
  if (!status.ok()) return status;
  const std::string& text = result.text;

  // Outputs all-or-nothing: both whole, or neither replaced.
  // The table goes to stderr when an output takes standard output.
  const bool json_to_stdout = args.json == "-" || args.pr_curve == "-";
  status = WriteOutputs(
      {{args.pr_curve, result.pr_curve_csv}, {args.json, result.json}});
  if (!status.ok()) return status;
  if (!GlobalVerbosity().quiet) {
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
