#include "report_model.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>

#include "lostplot/calib/evaluator.h"
#include "lostplot/calib/imu_channel.h"
#include "lostplot/detector/labels.h"
#include "lostplot/base/number_format.h"
#include "lostplot/detector/imu_consistency.h"
#include "lostplot/evaluation/cutoff_sweep.h"

namespace lostplot::evaluation {
namespace report {
namespace {

// Runs of the same non-empty fault name, as [first sample, last sample].
std::vector<std::pair<Intervals::value_type, std::string>> FaultRuns(
    const VelocityStream& stream) {
  std::vector<std::pair<Intervals::value_type, std::string>> runs;
  if (!stream.has_fault()) return runs;
  std::size_t i = 0;
  const std::size_t n = stream.size();
  while (i < n) {
    if (stream.fault[i].empty()) {
      ++i;
      continue;
    }
    std::size_t e = i;
    while (e + 1 < n && stream.fault[e + 1] == stream.fault[i]) ++e;
    runs.push_back({{stream.t_s[i], stream.t_s[e]}, stream.fault[i]});
    i = e + 1;
  }
  return runs;
}

// The spectrogram of windows [begin, end) of `table`.
void Spectrogram(const calib::WindowTable& table, std::size_t begin,
                 std::size_t end, const std::vector<double>& cutoff_hz,
                 const ReportOptions& options, InputView* out) {
  const std::size_t n = end - begin;
  if (n == 0 || table.bins == 0) return;
  const int columns =
      static_cast<int>(std::min<std::size_t>(n, options.spectrogram_columns));
  const int group =
      (table.bins + options.spectrogram_rows - 1) / options.spectrogram_rows;
  const int rows = (table.bins + group - 1) / group;
  const double t0 = table.t_end_s[begin], t1 = table.t_end_s[end - 1];
  const double span = std::max(t1 - t0, 1e-9);
  out->spec_t.resize(columns);
  for (int c = 0; c < columns; ++c) out->spec_t[c] = t0 + span * c / columns;
  out->spec_freq_hz.resize(rows);
  for (int r = 0; r < rows; ++r) {
    out->spec_freq_hz[r] = r * group * table.bin_width_hz;
  }
  out->spec_log10.assign(static_cast<std::size_t>(columns) * rows, kNaN);
  out->spec_cutoff_hz.assign(columns, kNaN);
  for (std::size_t w = begin; w < end; ++w) {
    int c = static_cast<int>((table.t_end_s[w] - t0) / span * columns);
    c = std::min(std::max(c, 0), columns - 1);
    const double* psd = table.Psd(w);
    double* cell = &out->spec_log10[static_cast<std::size_t>(c) * rows];
    for (int k = 0; k < table.bins; ++k) {
      const double v = Log10Floor(psd[k]);
      double& slot = cell[k / group];
      if (!(slot >= v)) slot = v;
    }
    const double f = cutoff_hz[w - begin];
    if (std::isfinite(f) && !(out->spec_cutoff_hz[c] >= f)) {
      out->spec_cutoff_hz[c] = f;
    }
  }
}

// The label-free twin of `row`: the same rule at its fp-rate threshold.
TableRow FpRateRow(TableRow row, double fp_rate, double threshold,
                   double precision, double recall) {
  char b[48];
  std::snprintf(b, sizeof(b), " + %.3g %% FP threshold", 100.0 * fp_rate);
  row.rule += b;
  row.threshold = threshold;
  row.precision = precision;
  row.recall = recall;
  row.label_free = true;
  return row;
}

std::string RuleLabel(const std::string& rule, double parameter) {
  char b[64];
  if (rule == "relative") {
    std::snprintf(b, sizeof(b), "relative %.3g %%", 100.0 * parameter);
    return b;
  }
  if (rule == "absolute") {
    std::snprintf(b, sizeof(b), "absolute %.3g (m/s)²", parameter);
    return b;
  }
  return rule;
}

// Table rows from an evaluation's sweep: the F1-optimal row of each rule,
// then for the label-free rules the row at the fp-rate threshold.
std::vector<TableRow> RowsFromEvaluation(const Evaluation& e,
                                         double fp_rate) {
  std::vector<TableRow> rows, label_free;
  for (const SweepRow& r : e.sweep) {
    TableRow row;
    row.rule = r.rule == "fixed" ? "fixed" : RuleLabel(r.rule, r.parameter);
    row.cutoff_hz = r.rule == "fixed" ? r.cutoff_hz : kNaN;
    row.threshold = r.score.best.threshold;
    row.pr_auc = r.score.pr_auc;
    row.precision = r.score.best.precision;
    row.recall = r.score.best.recall;
    rows.push_back(row);
    if (r.rule != "fixed") {
      label_free.push_back(FpRateRow(row, fp_rate, r.score.fp_threshold,
                                     r.score.fp_precision, r.score.fp_recall));
    }
  }
  rows.insert(rows.end(), label_free.begin(), label_free.end());
  return rows;
}

}  // namespace

std::string BaseName(const std::string& path) {
  const std::size_t slash = path.find_last_of('/');
  return slash == std::string::npos ? path : path.substr(slash + 1);
}

double FinitePercentile(const std::vector<double>& values, double p) {
  std::vector<double> v;
  v.reserve(values.size());
  for (double x : values) {
    if (std::isfinite(x)) v.push_back(x);
  }
  return calib::Percentile(std::move(v), p);
}

namespace {

// One input of the inputs view: its timelines (speed, score, threshold),
// intervals (flagged, faulty labels, faults, dropouts) and spectrogram, and
// its windows appended to the shared table (one detector pass).
Status AnalyseInput(const ReportInput& input, std::size_t i,
                    const DetectorConfig& config,
                    const std::string& config_path,
                    const ReportOptions& options,
                    const ReportProgress& progress, AnalysedInputs* out) {
  const LabelOptions label_options;
  calib::WindowTable& table = out->table;
  Status status;
  const VelocityStream& stream = *input.stream;
  out->views.emplace_back();
  InputView& in = out->views.back();
  in.path = input.path;
  in.name = BaseName(in.path);
  if (progress) progress(static_cast<double>(i), in.name);
  if (stream.size() < 2) {
    return Status::Input(in.path + ": fewer than two samples");
  }
  in.samples = static_cast<std::int64_t>(stream.size());
  in.rate_hz = StreamRateHz(stream);
  in.t_start_s = stream.t_s.front();
  in.t_end_s = stream.t_s.back();
  status = CheckSampleRate(config, in.rate_hz, in.path);
  if (!status.ok()) return status;
  const WindowLabeler labeler(stream, label_options);
  in.label_source = LabelSourceName(labeler.source());
  out->any_label_source |= labeler.source() != LabelSource::kNone;

  // Speed |v| of every sample, decimated.
  std::vector<double> speed(stream.size());
  for (std::size_t n = 0; n < stream.size(); ++n) {
    speed[n] = std::sqrt(stream.vx_mps[n] * stream.vx_mps[n] +
                         stream.vy_mps[n] * stream.vy_mps[n] +
                         stream.vz_mps[n] * stream.vz_mps[n]);
  }
  MinMaxDecimate(stream.t_s, speed, options.timeline_columns, &in.speed_t,
                 &in.speed_v);
  in.faults = FaultRuns(stream);

  // The online detector, sample by sample, and the dropouts it reports.
  calib::ComparisonWindows detected;
  std::function<void(double)> advance;
  if (progress) {
    advance = [&progress, i](double fraction) {
      progress(i + 0.9 * fraction, {});
    };
  }
  // One pass: the decisions and, in `table`, the same windows' PSDs and
  // labels.
  const std::size_t begin = table.size();
  status = calib::AppendComparisonWindows(stream, config, label_options,
                                          static_cast<int>(i), &detected,
                                          &in.dropouts, advance, &table);
  if (!status.ok())
    return Status::Config(config_path + ": " + status.message());
  const std::size_t end = table.size();
  const std::vector<double>& t_end = detected.t_end_s;
  const std::vector<double>& score = detected.spectral_score;
  const std::vector<double>& threshold = detected.spectral_threshold;
  const std::vector<double>& cutoff = detected.spectral_cutoff_hz;
  const std::vector<uint8_t>& flagged = detected.spectral_flagged;
  const std::vector<uint8_t>& window_flagged =
      detected.spectral_window_flagged;
  in.windows = static_cast<std::int64_t>(t_end.size());
  for (uint8_t f : flagged) in.flagged_windows += f;

  out->scores.insert(out->scores.end(), score.begin(), score.end());
  out->window_flagged.insert(out->window_flagged.end(), window_flagged.begin(),
                     window_flagged.end());

  // Timeline series: score (positive only: log axis) and threshold.
  std::vector<double> positive(score.size());
  for (std::size_t w = 0; w < score.size(); ++w) {
    positive[w] = score[w] > 0.0 ? score[w] : kNaN;
  }
  MinMaxDecimate(t_end, positive, options.timeline_columns, &in.score_t,
                 &in.score_v);
  MinMaxDecimate(t_end, threshold, options.timeline_columns, &in.threshold_t,
                 &in.threshold_v);
  if (config.has_imu() && HasImuColumns(stream, nullptr)) {
    // The IMU residual score of the same windows, as detect scores it.
    VelocityStream shifted;
    const VelocityStream* with_imu = &stream;
    if (config.imu.latency_s != 0.0) {
      shifted = stream;
      status = ShiftImuColumns(config.imu.latency_s, &shifted);
      if (!status.ok()) return status;
      with_imu = &shifted;
    }
    std::vector<double> imu_score;
    status = calib::ImuWindowScores(*with_imu, config.imu.residual,
                                    config.signal.max_gap_periods,
                                    config.ToAnalyzerOptions().WindowSamples(),
                                    t_end, &imu_score);
    if (!status.ok()) return status;
    std::vector<double> ratio(imu_score.size());
    for (std::size_t w = 0; w < imu_score.size(); ++w) {
      const double r = config.imu.Ratio(imu_score[w], detected.speed_mps[w]);
      ratio[w] = r > 0.0 ? r : kNaN;  // A log axis.
    }
    MinMaxDecimate(t_end, ratio, options.timeline_columns, &in.imu_t,
                   &in.imu_ratio);
    in.imu_on = true;
  }
  const double low = FinitePercentile(positive, 0.5);
  if (std::isfinite(low)) {
    double axis_min = std::pow(10.0, std::floor(std::log10(low)));
    for (double th : threshold) {
      if (th > 0.0 && th < axis_min) {
        axis_min = std::pow(10.0, std::floor(std::log10(th)));
      }
    }
    in.score_axis_min = axis_min;
  }
  const double hop_s = config.signal.hop_s;
  in.flagged = MaskIntervals(t_end, flagged, hop_s);
  for (const auto& iv : in.flagged) {
    double peak = 0.0;
    // Windows of the interval have t_end in (first, second].
    const auto lo =
        std::upper_bound(t_end.begin(), t_end.end(), iv.first + 1e-9);
    for (auto it = lo; it != t_end.end() && *it <= iv.second + 1e-9; ++it) {
      peak = std::max(peak, score[it - t_end.begin()]);
    }
    in.flagged_peak.push_back(peak);
  }
  std::vector<uint8_t> faulty(t_end.size());
  for (std::size_t w = 0; w < t_end.size(); ++w) {
    faulty[w] = table.label[begin + w] == kLabelFaulty ? 1 : 0;
  }
  in.faulty_labels = MaskIntervals(t_end, faulty, label_options.window_s);
  Spectrogram(table, begin, end, cutoff, options,
              &in);
  return Status::Ok();
}

}  // namespace

Status AnalyseInputs(const std::vector<ReportInput>& inputs,
                     const DetectorConfig& config,
                     const std::string& config_path,
                     const ReportOptions& options,
                     const ReportProgress& progress, AnalysedInputs* out) {
  for (std::size_t i = 0; i < inputs.size(); ++i) {
    LOSTPLOT_RETURN_IF_ERROR(AnalyseInput(inputs[i], i, config, config_path,
                                          options, progress, out));
  }
  for (int8_t label : out->table.label) {
    out->labelled += label != kLabelUnknown;
  }
  return Status::Ok();
}

PsdMapView BuildPsdMap(const AnalysedInputs& analysed,
                       const DetectorConfig& config) {
  const calib::WindowTable& table = analysed.table;
  const bool any_label_source = analysed.any_label_source;
  PsdMapView view;
  const double bw = config.bin_width_mps;
  int highest_bin = 0;
  for (std::size_t b = 0; b < config.bins.size(); ++b) {
    if (!config.bins[b].extrapolated) highest_bin = static_cast<int>(b);
  }
  for (double s : table.speed_mps) {
    highest_bin = std::max(highest_bin, SaturatingInt(std::floor(s / bw), 0, 400));
  }
  const int map_bins = std::min(highest_bin + 1, 400);
  const int fbins = table.bins;
  std::vector<double> sum_healthy(static_cast<std::size_t>(map_bins) * fbins,
                                  0.0);
  std::vector<double> sum_faulty(sum_healthy.size(), 0.0);
  std::vector<std::int64_t> count_healthy(map_bins, 0),
      count_faulty(map_bins, 0);
  for (std::size_t w = 0; w < table.size(); ++w) {
    const int8_t label = table.label[w];
    const bool is_faulty = label == kLabelFaulty;
    // Without any label source, every window counts as healthy.
    if (label == kLabelUnknown && any_label_source) continue;
    const int b = SaturatingInt(std::floor(table.speed_mps[w] / bw), 0, map_bins - 1);
    double* sum = (is_faulty ? sum_faulty : sum_healthy).data() +
                  static_cast<std::size_t>(b) * fbins;
    const double* psd = table.Psd(w);
    for (int k = 0; k < fbins; ++k) sum[k] += psd[k];
    ++(is_faulty ? count_faulty : count_healthy)[b];
  }
  std::vector<double> all_cells;
  for (int b = 0; b < map_bins; ++b) {
    for (int k = 0; k < fbins; ++k) {
      const std::size_t at = static_cast<std::size_t>(b) * fbins + k;
      if (count_healthy[b])
        all_cells.push_back(Log10Floor(sum_healthy[at] / count_healthy[b]));
      if (count_faulty[b])
        all_cells.push_back(Log10Floor(sum_faulty[at] / count_faulty[b]));
    }
  }

  view.bin_width_mps = bw;
  view.speed_bins = map_bins;
  view.freq_bins = fbins;
  view.freq_bin_width_hz = table.bin_width_hz;
  view.has_labels = any_label_source;
  view.sum_healthy = std::move(sum_healthy);
  view.sum_faulty = std::move(sum_faulty);
  view.count_healthy = std::move(count_healthy);
  view.count_faulty = std::move(count_faulty);
  view.all_cells = std::move(all_cells);
  return view;
}

std::vector<Curve> BuildCurves(const AnalysedInputs& analysed,
                               const DetectorConfig& config,
                               const Evaluation* evaluation,
                               const EvaluationPresence& present,
                               const ReportOptions& options) {
  std::vector<Curve> curves;
  if (analysed.labelled == 0) return curves;
  const calib::WindowTable& table = analysed.table;
  const std::vector<int8_t>& labels = table.label;
  // The config's rule, with its operating point (the windows' own flags).
  Curve primary;
  primary.name = std::string("config: ") + CutoffRuleName(config.cutoff.rule) +
                 " per-bin f_co";
  primary.rule = "config";
  primary.eval = calib::EvaluateScores(analysed.scores, labels, config.fp_rate);
  primary.primary = true;
  const calib::BinaryMetrics op =
      calib::ComputeBinaryMetrics(labels, analysed.window_flagged);
  primary.has_operating_point = true;
  primary.op_precision = op.precision;
  primary.op_recall = op.recall;
  primary.op_threshold = config.threshold_m2_s2;
  curves.push_back(std::move(primary));

  // The cut-off sweep (the evaluation's fixed cut-offs when given), one
  // curve per row that could be scored.
  std::vector<double> sweep_hz;
  if (evaluation && present.sweep) {
    for (const SweepRow& r : evaluation->sweep) {
      if (r.rule == "fixed" && std::isfinite(r.cutoff_hz)) {
        sweep_hz.push_back(r.cutoff_hz);
      }
    }
  } else {
    sweep_hz = options.sweep_hz;
  }
  const bool any_healthy = !calib::HealthyRows(labels).empty();
  for (const SweepRow& row : CutoffSweep(table, config, sweep_hz)) {
    if (!row.ok) continue;
    Curve c;
    c.rule = row.rule;
    if (row.rule == "fixed") {
      char name[48];
      std::snprintf(name, sizeof(name), "fixed %g Hz", row.cutoff_hz);
      c.name = name;
      c.cutoff_hz = row.cutoff_hz;
    } else {
      if (!any_healthy) continue;
      c.name = RuleLabel(row.rule, row.parameter) + " (label-free)";
    }
    c.eval = row.score;
    curves.push_back(std::move(c));
  }
  return curves;
}

TableView BuildTable(const std::vector<Curve>& curves,
                     const Evaluation* evaluation,
                     const std::string& evaluation_path, double fp_rate) {
  TableView table;
  if (evaluation) {
    table.rows = RowsFromEvaluation(*evaluation, fp_rate);
    table.source = "From " + evaluation_path + " (lostplot evaluate).";
    return table;
  }
  if (curves.empty()) return table;
  table.source =
      "Computed by the report from the labelled windows of its inputs.";
  std::vector<TableRow> free_rows;
  for (const Curve& c : curves) {
    if (c.rule == "config") continue;
    TableRow row;
    row.rule = c.rule == "fixed"
                   ? "fixed"
                   : c.name.substr(0, c.name.find(" (label-free)"));
    row.cutoff_hz = c.cutoff_hz;
    row.threshold = c.eval.best.threshold;
    row.pr_auc = c.eval.pr_auc;
    row.precision = c.eval.best.precision;
    row.recall = c.eval.best.recall;
    table.rows.push_back(row);
    if (c.rule != "fixed") {
      free_rows.push_back(FpRateRow(row, fp_rate, c.eval.fp_threshold,
                                    c.eval.fp_precision, c.eval.fp_recall));
    }
  }
  table.rows.insert(table.rows.end(), free_rows.begin(), free_rows.end());
  return table;
}

}  // namespace report

Status ReportOptions::Validate() const {
  if (timeline_columns < 10 || timeline_columns > 1000000) {
    return Status::Invalid("timeline columns must be in [10, 1e6], got " +
                           std::to_string(timeline_columns));
  }
  if (spectrogram_columns < 10 || spectrogram_columns > 100000) {
    return Status::Invalid("spectrogram columns must be in [10, 1e5], got " +
                           std::to_string(spectrogram_columns));
  }
  if (spectrogram_rows < 8 || spectrogram_rows > 4096) {
    return Status::Invalid("spectrogram rows must be in [8, 4096], got " +
                           std::to_string(spectrogram_rows));
  }
  for (double f : sweep_hz) {
    if (!(f >= 0.0) || !std::isfinite(f)) {
      return Status::Invalid("sweep cut-offs must be finite and >= 0 Hz");
    }
  }
  return Status::Ok();
}

void MinMaxDecimate(const std::vector<double>& t, const std::vector<double>& y,
                    int columns, std::vector<double>* t_out,
                    std::vector<double>* y_out) {
  t_out->clear();
  y_out->clear();
  const std::size_t n = std::min(t.size(), y.size());
  if (n <= 2 * static_cast<std::size_t>(std::max(columns, 1))) {
    for (std::size_t i = 0; i < n; ++i) {
      if (!std::isfinite(y[i])) continue;
      t_out->push_back(t[i]);
      y_out->push_back(y[i]);
    }
    return;
  }
  const double t0 = t.front();
  const double span = std::max(t[n - 1] - t0, 1e-300);
  std::size_t i = 0;
  for (int c = 0; c < columns && i < n; ++c) {
    const double column_end = t0 + span * (c + 1) / columns;
    std::size_t lo = n, hi = n;
    for (; i < n && (t[i] <= column_end || c + 1 == columns); ++i) {
      if (!std::isfinite(y[i])) continue;
      if (lo == n || y[i] < y[lo]) lo = i;
      if (hi == n || y[i] > y[hi]) hi = i;
    }
    if (lo == n) continue;
    const std::size_t first = std::min(lo, hi), second = std::max(lo, hi);
    t_out->push_back(t[first]);
    y_out->push_back(y[first]);
    if (second != first) {
      t_out->push_back(t[second]);
      y_out->push_back(y[second]);
    }
  }
}

std::vector<std::pair<double, double>> MaskIntervals(const std::vector<double>& t,
                        const std::vector<uint8_t>& mask, double width_s) {
  report::Intervals out;
  const std::size_t n = std::min(t.size(), mask.size());
  for (std::size_t i = 0; i < n; ++i) {
    if (!mask[i]) continue;
    const double a = t[i] - width_s, b = t[i];
    if (!out.empty() && a <= out.back().second + 1e-9) {
      out.back().second = std::max(out.back().second, b);
    } else {
      out.push_back({a, b});
    }
  }
  return out;
}

}  // namespace lostplot::evaluation
