// What `lostplot evaluate` computes (apps/evaluation.h).
#include "evaluation.h"

#include <cmath>
#include <memory>
#include <string>
#include <vector>

#include "baselines_eval.h"
#include "cli_common.h"
#include "lostplot/calib/calibrator.h"
#include "lostplot/calib/comparison.h"
#include "lostplot/calib/evaluator.h"
#include "lostplot/base/json_writer.h"
#include "lostplot/calib/labels.h"
#include "lostplot/base/number_format.h"

namespace lostplot::cli {
namespace {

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

}  // namespace

Status Evaluate(const EvaluationRequest& request, const DetectorConfig& config,
                EvaluationResult* result) {
  const calib::LabelOptions label_options;
  calib::ComparisonWindows windows;  // The detector's own decisions.
  calib::WindowTable table;          // The same windows, PSDs and labels.
  Status status;
  for (std::size_t i = 0; i < request.inputs.size(); ++i) {
    const std::string& path = request.inputs[i];
    std::shared_ptr<const VelocityStream> loaded;
    status = request.load_input(i, path, &loaded);
    if (!status.ok()) return status;
    const VelocityStream& stream = *loaded;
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
  if (!ParseNumberList(request.sweep, &sweep_hz)) {
    return Status::Invalid("--sweep-cutoff '" + request.sweep +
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
  text += "evaluate: " + std::to_string(request.inputs.size()) + " inputs, " +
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
  JsonWriter j;
  j.BeginObject();
  j.Key("config").String(request.config_name);
  j.Key("inputs").BeginArray();
  for (const std::string& in : request.inputs) j.String(in);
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
  if (request.baselines) {
    status = EvaluateBaselines(request, config, &j, &text);
    if (!status.ok()) return status;
  }
  j.EndObject();


  std::string csv = "threshold,precision,recall\n";
  for (std::size_t k = 0; k < curve.precision.size(); ++k) {
    if (k < curve.threshold.size()) AppendNumber(curve.threshold[k], &csv);
    csv += ',';
    AppendNumber(curve.precision[k], &csv);
    csv += ',';
    AppendNumber(curve.recall[k], &csv);
    csv += '\n';
  }
  result->json = j.str();
  result->text = std::move(text);
  result->pr_curve_csv = std::move(csv);
  return Status::Ok();
}

}  // namespace lostplot::cli
