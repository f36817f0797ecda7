// lostplot report: one self-contained HTML file of calibration, detection
// and evaluation (PSD maps, calibration table, timelines, spectrograms, PR
// curves, Table I), drawn in the browser by the embedded charting library.
#include <memory>
#include <string>
#include <vector>

#include "commands.h"
#include "lostplot/detector/detector_config.h"
#include "lostplot/base/file_io.h"
#include "progress.h"
#include "report_data.h"

namespace lostplot::cli {
namespace {

struct ReportArgs {
  std::vector<std::string> inputs;
  InputOptions input_options;
  std::string config_path;
  std::string eval_path;
  std::string output;
  ReportOptions options;
};

std::string CommandLine(const ReportArgs& args) {
  std::string line = "lostplot report";
  for (const std::string& in : args.inputs) line += " " + in;
  line += " --config " + args.config_path;
  if (!args.eval_path.empty()) line += " --eval " + args.eval_path;
  line += " -o " + args.output;
  return line;
}

Status Run(ReportArgs args) {
  // Fail before any work when the front end is missing.
  if (!ReportFrontEndAvailable()) {
    std::string unused;
    return RenderReportHtml("", &unused);
  }
  std::vector<NamedPath> paths_read = Named("input", args.inputs);
  paths_read.push_back({"--config", args.config_path});
  paths_read.push_back({"--eval", args.eval_path});
  Status status = CheckOutputPaths(paths_read, {{"-o", args.output}});
  if (!status.ok()) return status;
  DetectorConfig config;
  status = LoadDetectorConfig(args.config_path, &config);
  if (!status.ok()) return status;
  std::string evaluation;
  if (!args.eval_path.empty()) {
    status = ReadFile(args.eval_path, &evaluation);
    if (!status.ok()) return Status::Input(status.message());
  }
  args.options.tool_version = LOSTPLOT_VERSION;
  args.options.created_utc = UtcNowText();
  args.options.command = CommandLine(args);

  // Inputs, read one after another (progress per file).
  Progress progress("report: reading", static_cast<double>(args.inputs.size()),
                    "files");
  std::vector<VelocityStream> streams(args.inputs.size());
  std::vector<ReportInput> inputs(args.inputs.size());
  for (std::size_t i = 0; i < args.inputs.size(); ++i) {
    progress.Update(static_cast<double>(i), "reading " + args.inputs[i]);
    status = LoadStream(args.inputs[i], args.input_options, &streams[i]);
    if (!status.ok()) return status;
    inputs[i].stream = &streams[i];
    inputs[i].path = args.inputs[i];
    Detail("report: " + args.inputs[i] + ": " +
           std::to_string(streams[i].size()) + " samples");
  }
  progress.Finish();
  // Analysis, with its own progress line.
  Progress analysis("report: analysing",
                    static_cast<double>(args.inputs.size()), "files");
  std::string json;
  status = BuildReportJson(inputs, config, args.config_path, evaluation,
                           args.eval_path, args.options, &analysis, &json);
  analysis.Finish();
  if (!status.ok()) return status;
  std::string html;
  status = RenderReportHtml(json, &html);
  if (!status.ok()) return status;
  status = WriteOutput(args.output, html);
  if (!status.ok()) return status;
  Info("report: " + std::to_string(args.inputs.size()) + " input" +
       (args.inputs.size() == 1 ? "" : "s") + ", " +
       std::to_string(html.size() / 1024) + " KiB written to " + args.output);
  return Status::Ok();
}

}  // namespace

void AddReportCommand(CLI::App* app, Runner* runner) {
  auto args = std::make_shared<ReportArgs>();
  CLI::App* command = app->add_subcommand(
      "report",
      "Write a self-contained HTML report of calibration, detection "
      "and evaluation");
  command->footer(
      "Views: velocity PSD by speed bin (healthy vs faulty windows), the\n"
      "config's cut-off and threshold against speed, per input a zoomable\n"
      "timeline (speed, score vs threshold, flagged intervals, labels, "
      "faults)\n"
      "and a spectrogram with the learned cut-off, PR curves with F1-optimal\n"
      "and fp-rate points, and the Table I summary (from --eval when given).\n"
      "The page needs no network: the charting library is inlined. Long\n"
      "series are reduced to min/max per display column, so peaks stay.");
  command->add_option("inputs", args->inputs, "Velocity logs")->required();
  AddInputOptions(command, &args->input_options);
  command->add_option("--config", args->config_path, "Detector config YAML")
      ->required();
  command->add_option("--eval", args->eval_path,
                      "Metrics JSON of `lostplot evaluate --json` (Table I)");
  command->add_option("-o,--output", args->output, "Report HTML ('-': stdout)")
      ->required();
  command->add_option("--title", args->options.title, "Title of the page");
  command
      ->add_option("--columns", args->options.timeline_columns,
                   "Display columns of the timelines (min/max per column)")
      ->check(CLI::Range(10, 1000000));
  command
      ->add_option("--spectrogram-columns", args->options.spectrogram_columns,
                   "Time columns of each spectrogram")
      ->check(CLI::Range(10, 100000));
  command->callback(
      [args, runner] { *runner = [args]() -> Status { return Run(*args); }; });
}

}  // namespace lostplot::cli
