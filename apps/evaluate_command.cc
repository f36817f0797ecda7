// lostplot evaluate: precision, recall, PR-AUC, events and the cut-off sweep
// of a config on labelled logs (the paper's Table I).
#include <cmath>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "baselines_eval.h"
#include "commands.h"
#include "progress.h"
#include "lostplot/calib/calibrator.h"
#include "lostplot/calib/comparison.h"
#include "lostplot/calib/evaluator.h"
#include "lostplot/calib/json_writer.h"
#include "lostplot/calib/labels.h"
#include "lostplot/detector/detector_config.h"
#include "lostplot/detector/number_format.h"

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

// One row of the sweep table.
struct SweepRow {
  std::string rule;        // "fixed", "relative", "absolute"
  double cutoff_hz = NAN;  // Fixed rows only.
  double parameter = NAN;  // Fraction or power of the label-free rules.
  bool ok = true;
  std::string note;
  double pr_auc = NAN;
  calib::BestF1 best;
  // At the label-free threshold that fp_rate of healthy windows exceed.
  double th_fp = NAN, precision_fp = NAN, recall_fp = NAN;
};

// Fills a row from per-window scores.
void ScoreRow(const std::vector<double>& scores,
              const std::vector<int8_t>& labels, double fp_rate,
              SweepRow* row) {
  const calib::ScoreEvaluation e =
      calib::EvaluateScores(scores, labels, fp_rate);
  row->pr_auc = e.pr_auc;
  row->best = e.best;
  row->th_fp = e.fp_threshold;
  row->precision_fp = e.fp_precision;
  row->recall_fp = e.fp_recall;
}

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
  const calib::LabelOptions label_options;
  calib::ComparisonWindows windows;  // The detector's own decisions.
  calib::WindowTable table;          // The same windows, PSDs and labels.
  Progress progress("evaluate", static_cast<double>(args.inputs.size()), "files");
  for (std::size_t i = 0; i < args.inputs.size(); ++i) {
    const std::string& path = args.inputs[i];
    progress.Update(static_cast<double>(i), path);
    VelocityStream stream;
    status = LoadStream(path, args.input_options, &stream);
    if (!status.ok()) return status;
    if (!stream.has_label() && !stream.has_truth()) {
      return Status::Input(path + ": no labels: evaluate needs a 'label' column "
                           "or truth columns vx_true,vy_true,vz_true (see "
                           "lostplot label)");
    }
    status = CheckSampleRate(config, ResolveRate(stream, 0.0), path);
    if (!status.ok()) return status;
    // The detector's own decisions (scores, flags with any debouncing).
    const std::size_t first = windows.size();
    status = calib::AppendComparisonWindows(stream, config, label_options,
                                            static_cast<int>(i), &windows);
    if (!status.ok()) return status;
    // The same windows with their PSDs and labels, for the sweep.
    const std::size_t before = table.size();
    status = calib::AppendWindows(stream, config.ToAnalyzerOptions(),
                                  label_options, static_cast<int>(i), &table);
    if (!status.ok()) return status;
    if (table.size() - before != windows.size() - first) {
      return Status::Invalid("internal: detector and analyzer disagree on the "
                             "windows of " + path);
    }
  }
  progress.Finish();
  // The config's decisions against the table's labels, events per input.
  const std::vector<int8_t>& labels = table.label;
  const std::vector<double>& scores = windows.spectral_score;
  const std::vector<uint8_t>& flagged = windows.spectral_flagged;
  const calib::EventMetrics events = calib::PooledEventMetrics(
      windows.input, windows.t_end_s, labels, flagged, calib::EventOptions{});
  const calib::BinaryMetrics metrics = calib::ComputeBinaryMetrics(labels, flagged);
  const calib::PrCurve curve = calib::PrecisionRecallCurve(scores, labels);
  const double pr_auc = calib::AveragePrecision(curve);
  const calib::BestF1 best = calib::BestF1Point(curve);
  long long unknown = 0;
  for (int8_t l : labels) unknown += l == kLabelUnknown;
  if (metrics.windows == 0) {
    return Status::Input("no labelled window in the inputs (" +
                         std::to_string(labels.size()) +
                         " windows, all unknown)");
  }

  // The sweep: fixed cut-offs, then the two label-free rules.
  std::vector<SweepRow> sweep;
  const double nyquist_hz = config.sample_rate_hz / 2.0;
  std::vector<double> sweep_hz;
  if (!ParseNumberList(args.sweep, &sweep_hz)) {
    return Status::Invalid("--sweep-cutoff '" + args.sweep +
                           "': expected comma-separated cut-offs in Hz");
  }
  for (double f : sweep_hz) {
    SweepRow row;
    row.rule = "fixed";
    row.cutoff_hz = f;
    if (!(f >= 0.0 && f <= nyquist_hz)) {
      row.ok = false;
      row.note = "above fs/2";
      sweep.push_back(row);
      continue;
    }
    ScoreRow(calib::FixedCutoffScores(table, f, nyquist_hz), labels,
             config.fp_rate, &row);
    sweep.push_back(row);
  }
  const std::vector<std::size_t> healthy = calib::HealthyRows(labels);
  for (CutoffRule rule : {CutoffRule::kRelative, CutoffRule::kAbsolute}) {
    SweepRow row;
    row.rule = CutoffRuleName(rule);
    std::vector<double> s;
    status = calib::LearnedCutoffScores(table, healthy, config, rule,
                                        &row.parameter, &s);
    if (!status.ok()) {
      row.ok = false;
      row.note = status.message();
      sweep.push_back(row);
      continue;
    }
    ScoreRow(s, labels, config.fp_rate, &row);
    sweep.push_back(row);
  }

  // The table (the paper's Table I) and the headline numbers.
  std::string text;
  text += "evaluate: " + std::to_string(args.inputs.size()) + " inputs, " +
          std::to_string(metrics.windows) + " labelled windows (" +
          std::to_string(metrics.positives) + " faulty), " +
          std::to_string(unknown) + " unknown left out\n";
  text += "config: precision " + Fixed(metrics.precision) + ", recall " +
          Fixed(metrics.recall) + ", F1 " + Fixed(metrics.f1) + ", FPR " +
          Fixed(metrics.false_positive_rate, 4) + ", PR-AUC " + Fixed(pr_auc) + "\n";
  text += "best F1: threshold " + Sci(best.threshold) + " (m/s)^2, precision " +
          Fixed(best.precision) + ", recall " + Fixed(best.recall) + ", F1 " +
          Fixed(best.f1) + "\n";
  text += "events: " + std::to_string(events.count) + ", detected " +
          std::to_string(events.detected) + ", median latency " +
          Fixed(events.median_latency_s, 2) + " s, p90 " +
          Fixed(events.p90_latency_s, 2) + " s\n";
  text += "rule      f_co [Hz]   th_f1 (m/s)^2  PR-AUC  precision  recall   "
          "th_fp (m/s)^2  precision  recall (at fp-rate " +
          FormatNumber(config.fp_rate) + ")\n";
  for (const SweepRow& row : sweep) {
    std::string f_co = row.rule == "fixed" ? FormatNumber(row.cutoff_hz)
                       : row.rule == "relative"
                           ? FormatNumber(100.0 * row.parameter) + "%"
                           : Sci(row.parameter);
    text += row.rule + std::string(10 - row.rule.size(), ' ') + PadLeft(f_co, 9);
    if (!row.ok) {
      text += "   (" + row.note + ")\n";
      continue;
    }
    text += PadLeft(Sci(row.best.threshold), 16) + PadLeft(Fixed(row.pr_auc), 8) +
            PadLeft(Fixed(row.best.precision), 11) + PadLeft(Fixed(row.best.recall), 8) +
            PadLeft(Sci(row.th_fp), 15) + PadLeft(Fixed(row.precision_fp), 11) +
            PadLeft(Fixed(row.recall_fp), 8) + "\n";
  }

  // JSON.
  calib::JsonWriter j;
  j.BeginObject();
  j.Key("config").String(args.config_path);
  j.Key("inputs").BeginArray();
  for (const std::string& in : args.inputs) j.String(in);
  j.EndArray();
  j.Key("windows").Int(metrics.windows);
  j.Key("positives").Int(metrics.positives);
  j.Key("unknown_windows").Int(unknown);
  j.Key("true_positives").Int(metrics.true_positives);
  j.Key("false_positives").Int(metrics.false_positives);
  j.Key("precision").Number(metrics.precision);
  j.Key("recall").Number(metrics.recall);
  j.Key("f1").Number(metrics.f1);
  j.Key("false_positive_rate").Number(metrics.false_positive_rate);
  j.Key("pr_auc").Number(pr_auc);
  j.Key("best_f1").BeginObject();
  j.Key("threshold").Number(best.threshold);
  j.Key("precision").Number(best.precision);
  j.Key("recall").Number(best.recall);
  j.Key("f1").Number(best.f1);
  j.EndObject();
  j.Key("events").BeginObject();
  j.Key("count").Int(events.count);
  j.Key("detected").Int(events.detected);
  j.Key("median_latency_s").Number(events.median_latency_s);
  j.Key("p90_latency_s").Number(events.p90_latency_s);
  j.EndObject();
  j.Key("sweep").BeginArray();
  for (const SweepRow& row : sweep) {
    j.BeginObject();
    j.Key("rule").String(row.rule);
    j.Key("cutoff_hz").Number(row.cutoff_hz);
    if (row.rule == "relative") j.Key("fraction").Number(row.parameter);
    if (row.rule == "absolute") j.Key("power_m2_s2").Number(row.parameter);
    j.Key("th_f1").Number(row.best.threshold);
    j.Key("pr_auc").Number(row.pr_auc);
    j.Key("precision").Number(row.best.precision);
    j.Key("recall").Number(row.best.recall);
    j.Key("f1").Number(row.best.f1);
    j.Key("th_fp_rate").Number(row.th_fp);
    j.Key("precision_at_fp_rate").Number(row.precision_fp);
    j.Key("recall_at_fp_rate").Number(row.recall_fp);
    if (!row.ok) j.Key("note").String(row.note);
    j.EndObject();
  }
  j.EndArray();
  if (args.baselines) {
    status = EvaluateBaselines(args.inputs, args.healthy, args.input_options,
                               config, &j, &text);
    if (!status.ok()) return status;
  }
  j.EndObject();

  // Outputs all-or-nothing: both whole, or neither replaced.
  std::string csv;
  if (!args.pr_curve.empty()) {
    csv = "threshold,precision,recall\n";
    for (std::size_t k = 0; k < curve.precision.size(); ++k) {
      if (k < curve.threshold.size()) AppendNumber(curve.threshold[k], &csv);
      csv += ',';
      AppendNumber(curve.precision[k], &csv);
      csv += ',';
      AppendNumber(curve.recall[k], &csv);
      csv += '\n';
    }
  }
  // The table goes to stderr when an output takes standard output.
  const bool json_to_stdout = args.json == "-" || args.pr_curve == "-";
  const std::string json = j.str();
  status = WriteOutputs({{args.pr_curve, csv}, {args.json, json}});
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
