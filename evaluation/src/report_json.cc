#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>

#include "lostplot/base/json_writer.h"
#include "lostplot/evaluation/report.h"
#include "report_model.h"

namespace lostplot::evaluation {
namespace report {
namespace {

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

// The views, each written as members of the open document.
void WriteHeader(const DetectorConfig& config, const std::string& config_path,
                 const ReportOptions& options, JsonWriter* j) {
  // The document.
  j->Key("schema").Int(1);
  std::string title = options.title;
  if (title.empty()) {
    title =
        "lostplot report: " +
        (config.estimator.empty() ? BaseName(config_path) : config.estimator);
  }
  j->Key("title").String(title);
  j->Key("tool_version").String(options.tool_version);
  j->Key("created_utc").String(options.created_utc);
  j->Key("command").String(options.command);
  j->Key("library_version").String(options.library_version);

}

void WriteConfigView(const DetectorConfig& config,
                     const std::string& config_path,
                     const calib::WindowTable& table, JsonWriter* j) {
  // Config and provenance.
  j->Key("config").BeginObject();
  j->Key("path").String(config_path);
  j->Key("estimator").String(config.estimator);
  j->Key("sample_rate_hz").Number(config.signal.sample_rate_hz);
  j->Key("window_s").Number(config.signal.window_s);
  j->Key("hop_s").Number(config.signal.hop_s);
  j->Key("segment_length").Int(config.signal.segment_length);
  j->Key("psd_bin_width_hz").Number(table.bin_width_hz);
  j->Key("bin_width_mps").Number(config.bin_width_mps);
  j->Key("cutoff_rule").String(CutoffRuleName(config.cutoff.rule));
  j->Key("cutoff_rule_text").String(CutoffRuleText(config));
  j->Key("threshold_rule").String(ThresholdRuleName(config.threshold_rule));
  j->Key("fp_rate").Number(config.fp_rate);
  j->Key("threshold_m2_s2").Number(config.threshold_m2_s2);
  if (config.debounce.n > 1) {
    j->Key("debounce")
        .String(std::to_string(config.debounce.k) + " of " +
                std::to_string(config.debounce.n));
  } else {
    j->Key("debounce").Null();
  }
  const Provenance& p = config.provenance;
  j->Key("provenance").BeginObject();
  j->Key("tool_version").String(p.tool_version);
  j->Key("created_utc").String(p.created_utc);
  j->Key("windows").Int(p.windows);
  j->Key("healthy_windows").Int(p.healthy_windows);
  j->Key("excluded_faulty_windows").Int(p.excluded_faulty_windows);
  j->Key("calibration_flagged_fraction").Number(p.calibration_flagged_fraction);
  j->Key("inputs").BeginArray();
  for (const InputProvenance& in : p.inputs) {
    j->BeginObject();
    j->Key("path").String(in.path);
    j->Key("sha256").String(in.sha256);
    j->Key("samples").Int(in.samples);
    j->Key("windows").Int(in.windows);
    j->Key("healthy_windows").Int(in.healthy_windows);
    j->EndObject();
  }
  j->EndArray();
  j->EndObject();
  j->EndObject();

}

void WriteCalibrationView(const DetectorConfig& config, JsonWriter* j) {
  // Calibration table.
  j->Key("calibration").BeginObject();
  std::vector<double> smin, smax, cut, thr, nwin;
  for (std::size_t b = 0; b < config.bins.size(); ++b) {
    const SpeedBin& bin = config.bins[b];
    smin.push_back(bin.speed_min_mps);
    smax.push_back(bin.speed_max_mps);
    cut.push_back(bin.cutoff_hz);
    thr.push_back(config.BinThreshold(static_cast<int>(b)));
    nwin.push_back(static_cast<double>(bin.healthy_windows));
  }
  j->Key("speed_min_mps");
  NumberArray(j, smin, 6);
  j->Key("speed_max_mps");
  NumberArray(j, smax, 6);
  j->Key("cutoff_hz");
  NumberArray(j, cut, 6);
  j->Key("threshold_m2_s2");
  NumberArray(j, thr, 6);
  j->Key("healthy_windows");
  NumberArray(j, nwin, 15);
  j->Key("extrapolated").BeginArray();
  for (const SpeedBin& bin : config.bins) j->Int(bin.extrapolated ? 1 : 0);
  j->EndArray();
  j->Key("source").BeginArray();
  for (const SpeedBin& bin : config.bins)
    j->String(BinSourceName(bin.cutoff_source));
  j->EndArray();
  j->EndObject();

}

void WritePsdMapView(const PsdMapView& map, JsonWriter* j) {
  const double bw = map.bin_width_mps;
  const bool any_label_source = map.has_labels;
  const int fbins = map.freq_bins, map_bins = map.speed_bins;
  const std::vector<double>& all_cells = map.all_cells;
  const std::vector<double>& sum_healthy = map.sum_healthy;
  const std::vector<double>& sum_faulty = map.sum_faulty;
  const std::vector<std::int64_t>& count_healthy = map.count_healthy;
  const std::vector<std::int64_t>& count_faulty = map.count_faulty;
  // PSD maps.
  j->Key("psd_map").BeginObject();
  j->Key("bin_width_mps").Number(bw);
  j->Key("has_labels").Bool(any_label_source);
  j->Key("log10_min").Number(Round(FinitePercentile(all_cells, 1.0), 3));
  j->Key("log10_max").Number(Round(FinitePercentile(all_cells, 99.9), 3));
  std::vector<double> freq(fbins), speeds(map_bins);
  for (int k = 0; k < fbins; ++k) freq[k] = k * map.freq_bin_width_hz;
  for (int b = 0; b < map_bins; ++b) speeds[b] = b * bw;
  j->Key("freq_hz");
  NumberArray(j, freq, 6);
  j->Key("speed_min_mps");
  NumberArray(j, speeds, 6);
  for (int cls = 0; cls < 2; ++cls) {
    const std::vector<double>& sum = cls == 0 ? sum_healthy : sum_faulty;
    const std::vector<std::int64_t>& count =
        cls == 0 ? count_healthy : count_faulty;
    j->Key(cls == 0 ? "healthy" : "faulty").BeginObject();
    std::int64_t total = 0;
    for (std::int64_t c : count) total += c;
    j->Key("windows").Int(total);
    j->Key("counts").BeginArray();
    for (std::int64_t c : count) j->Int(c);
    j->EndArray();
    j->Key("log10_psd").BeginArray();
    for (int b = 0; b < map_bins; ++b) {
      if (count[b] == 0) {
        j->Null();
        continue;
      }
      j->BeginArray();
      for (int k = 0; k < fbins; ++k) {
        j->Number(Round(
            Log10Floor(sum[static_cast<std::size_t>(b) * fbins + k] / count[b]),
            3));
      }
      j->EndArray();
    }
    j->EndArray();
    j->EndObject();
  }
  j->EndObject();

}

void WriteInputsView(const std::vector<InputView>& data, JsonWriter* j) {
  // Inputs.
  j->Key("inputs").BeginArray();
  for (const InputView& in : data) {
    j->BeginObject();
    j->Key("name").String(in.name);
    j->Key("path").String(in.path);
    j->Key("samples").Int(in.samples);
    j->Key("rate_hz").Number(in.rate_hz);
    j->Key("t_start_s").Number(RoundTime(in.t_start_s));
    j->Key("t_end_s").Number(RoundTime(in.t_end_s));
    j->Key("duration_s").Number(Round(in.t_end_s - in.t_start_s, 6));
    j->Key("windows").Int(in.windows);
    j->Key("flagged_windows").Int(in.flagged_windows);
    j->Key("label_source").String(in.label_source);
    j->Key("score_axis_min").Number(in.score_axis_min);
    j->Key("speed").BeginObject().Key("t");
    TimeArray(j, in.speed_t);
    j->Key("v");
    NumberArray(j, in.speed_v);
    j->EndObject();
    j->Key("windows_series").BeginObject().Key("t");
    TimeArray(j, in.score_t);
    j->Key("score");
    NumberArray(j, in.score_v);
    j->EndObject();
    j->Key("threshold").BeginObject().Key("t");
    TimeArray(j, in.threshold_t);
    j->Key("v");
    NumberArray(j, in.threshold_v);
    j->EndObject();
    if (in.imu_on) {
      // Only with the IMU channel, so that other reports stay as they were.
      j->Key("imu_series").BeginObject().Key("t");
      TimeArray(j, in.imu_t);
      j->Key("ratio");
      NumberArray(j, in.imu_ratio);
      j->EndObject();
    }
    j->Key("flagged").BeginArray();
    for (std::size_t k = 0; k < in.flagged.size(); ++k) {
      j->BeginArray()
          .Number(RoundTime(in.flagged[k].first))
          .Number(RoundTime(in.flagged[k].second))
          .Number(Round(in.flagged_peak[k]));
      j->EndArray();
    }
    j->EndArray();
    j->Key("faulty_labels");
    IntervalArray(j, in.faulty_labels);
    j->Key("dropouts");
    IntervalArray(j, in.dropouts);
    j->Key("faults").BeginArray();
    for (const auto& f : in.faults) {
      j->BeginArray()
          .Number(RoundTime(f.first.first))
          .Number(RoundTime(f.first.second))
          .String(f.second);
      j->EndArray();
    }
    j->EndArray();
    j->Key("spectrogram").BeginObject();
    j->Key("t");
    TimeArray(j, in.spec_t);
    j->Key("freq_hz");
    NumberArray(j, in.spec_freq_hz, 6);
    j->Key("log10_min").Number(Round(FinitePercentile(in.spec_log10, 2.0), 3));
    j->Key("log10_max").Number(Round(FinitePercentile(in.spec_log10, 99.9), 3));
    j->Key("log10_psd");
    NumberArray(j, in.spec_log10, 3);
    j->Key("cutoff_hz");
    NumberArray(j, in.spec_cutoff_hz, 4);
    j->EndObject();
    j->EndObject();
  }
  j->EndArray();

}

void WritePrView(const std::vector<Curve>& curves, double fp_rate,
                 std::int64_t labelled, JsonWriter* j) {
  // PR curves and the table.
  j->Key("pr").BeginObject();
  j->Key("available").Bool(!curves.empty());
  j->Key("fp_rate").Number(fp_rate);
  j->Key("labelled_windows").Int(labelled);
  j->Key("curves").BeginArray();
  for (const Curve& c : curves) {
    j->BeginObject();
    j->Key("name").String(c.name);
    j->Key("rule").String(c.rule);
    j->Key("cutoff_hz").Number(c.cutoff_hz);
    j->Key("primary").Bool(c.primary);
    j->Key("pr_auc").Number(c.eval.pr_auc);
    WriteCurvePoints(j, c.eval.curve);
    if (c.eval.best.f1 > 0.0) {
      j->Key("best_f1").BeginObject();
      j->Key("threshold").Number(c.eval.best.threshold);
      j->Key("precision").Number(c.eval.best.precision);
      j->Key("recall").Number(c.eval.best.recall);
      j->Key("f1").Number(c.eval.best.f1);
      j->EndObject();
    } else {
      j->Key("best_f1").Null();
    }
    if (std::isfinite(c.eval.fp_threshold) &&
        std::isfinite(c.eval.fp_precision)) {
      j->Key("fp_point").BeginObject();
      j->Key("threshold").Number(c.eval.fp_threshold);
      j->Key("precision").Number(c.eval.fp_precision);
      j->Key("recall").Number(c.eval.fp_recall);
      j->Key("false_positive_rate").Number(c.eval.fp_false_positive_rate);
      j->EndObject();
    } else {
      j->Key("fp_point").Null();
    }
    if (c.has_operating_point) {
      j->Key("operating_point").BeginObject();
      j->Key("threshold").Number(c.op_threshold);
      j->Key("precision").Number(c.op_precision);
      j->Key("recall").Number(c.op_recall);
      j->EndObject();
    } else {
      j->Key("operating_point").Null();
    }
    j->EndObject();
  }
  j->EndArray();
  j->EndObject();
}

void WriteTableView(const TableView& table, JsonWriter* j) {
  j->Key("table").BeginObject();
  j->Key("source").String(table.source);
  j->Key("rows").BeginArray();
  for (const TableRow& r : table.rows) {
    j->BeginObject();
    j->Key("rule").String(r.rule);
    j->Key("cutoff_hz").Number(r.cutoff_hz);
    j->Key("threshold").Number(r.threshold);
    j->Key("pr_auc").Number(r.pr_auc);
    j->Key("precision").Number(r.precision);
    j->Key("recall").Number(r.recall);
    j->Key("label_free").Bool(r.label_free);
    j->EndObject();
  }
  j->EndArray();
  j->EndObject();
}

void WriteEvaluationView(const Evaluation* evaluation,
                         const EvaluationPresence& present,
                         const std::string& evaluation_path, JsonWriter* j) {
  j->Key("evaluation_path").String(evaluation_path);
  if (evaluation) {
    const calib::BinaryMetrics& m = evaluation->metrics;
    j->Key("evaluation").BeginObject();
    j->Key("windows").Number(static_cast<double>(m.windows));
    j->Key("positives").Number(static_cast<double>(m.positives));
    j->Key("precision").Number(m.precision);
    j->Key("recall").Number(m.recall);
    j->Key("f1").Number(m.f1);
    j->Key("false_positive_rate").Number(m.false_positive_rate);
    j->Key("pr_auc").Number(evaluation->pr_auc);
    if (present.best_f1) {
      const calib::BestF1& b = evaluation->best_f1;
      j->Key("best_f1").BeginObject();
      j->Key("threshold").Number(b.threshold);
      j->Key("precision").Number(b.precision);
      j->Key("recall").Number(b.recall);
      j->Key("f1").Number(b.f1);
      j->EndObject();
    }
    if (present.events) {
      const calib::EventMetrics& e = evaluation->events;
      j->Key("events").BeginObject();
      j->Key("count").Number(e.count);
      j->Key("detected").Number(e.detected);
      j->Key("median_latency_s").Number(e.median_latency_s);
      j->Key("p90_latency_s").Number(e.p90_latency_s);
      j->EndObject();
    }
    j->EndObject();
  } else {
    j->Key("evaluation").Null();
  }
}

}  // namespace
}  // namespace report

Status BuildReportJson(const std::vector<ReportInput>& inputs,
                       const DetectorConfig& config,
                       const std::string& config_path,
                       const Evaluation* evaluation,
                       const EvaluationPresence& present,
                       const std::string& evaluation_path,
                       const ReportOptions& options,
                       const ReportProgress& progress, std::string* json) {
  using namespace report;  // NOLINT: the model's builders and writers.
  LOSTPLOT_RETURN_IF_ERROR(options.Validate());
  Status status = config.Validate();
  if (!status.ok())
    return Status::Config(config_path + ": " + status.message());
  if (inputs.empty()) return Status::Invalid("report needs at least one input");

  // The model: one builder per view.
  AnalysedInputs analysed;
  LOSTPLOT_RETURN_IF_ERROR(
      AnalyseInputs(inputs, config, config_path, options, progress, &analysed));
  if (progress) progress(static_cast<double>(inputs.size()) - 0.05, "summary");
  const PsdMapView psd_map = BuildPsdMap(analysed, config);
  const std::vector<Curve> curves =
      BuildCurves(analysed, config, evaluation, present, options);
  const TableView table =
      BuildTable(curves, evaluation, evaluation_path, config.fp_rate);

  // The document, view by view.
  JsonWriter j;
  j.BeginObject();
  WriteHeader(config, config_path, options, &j);
  WriteConfigView(config, config_path, analysed.table, &j);
  WriteCalibrationView(config, &j);
  WritePsdMapView(psd_map, &j);
  WriteInputsView(analysed.views, &j);
  WritePrView(curves, config.fp_rate, analysed.labelled, &j);
  WriteTableView(table, &j);
  WriteEvaluationView(evaluation, present, evaluation_path, &j);
  j.EndObject();
  *json = ScriptSafe(j.str());
  if (progress) progress(static_cast<double>(inputs.size()), {});
  return Status::Ok();
}

}  // namespace lostplot::evaluation
