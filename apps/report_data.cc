#include "report_data.h"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <limits>
#include <string_view>
#include <utility>

#include "lostplot/base/number_format.h"
#include "lostplot/calib/calibrator.h"
#include "lostplot/calib/comparison.h"
#include "lostplot/calib/evaluator.h"
#include "lostplot/base/json_writer.h"
#include "lostplot/calib/labels.h"
#include "report_assets.h"

namespace lostplot::cli {
namespace {

using Intervals = std::vector<std::pair<double, double>>;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// `value` rounded to `digits` significant digits, so that the page's JSON
// stays small (display only; the numbers of record are in the CSV and JSON
// outputs of detect and evaluate).
double Round(double value, int digits = 4) {
  if (!std::isfinite(value) || value == 0.0) return value;
  char b[40];
  std::snprintf(b, sizeof(b), "%.*g", digits, value);
  return std::strtod(b, nullptr);
}

// Times to 1 ms (the hop is 0.1 s), relative digits would lose hours.
double RoundTime(double t_s) { return std::round(t_s * 1000.0) / 1000.0; }

void NumberArray(JsonWriter* j, const std::vector<double>& v, int digits = 4) {
  j->BeginArray();
  for (double x : v) j->Number(Round(x, digits));
  j->EndArray();
}

void TimeArray(JsonWriter* j, const std::vector<double>& v) {
  j->BeginArray();
  for (double x : v) j->Number(RoundTime(x));
  j->EndArray();
}

void IntervalArray(JsonWriter* j, const Intervals& v) {
  j->BeginArray();
  for (const auto& iv : v) {
    j->BeginArray().Number(RoundTime(iv.first)).Number(RoundTime(iv.second));
    j->EndArray();
  }
  j->EndArray();
}

// Percentile (0..100) of the finite values, NaN when there is none.
double FinitePercentile(const std::vector<double>& values, double p) {
  std::vector<double> v;
  v.reserve(values.size());
  for (double x : values) {
    if (std::isfinite(x)) v.push_back(x);
  }
  return calib::Percentile(std::move(v), p);
}

double Log10Floor(double x) { return std::log10(std::max(x, 1e-30)); }

// One PR curve of the page, with its marked points (the F1-optimal one
// and the one at the fp-rate threshold, as `lostplot evaluate` has them).
struct Curve {
  std::string name;
  std::string rule;         // "config", "fixed", "relative", "absolute".
  double cutoff_hz = kNaN;  // Fixed curves only.
  bool primary = false;
  calib::ScoreEvaluation eval;
  // The config's own flags (primary curve only).
  bool has_operating_point = false;
  double op_precision = kNaN, op_recall = kNaN, op_threshold = kNaN;
};

Curve MakeCurve(std::string name, std::string rule, double cutoff_hz,
                const std::vector<double>& scores,
                const std::vector<int8_t>& labels, double fp_rate) {
  Curve c;
  c.name = std::move(name);
  c.rule = std::move(rule);
  c.cutoff_hz = cutoff_hz;
  c.eval = calib::EvaluateScores(scores, labels, fp_rate);
  return c;
}

// Writes a curve's points, thinned to steps of about 0.002 in recall or
// precision (the curve has one point per distinct score).
void WriteCurvePoints(JsonWriter* j, const calib::PrCurve& curve) {
  const std::size_t n = curve.precision.size();
  std::vector<std::size_t> keep;
  double last_r = -1.0, last_p = -1.0;
  for (std::size_t k = 0; k < n; ++k) {
    const double r = curve.recall[k], p = curve.precision[k];
    if (k == 0 || k + 1 == n || std::fabs(r - last_r) > 0.002 ||
        std::fabs(p - last_p) > 0.002) {
      keep.push_back(k);
      last_r = r;
      last_p = p;
    }
  }
  j->Key("recall").BeginArray();
  for (std::size_t k : keep) j->Number(Round(curve.recall[k]));
  j->EndArray();
  j->Key("precision").BeginArray();
  for (std::size_t k : keep) j->Number(Round(curve.precision[k]));
  j->EndArray();
}

// What one input contributes to the page.
struct InputData {
  std::string path, name, label_source;
  std::int64_t samples = 0, windows = 0, flagged_windows = 0;
  double rate_hz = 0.0, t_start_s = 0.0, t_end_s = 0.0;
  std::vector<double> speed_t, speed_v;
  std::vector<double> score_t, score_v, threshold_t, threshold_v;
  double score_axis_min = kNaN;
  Intervals flagged, faulty_labels, dropouts;
  std::vector<double> flagged_peak;
  std::vector<std::pair<Intervals::value_type, std::string>> faults;
  // Spectrogram: columns x rows, log10 PSD (NaN: no window in the column).
  std::vector<double> spec_t, spec_freq_hz, spec_log10, spec_cutoff_hz;
};

std::string BaseName(const std::string& path) {
  const std::size_t slash = path.find_last_of('/');
  return slash == std::string::npos ? path : path.substr(slash + 1);
}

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
                 const ReportOptions& options, InputData* out) {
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

// The rows of the Table I summary.
struct TableRow {
  std::string rule;
  double cutoff_hz = kNaN;
  double threshold = kNaN, pr_auc = kNaN, precision = kNaN, recall = kNaN;
  bool label_free = false;
};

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

double NodeNumber(const YAML::Node& node, const char* key) {
  const YAML::Node v = node[key];
  if (!v || v.IsNull() || !v.IsScalar()) return kNaN;
  try {
    return v.as<double>();
  } catch (const YAML::Exception&) {
    return kNaN;
  }
}

// Table rows from an evaluation JSON's `sweep`: the F1-optimal row of each
// rule, then for the label-free rules the row at the fp-rate threshold.
std::vector<TableRow> RowsFromEvaluation(const YAML::Node& root,
                                         double fp_rate) {
  std::vector<TableRow> rows, label_free;
  const YAML::Node sweep = root["sweep"];
  if (!sweep || !sweep.IsSequence()) return rows;
  for (const YAML::Node& r : sweep) {
    TableRow row;
    const std::string rule =
        r["rule"] && r["rule"].IsScalar() ? r["rule"].as<std::string>() : "?";
    const double parameter = rule == "relative"   ? NodeNumber(r, "fraction")
                             : rule == "absolute" ? NodeNumber(r, "power_m2_s2")
                                                  : kNaN;
    row.rule = rule == "fixed" ? "fixed" : RuleLabel(rule, parameter);
    row.cutoff_hz = rule == "fixed" ? NodeNumber(r, "cutoff_hz") : kNaN;
    row.threshold = NodeNumber(r, "th_f1");
    row.pr_auc = NodeNumber(r, "pr_auc");
    row.precision = NodeNumber(r, "precision");
    row.recall = NodeNumber(r, "recall");
    rows.push_back(row);
    if (rule != "fixed") {
      label_free.push_back(FpRateRow(row, fp_rate, NodeNumber(r, "th_fp_rate"),
                                     NodeNumber(r, "precision_at_fp_rate"),
                                     NodeNumber(r, "recall_at_fp_rate")));
    }
  }
  rows.insert(rows.end(), label_free.begin(), label_free.end());
  return rows;
}

std::string CutoffRuleText(const DetectorConfig& config) {
  char b[96];
  switch (config.cutoff.rule) {
    case CutoffRule::kRelative:
      std::snprintf(b, sizeof(b),
                    "relative: tail power at most %.3g %% of the total",
                    100.0 * config.cutoff.fraction);
      break;
    case CutoffRule::kAbsolute:
      std::snprintf(b, sizeof(b), "absolute: tail power at most %.3g (m/s)²",
                    config.cutoff.power_m2_s2);
      break;
    case CutoffRule::kFixed:
      std::snprintf(b, sizeof(b), "fixed: %.4g Hz", config.cutoff.fixed_hz);
      break;
    case CutoffRule::kDetectable:
      std::snprintf(b, sizeof(b), "detectable: %.4g Hz for every bin",
                    config.bins.empty() ? 0.0 : config.bins.front().cutoff_hz);
      break;
  }
  return b;
}

// Escapes every '<' so that the JSON can sit in a <script> element.
std::string ScriptSafe(const std::string& json) {
  std::string out;
  out.reserve(json.size() + 64);
  for (char ch : json) {
    if (ch == '<') {
      out += "\\u003c";
    } else {
      out += ch;
    }
  }
  return out;
}

}  // namespace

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

Intervals MaskIntervals(const std::vector<double>& t,
                        const std::vector<uint8_t>& mask, double width_s) {
  Intervals out;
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

Status BuildReportJson(const std::vector<ReportInput>& inputs,
                       const DetectorConfig& config,
                       const std::string& config_path,
                       const std::string& evaluation_json,
                       const std::string& evaluation_path,
                       const ReportOptions& options, Progress* progress,
                       std::string* json) {
  Status status = options.Validate();
  if (!status.ok()) return status;
  status = config.Validate();
  if (!status.ok())
    return Status::Config(config_path + ": " + status.message());
  if (inputs.empty()) return Status::Invalid("report needs at least one input");

  // The evaluation JSON, if any (YAML reads JSON).
  // (A default YAML::Node is a defined null, so it converts to true: test
  // have_evaluation, not the node.)
  YAML::Node evaluation;
  const bool have_evaluation = !evaluation_json.empty();
  if (have_evaluation) {
    try {
      evaluation = YAML::Load(evaluation_json);
    } catch (const YAML::Exception& e) {
      return Status::Input(evaluation_path +
                           ": not a JSON document: " + e.what());
    }
    if (!evaluation.IsMap() || !evaluation["pr_auc"]) {
      return Status::Input(evaluation_path +
                           ": not the output of `lostplot evaluate --json` "
                           "(no pr_auc key)");
    }
  }

  // Analyse every input: the detector's decisions and the window table
  // (PSDs and labels) that calibration and evaluation use.
  const calib::LabelOptions label_options;
  calib::WindowTable table;
  std::vector<InputData> data(inputs.size());
  std::vector<std::size_t> table_begin(inputs.size() + 1, 0);
  std::vector<double> all_scores;    // Detector scores, per table row.
  std::vector<uint8_t> all_flagged;  // Detector flags (window alone).
  bool any_label_source = false;
  for (std::size_t i = 0; i < inputs.size(); ++i) {
    const VelocityStream& stream = *inputs[i].stream;
    InputData& in = data[i];
    in.path = inputs[i].path;
    in.name = BaseName(in.path);
    if (progress) progress->Update(static_cast<double>(i), in.name);
    if (stream.size() < 2) {
      return Status::Input(in.path + ": fewer than two samples");
    }
    in.samples = static_cast<std::int64_t>(stream.size());
    in.rate_hz = calib::StreamRateHz(stream);
    in.t_start_s = stream.t_s.front();
    in.t_end_s = stream.t_s.back();
    status = CheckSampleRate(config, in.rate_hz, in.path);
    if (!status.ok()) return status;
    const calib::WindowLabeler labeler(stream, label_options);
    in.label_source = calib::LabelSourceName(labeler.source());
    any_label_source |= labeler.source() != calib::LabelSource::kNone;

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
      advance = [progress, i](double fraction) {
        progress->Update(i + 0.9 * fraction);
      };
    }
    status = calib::AppendComparisonWindows(stream, config, label_options,
                                            static_cast<int>(i), &detected,
                                            &in.dropouts, advance);
    if (!status.ok())
      return Status::Config(config_path + ": " + status.message());
    const std::vector<double>& t_end = detected.t_end_s;
    const std::vector<double>& score = detected.spectral_score;
    const std::vector<double>& threshold = detected.spectral_threshold;
    const std::vector<double>& cutoff = detected.spectral_cutoff_hz;
    const std::vector<uint8_t>& flagged = detected.spectral_flagged;
    const std::vector<uint8_t>& window_flagged =
        detected.spectral_window_flagged;
    in.windows = static_cast<std::int64_t>(t_end.size());
    for (uint8_t f : flagged) in.flagged_windows += f;

    // The same windows with PSDs and labels.
    table_begin[i] = table.size();
    status = calib::AppendWindows(stream, config.ToAnalyzerOptions(),
                                  label_options, static_cast<int>(i), &table);
    if (!status.ok()) return status;
    table_begin[i + 1] = table.size();
    if (table.size() - table_begin[i] != t_end.size()) {
      return Status::Invalid(
          "internal: detector and analyzer disagree on the "
          "windows of " +
          in.path);
    }
    all_scores.insert(all_scores.end(), score.begin(), score.end());
    all_flagged.insert(all_flagged.end(), window_flagged.begin(),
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
    const double hop_s = config.hop_s;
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
      faulty[w] = table.label[table_begin[i] + w] == kLabelFaulty ? 1 : 0;
    }
    in.faulty_labels = MaskIntervals(t_end, faulty, label_options.window_s);
    Spectrogram(table, table_begin[i], table_begin[i + 1], cutoff, options,
                &in);
  }
  if (progress)
    progress->Update(static_cast<double>(inputs.size()) - 0.05, "summary");

  // PSD maps: mean PSD per speed bin, healthy and faulty windows.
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
  std::int64_t labelled = 0;
  for (std::size_t w = 0; w < table.size(); ++w) {
    const int8_t label = table.label[w];
    if (label != kLabelUnknown) ++labelled;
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

  // PR curves: the config's rule, fixed cut-offs, the label-free rules.
  const double nyquist_hz = config.sample_rate_hz / 2.0;
  std::vector<Curve> curves;
  std::vector<TableRow> rows;
  std::string table_source;
  if (labelled > 0) {
    const std::vector<int8_t>& labels = table.label;
    Curve primary =
        MakeCurve(std::string("config: ") + CutoffRuleName(config.cutoff.rule) +
                      " per-bin f_co",
                  "config", kNaN, all_scores, labels, config.fp_rate);
    primary.primary = true;
    const calib::BinaryMetrics op =
        calib::ComputeBinaryMetrics(labels, all_flagged);
    primary.has_operating_point = true;
    primary.op_precision = op.precision;
    primary.op_recall = op.recall;
    primary.op_threshold = config.threshold_m2_s2;
    curves.push_back(std::move(primary));

    std::vector<double> sweep = options.sweep_hz;
    if (have_evaluation && evaluation["sweep"] && evaluation["sweep"].IsSequence()) {
      sweep.clear();
      for (const YAML::Node& r : evaluation["sweep"]) {
        if (r["rule"] && r["rule"].IsScalar() &&
            r["rule"].as<std::string>() == "fixed") {
          const double f = NodeNumber(r, "cutoff_hz");
          if (std::isfinite(f)) sweep.push_back(f);
        }
      }
    }
    for (double f : sweep) {
      if (!(f <= nyquist_hz)) continue;
      char name[48];
      std::snprintf(name, sizeof(name), "fixed %g Hz", f);
      curves.push_back(MakeCurve(name, "fixed", f,
                                 calib::FixedCutoffScores(table, f, nyquist_hz),
                                 labels, config.fp_rate));
    }
    const std::vector<std::size_t> healthy = calib::HealthyRows(labels);
    for (CutoffRule rule : {CutoffRule::kRelative, CutoffRule::kAbsolute}) {
      if (healthy.empty()) break;
      double parameter = kNaN;
      std::vector<double> s;
      const Status learned = calib::LearnedCutoffScores(
          table, healthy, config, rule, &parameter, &s);
      if (!learned.ok()) continue;
      curves.push_back(MakeCurve(
          RuleLabel(CutoffRuleName(rule), parameter) + " (label-free)",
          CutoffRuleName(rule), kNaN, s, labels, config.fp_rate));
    }
    if (!have_evaluation) {
      table_source =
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
        rows.push_back(row);
        if (c.rule != "fixed") {
          free_rows.push_back(FpRateRow(row, config.fp_rate,
                                        c.eval.fp_threshold,
                                        c.eval.fp_precision,
                                        c.eval.fp_recall));
        }
      }
      rows.insert(rows.end(), free_rows.begin(), free_rows.end());
    }
  }
  if (have_evaluation) {
    rows = RowsFromEvaluation(evaluation, config.fp_rate);
    table_source = "From " + evaluation_path + " (lostplot evaluate).";
  }

  // The document.
  JsonWriter j;
  j.BeginObject();
  j.Key("schema").Int(1);
  std::string title = options.title;
  if (title.empty()) {
    title =
        "lostplot report: " +
        (config.estimator.empty() ? BaseName(config_path) : config.estimator);
  }
  j.Key("title").String(title);
  j.Key("tool_version").String(options.tool_version);
  j.Key("created_utc").String(options.created_utc);
  j.Key("command").String(options.command);
  j.Key("library_version").String(report_assets::kReportLibraryVersion);

  // Config and provenance.
  j.Key("config").BeginObject();
  j.Key("path").String(config_path);
  j.Key("estimator").String(config.estimator);
  j.Key("sample_rate_hz").Number(config.sample_rate_hz);
  j.Key("window_s").Number(config.window_s);
  j.Key("hop_s").Number(config.hop_s);
  j.Key("segment_length").Int(config.segment_length);
  j.Key("psd_bin_width_hz").Number(table.bin_width_hz);
  j.Key("bin_width_mps").Number(config.bin_width_mps);
  j.Key("cutoff_rule").String(CutoffRuleName(config.cutoff.rule));
  j.Key("cutoff_rule_text").String(CutoffRuleText(config));
  j.Key("threshold_rule").String(ThresholdRuleName(config.threshold_rule));
  j.Key("fp_rate").Number(config.fp_rate);
  j.Key("threshold_m2_s2").Number(config.threshold_m2_s2);
  if (config.debounce.n > 1) {
    j.Key("debounce")
        .String(std::to_string(config.debounce.k) + " of " +
                std::to_string(config.debounce.n));
  } else {
    j.Key("debounce").Null();
  }
  const Provenance& p = config.provenance;
  j.Key("provenance").BeginObject();
  j.Key("tool_version").String(p.tool_version);
  j.Key("created_utc").String(p.created_utc);
  j.Key("windows").Int(p.windows);
  j.Key("healthy_windows").Int(p.healthy_windows);
  j.Key("excluded_faulty_windows").Int(p.excluded_faulty_windows);
  j.Key("calibration_flagged_fraction").Number(p.calibration_flagged_fraction);
  j.Key("inputs").BeginArray();
  for (const InputProvenance& in : p.inputs) {
    j.BeginObject();
    j.Key("path").String(in.path);
    j.Key("sha256").String(in.sha256);
    j.Key("samples").Int(in.samples);
    j.Key("windows").Int(in.windows);
    j.Key("healthy_windows").Int(in.healthy_windows);
    j.EndObject();
  }
  j.EndArray();
  j.EndObject();
  j.EndObject();

  // Calibration table.
  j.Key("calibration").BeginObject();
  std::vector<double> smin, smax, cut, thr, nwin;
  for (std::size_t b = 0; b < config.bins.size(); ++b) {
    const SpeedBin& bin = config.bins[b];
    smin.push_back(bin.speed_min_mps);
    smax.push_back(bin.speed_max_mps);
    cut.push_back(bin.cutoff_hz);
    thr.push_back(config.BinThreshold(static_cast<int>(b)));
    nwin.push_back(static_cast<double>(bin.healthy_windows));
  }
  j.Key("speed_min_mps");
  NumberArray(&j, smin, 6);
  j.Key("speed_max_mps");
  NumberArray(&j, smax, 6);
  j.Key("cutoff_hz");
  NumberArray(&j, cut, 6);
  j.Key("threshold_m2_s2");
  NumberArray(&j, thr, 6);
  j.Key("healthy_windows");
  NumberArray(&j, nwin, 15);
  j.Key("extrapolated").BeginArray();
  for (const SpeedBin& bin : config.bins) j.Int(bin.extrapolated ? 1 : 0);
  j.EndArray();
  j.Key("source").BeginArray();
  for (const SpeedBin& bin : config.bins)
    j.String(BinSourceName(bin.cutoff_source));
  j.EndArray();
  j.EndObject();

  // PSD maps.
  j.Key("psd_map").BeginObject();
  j.Key("bin_width_mps").Number(bw);
  j.Key("has_labels").Bool(any_label_source);
  j.Key("log10_min").Number(Round(FinitePercentile(all_cells, 1.0), 3));
  j.Key("log10_max").Number(Round(FinitePercentile(all_cells, 99.9), 3));
  std::vector<double> freq(fbins), speeds(map_bins);
  for (int k = 0; k < fbins; ++k) freq[k] = k * table.bin_width_hz;
  for (int b = 0; b < map_bins; ++b) speeds[b] = b * bw;
  j.Key("freq_hz");
  NumberArray(&j, freq, 6);
  j.Key("speed_min_mps");
  NumberArray(&j, speeds, 6);
  for (int cls = 0; cls < 2; ++cls) {
    const std::vector<double>& sum = cls == 0 ? sum_healthy : sum_faulty;
    const std::vector<std::int64_t>& count =
        cls == 0 ? count_healthy : count_faulty;
    j.Key(cls == 0 ? "healthy" : "faulty").BeginObject();
    std::int64_t total = 0;
    for (std::int64_t c : count) total += c;
    j.Key("windows").Int(total);
    j.Key("counts").BeginArray();
    for (std::int64_t c : count) j.Int(c);
    j.EndArray();
    j.Key("log10_psd").BeginArray();
    for (int b = 0; b < map_bins; ++b) {
      if (count[b] == 0) {
        j.Null();
        continue;
      }
      j.BeginArray();
      for (int k = 0; k < fbins; ++k) {
        j.Number(Round(
            Log10Floor(sum[static_cast<std::size_t>(b) * fbins + k] / count[b]),
            3));
      }
      j.EndArray();
    }
    j.EndArray();
    j.EndObject();
  }
  j.EndObject();

  // Inputs.
  j.Key("inputs").BeginArray();
  for (const InputData& in : data) {
    j.BeginObject();
    j.Key("name").String(in.name);
    j.Key("path").String(in.path);
    j.Key("samples").Int(in.samples);
    j.Key("rate_hz").Number(in.rate_hz);
    j.Key("t_start_s").Number(RoundTime(in.t_start_s));
    j.Key("t_end_s").Number(RoundTime(in.t_end_s));
    j.Key("duration_s").Number(Round(in.t_end_s - in.t_start_s, 6));
    j.Key("windows").Int(in.windows);
    j.Key("flagged_windows").Int(in.flagged_windows);
    j.Key("label_source").String(in.label_source);
    j.Key("score_axis_min").Number(in.score_axis_min);
    j.Key("speed").BeginObject().Key("t");
    TimeArray(&j, in.speed_t);
    j.Key("v");
    NumberArray(&j, in.speed_v);
    j.EndObject();
    j.Key("windows_series").BeginObject().Key("t");
    TimeArray(&j, in.score_t);
    j.Key("score");
    NumberArray(&j, in.score_v);
    j.EndObject();
    j.Key("threshold").BeginObject().Key("t");
    TimeArray(&j, in.threshold_t);
    j.Key("v");
    NumberArray(&j, in.threshold_v);
    j.EndObject();
    j.Key("flagged").BeginArray();
    for (std::size_t k = 0; k < in.flagged.size(); ++k) {
      j.BeginArray()
          .Number(RoundTime(in.flagged[k].first))
          .Number(RoundTime(in.flagged[k].second))
          .Number(Round(in.flagged_peak[k]));
      j.EndArray();
    }
    j.EndArray();
    j.Key("faulty_labels");
    IntervalArray(&j, in.faulty_labels);
    j.Key("dropouts");
    IntervalArray(&j, in.dropouts);
    j.Key("faults").BeginArray();
    for (const auto& f : in.faults) {
      j.BeginArray()
          .Number(RoundTime(f.first.first))
          .Number(RoundTime(f.first.second))
          .String(f.second);
      j.EndArray();
    }
    j.EndArray();
    j.Key("spectrogram").BeginObject();
    j.Key("t");
    TimeArray(&j, in.spec_t);
    j.Key("freq_hz");
    NumberArray(&j, in.spec_freq_hz, 6);
    j.Key("log10_min").Number(Round(FinitePercentile(in.spec_log10, 2.0), 3));
    j.Key("log10_max").Number(Round(FinitePercentile(in.spec_log10, 99.9), 3));
    j.Key("log10_psd");
    NumberArray(&j, in.spec_log10, 3);
    j.Key("cutoff_hz");
    NumberArray(&j, in.spec_cutoff_hz, 4);
    j.EndObject();
    j.EndObject();
  }
  j.EndArray();

  // PR curves and the table.
  j.Key("pr").BeginObject();
  j.Key("available").Bool(!curves.empty());
  j.Key("fp_rate").Number(config.fp_rate);
  j.Key("labelled_windows").Int(labelled);
  j.Key("curves").BeginArray();
  for (const Curve& c : curves) {
    j.BeginObject();
    j.Key("name").String(c.name);
    j.Key("rule").String(c.rule);
    j.Key("cutoff_hz").Number(c.cutoff_hz);
    j.Key("primary").Bool(c.primary);
    j.Key("pr_auc").Number(c.eval.pr_auc);
    WriteCurvePoints(&j, c.eval.curve);
    if (c.eval.best.f1 > 0.0) {
      j.Key("best_f1").BeginObject();
      j.Key("threshold").Number(c.eval.best.threshold);
      j.Key("precision").Number(c.eval.best.precision);
      j.Key("recall").Number(c.eval.best.recall);
      j.Key("f1").Number(c.eval.best.f1);
      j.EndObject();
    } else {
      j.Key("best_f1").Null();
    }
    if (std::isfinite(c.eval.fp_threshold) &&
        std::isfinite(c.eval.fp_precision)) {
      j.Key("fp_point").BeginObject();
      j.Key("threshold").Number(c.eval.fp_threshold);
      j.Key("precision").Number(c.eval.fp_precision);
      j.Key("recall").Number(c.eval.fp_recall);
      j.Key("false_positive_rate").Number(c.eval.fp_false_positive_rate);
      j.EndObject();
    } else {
      j.Key("fp_point").Null();
    }
    if (c.has_operating_point) {
      j.Key("operating_point").BeginObject();
      j.Key("threshold").Number(c.op_threshold);
      j.Key("precision").Number(c.op_precision);
      j.Key("recall").Number(c.op_recall);
      j.EndObject();
    } else {
      j.Key("operating_point").Null();
    }
    j.EndObject();
  }
  j.EndArray();
  j.EndObject();
  j.Key("table").BeginObject();
  j.Key("source").String(table_source);
  j.Key("rows").BeginArray();
  for (const TableRow& r : rows) {
    j.BeginObject();
    j.Key("rule").String(r.rule);
    j.Key("cutoff_hz").Number(r.cutoff_hz);
    j.Key("threshold").Number(r.threshold);
    j.Key("pr_auc").Number(r.pr_auc);
    j.Key("precision").Number(r.precision);
    j.Key("recall").Number(r.recall);
    j.Key("label_free").Bool(r.label_free);
    j.EndObject();
  }
  j.EndArray();
  j.EndObject();
  j.Key("evaluation_path").String(evaluation_path);
  if (have_evaluation) {
    j.Key("evaluation").BeginObject();
    for (const char* key : {"windows", "positives", "precision", "recall", "f1",
                            "false_positive_rate", "pr_auc"}) {
      j.Key(key).Number(NodeNumber(evaluation, key));
    }
    if (evaluation["best_f1"] && evaluation["best_f1"].IsMap()) {
      j.Key("best_f1").BeginObject();
      for (const char* key : {"threshold", "precision", "recall", "f1"}) {
        j.Key(key).Number(NodeNumber(evaluation["best_f1"], key));
      }
      j.EndObject();
    }
    if (evaluation["events"] && evaluation["events"].IsMap()) {
      j.Key("events").BeginObject();
      for (const char* key :
           {"count", "detected", "median_latency_s", "p90_latency_s"}) {
        j.Key(key).Number(NodeNumber(evaluation["events"], key));
      }
      j.EndObject();
    }
    j.EndObject();
  } else {
    j.Key("evaluation").Null();
  }
  j.EndObject();
  *json = ScriptSafe(j.str());
  if (progress) progress->Update(static_cast<double>(inputs.size()));
  return Status::Ok();
}

bool ReportFrontEndAvailable() { return report_assets::kReportLibrarySize > 0; }

Status RenderReportHtml(const std::string& json, std::string* html) {
  if (!ReportFrontEndAvailable()) {
    return Status::Unavailable(
        "report: the charting library was not found when lostplot was built; "
        "install it with `scripts/setup` (or `npm ci` in apps/report), then "
        "rebuild lostplot");
  }
  const std::string_view page(
      reinterpret_cast<const char*>(report_assets::kReportTemplate),
      report_assets::kReportTemplateSize);
  const std::string_view library(
      reinterpret_cast<const char*>(report_assets::kReportLibrary),
      report_assets::kReportLibrarySize);
  const std::string_view script(
      reinterpret_cast<const char*>(report_assets::kReportScript),
      report_assets::kReportScriptSize);
  // Each marker once, in the template only (never inside inserted text).
  const std::pair<std::string_view, std::string_view> parts[] = {
      {"@@LOSTPLOT_DATA@@", json},
      {"@@LOSTPLOT_ECHARTS@@", library},
      {"@@LOSTPLOT_REPORT_JS@@", script}};
  std::string out;
  out.reserve(page.size() + json.size() + library.size() + script.size());
  std::size_t at = 0;
  for (const auto& [marker, text] : parts) {
    const std::size_t found = page.find(marker, at);
    if (found == std::string_view::npos) {
      return Status::Invalid("internal: report template lacks " +
                             std::string(marker));
    }
    out.append(page.substr(at, found - at));
    out.append(text);
    at = found + marker.size();
  }
  out.append(page.substr(at));
  *html = std::move(out);
  return Status::Ok();
}

}  // namespace lostplot::cli
