// lostplot label: write labelled streams from ground truth or from the
// consensus of three or more estimators (METHOD.md, "Labels").
#include <memory>
#include <string>
#include <vector>

#include "commands.h"
#include "lostplot/calib/labels.h"

namespace lostplot::cli {
namespace {

struct LabelArgs {
  std::vector<std::string> inputs;
  std::vector<std::string> consensus;
  bool truth = false;
  InputOptions input_options;
  std::vector<std::string> outputs;
};

std::string Counts(const std::vector<int8_t>& labels) {
  long long healthy = 0, faulty = 0, unknown = 0;
  for (int8_t l : labels) {
    if (l == kLabelHealthy) ++healthy;
    else if (l == kLabelFaulty) ++faulty;
    else ++unknown;
  }
  return std::to_string(healthy) + " healthy, " + std::to_string(faulty) +
         " faulty, " + std::to_string(unknown) + " unknown samples";
}

Status RunTruth(const LabelArgs& args) {
  if (args.inputs.size() != 1) {
    return Status::Invalid("--truth labels one input, got " +
                           std::to_string(args.inputs.size()));
  }
  if (args.outputs.size() > 1) {
    return Status::Invalid("--truth writes one output; got " +
                           std::to_string(args.outputs.size()) + " -o");
  }
  Status status = CheckOutputPaths(
      {{"input", args.inputs[0]}},
      {{"-o", args.outputs.empty() ? "-" : args.outputs[0]}});
  if (!status.ok()) return status;
  VelocityStream stream;
  status = LoadStream(args.inputs[0], args.input_options, &stream);
  if (!status.ok()) return status;
  std::vector<int8_t> labels;
  status = TruthLabels(stream, LabelOptions{}, &labels);
  if (!status.ok()) return status;
  stream.label = std::move(labels);
  status = WriteOutput(args.outputs.empty() ? "-" : args.outputs[0],
                       FormatStreamCsv(stream));
  if (!status.ok()) return status;
  Info("label --truth: " + args.inputs[0] + ": " + Counts(stream.label));
  return Status::Ok();
}

Status RunConsensus(const LabelArgs& args) {
  if (!args.inputs.empty()) {
    return Status::Invalid("with --consensus give the estimators after it, not "
                           "as positional inputs");
  }
  if (args.consensus.size() < 3) {
    return Status::Invalid("--consensus needs three or more estimators of one "
                           "flight, got " + std::to_string(args.consensus.size()));
  }
  if (args.outputs.size() != args.consensus.size()) {
    return Status::Invalid("--consensus writes one labelled stream per input: "
                           "give " + std::to_string(args.consensus.size()) +
                           " -o, got " + std::to_string(args.outputs.size()));
  }
  Status status = CheckOutputPaths(Named("--consensus", args.consensus),
                                   Named("-o", args.outputs));
  if (!status.ok()) return status;
  std::vector<VelocityStream> streams(args.consensus.size());
  std::vector<const VelocityStream*> pointers;
  for (std::size_t i = 0; i < streams.size(); ++i) {
    status = LoadStream(args.consensus[i], args.input_options, &streams[i]);
    if (!status.ok()) return status;
    pointers.push_back(&streams[i]);
  }
  std::vector<std::vector<int8_t>> labels;
  calib::ConsensusSummary summary;
  status = calib::ConsensusLabels(pointers, LabelOptions{}, &labels,
                                  &summary);
  if (!status.ok()) return status;
  // Format everything first, then write all or nothing.
  std::vector<std::string> texts(streams.size());
  std::vector<OutputFile> outputs(streams.size());
  for (std::size_t i = 0; i < streams.size(); ++i) {
    streams[i].label = std::move(labels[i]);
    texts[i] = FormatStreamCsv(streams[i]);
    outputs[i] = {args.outputs[i], texts[i]};
  }
  status = WriteOutputs(outputs);
  if (!status.ok()) return status;
  Info("label --consensus: " + std::to_string(summary.windows) +
       " windows of 0.1 s in the common span, " +
       std::to_string(summary.unknown_windows) + " where no two agree");
  for (std::size_t i = 0; i < streams.size(); ++i) {
    Info("  " + args.consensus[i] + ": " + std::to_string(summary.healthy[i]) +
         " healthy, " + std::to_string(summary.faulty[i]) + " faulty, " +
         std::to_string(summary.unknown[i]) + " unknown windows");
  }
  return Status::Ok();
}

}  // namespace

void AddLabelCommand(CLI::App* app, Runner* runner) {
  auto args = std::make_shared<LabelArgs>();
  CLI::App* command = app->add_subcommand(
      "label", "Write labelled streams from ground truth or estimator consensus");
  command->footer(
      "--truth IN: 0.1 s windows from the first sample; a window is faulty when\n"
      "the mean |v - v_true| over it exceeds 0.2 m/s.\n"
      "--consensus A B C ...: three or more estimators of one flight, aligned by\n"
      "time; per 0.1 s window an estimator agreeing with another within 0.2 m/s\n"
      "is healthy, one that disagrees with all others is faulty, and windows\n"
      "where no two agree are unknown. Give one -o per estimator, in order.");
  command->add_option("inputs", args->inputs, "Input log (with --truth)");
  command->add_flag("--truth", args->truth,
                    "Label from the truth columns vx_true,vy_true,vz_true");
  command->add_option("--consensus", args->consensus,
                      "Three or more estimator logs of one flight");
  AddInputOptions(command, &args->input_options);
  command->add_option("-o,--output", args->outputs,
                      "Labelled stream CSV (repeat, one per --consensus input; "
                      "default for --truth: standard output)")
      ->allow_extra_args(false);
  command->callback([args, runner] {
    *runner = [args]() -> Status {
      if (args->truth == !args->consensus.empty()) {
        return Status::Invalid("give exactly one of --truth IN or --consensus A B C ...");
      }
      return args->truth ? RunTruth(*args) : RunConsensus(*args);
    };
  });
}

}  // namespace lostplot::cli
