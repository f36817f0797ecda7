#include "lostplot/evaluation/evaluation.h"

#include "baselines_evaluation.h"
#include "lostplot/calib/calibrator.h"
#include "lostplot/detector/labels.h"
#include "lostplot/base/number_format.h"

namespace lostplot::evaluation {

Status Evaluate(const EvaluationRequest& request, const DetectorConfig& config,
                Evaluation* evaluation) {
  const LabelOptions label_options;
  calib::ComparisonWindows windows;  // The detector's own decisions.
  calib::WindowTable table;          // The same windows' PSDs and labels.
  // Per input, when the baselines are asked for: what it gives them.
  std::vector<internal::StreamBaselineScores> baseline_scores;
  for (std::size_t i = 0; i < request.inputs.size(); ++i) {
    const std::string& path = request.inputs[i];
    std::shared_ptr<const VelocityStream> loaded;
    LOSTPLOT_RETURN_IF_ERROR(request.load_input(i, path, &loaded));
    const VelocityStream& stream = *loaded;
    if (!stream.has_label() && !stream.has_truth()) {
      return Status::Input(path + ": no labels: evaluate needs a 'label' column "
                           "or truth columns vx_true,vy_true,vz_true (see "
                           "lostplot label)");
    }
    LOSTPLOT_RETURN_IF_ERROR(
        CheckSampleRate(config, StreamRateHz(stream), path));
    // One detector pass: its decisions and each scored window's PSD.
    const std::size_t first = windows.size();
    LOSTPLOT_RETURN_IF_ERROR(calib::AppendComparisonWindows(
        stream, config, label_options, static_cast<int>(i), &windows, nullptr,
        {}, &table));
    if (request.baselines) {
      const std::vector<double> t_end(windows.t_end_s.begin() + first,
                                      windows.t_end_s.end());
      baseline_scores.emplace_back();
      LOSTPLOT_RETURN_IF_ERROR(internal::ScoreStreamBaselines(
          stream, config, t_end, &baseline_scores.back()));
    }
  }
  // The config's decisions against the labels, events per input.
  Evaluation e;
  e.config_name = request.config_name;
  e.inputs = request.inputs;
  e.fp_rate = config.fp_rate;
  const std::vector<int8_t>& labels = table.label;
  e.events = calib::PooledEventMetrics(windows.input, windows.t_end_s, labels,
                                       windows.spectral_flagged,
                                       calib::EventOptions{});
  e.metrics = calib::ComputeBinaryMetrics(labels, windows.spectral_flagged);
  e.pr_curve = calib::PrecisionRecallCurve(windows.spectral_score, labels);
  e.pr_auc = calib::AveragePrecision(e.pr_curve);
  e.best_f1 = calib::BestF1Point(e.pr_curve);
  for (int8_t l : labels) e.unknown_windows += l == kLabelUnknown;
  if (e.metrics.windows == 0) {
    return Status::Input("no labelled window in the inputs (" +
                         std::to_string(labels.size()) +
                         " windows, all unknown)");
  }
  // The sweep: fixed cut-offs, then the two label-free rules.
  e.sweep = CutoffSweep(table, config, request.sweep_hz);
  if (request.baselines) {
    BaselineEvaluation baselines;
    LOSTPLOT_RETURN_IF_ERROR(internal::EvaluateBaselines(
        request, config, windows, baseline_scores, &baselines));
    e.baselines = std::move(baselines);
  }
  *evaluation = std::move(e);
  return Status::Ok();
}

std::string PrCurveCsv(const calib::PrCurve& curve) {
  std::string csv = "threshold,precision,recall\n";
  for (std::size_t k = 0; k < curve.precision.size(); ++k) {
    if (k < curve.threshold.size()) AppendNumber(curve.threshold[k], &csv);
    csv += ',';
    AppendNumber(curve.precision[k], &csv);
    csv += ',';
    AppendNumber(curve.recall[k], &csv);
    csv += '\n';
  }
  return csv;
}

}  // namespace lostplot::evaluation
