// YAML reading and writing of the detector config. With yaml_reader.cc, the
// only unit of the detector library that uses yaml-cpp.
//
// Reading walks the document with a list of allowed keys at every level
// (YamlReader, in the detector config's wording), so that unknown keys, wrong
// types and out-of-range values are errors naming the key and its line.
// Writing is done by hand (not with YAML::Emitter) to put a comment with unit
// and range beside every key and to write numbers in shortest round-trip form.
#include <yaml-cpp/yaml.h>

#include <cmath>
#include <limits>
#include <string>

#include "lostplot/detector/detector_config.h"
#include "lostplot/base/file_io.h"
#include "lostplot/base/number_format.h"
#include "lostplot/base/yaml_reader.h"

namespace lostplot {
namespace {

constexpr double kBig = 1e12;

Status ParseCurve(const YamlReader& r, const YAML::Node& node,
                  const std::string& key, MonotoneCurve* curve) {
  LOSTPLOT_RETURN_IF_ERROR(
      r.Map(node, key, {"offset", "direction", "width_mps", "knots_mps",
                        "increments"}));
  LOSTPLOT_RETURN_IF_ERROR(
      r.Number(node, key, "offset", true, -kBig, kBig, &curve->offset));
  LOSTPLOT_RETURN_IF_ERROR(
      r.Integer(node, key, "direction", false, -1, 1, &curve->direction));
  if (curve->direction == 0) {
    return r.Error(node["direction"], key + ".direction", "must be 1 or -1, got 0");
  }
  LOSTPLOT_RETURN_IF_ERROR(
      r.Number(node, key, "width_mps", true, 1e-9, 1e3, &curve->width_mps));
  LOSTPLOT_RETURN_IF_ERROR(r.NumberList(node, key, "knots_mps", &curve->knots_mps));
  LOSTPLOT_RETURN_IF_ERROR(
      r.NumberList(node, key, "increments", &curve->increments));
  if (curve->knots_mps.size() != curve->increments.size()) {
    return r.Error(node["increments"], key + ".increments",
                   "must have as many entries as knots_mps");
  }
  for (std::size_t i = 0; i < curve->increments.size(); ++i) {
    if (curve->increments[i] < 0.0) {
      return r.Error(node["increments"][i],
                     key + ".increments[" + std::to_string(i) + "]",
                     "must be >= 0 (the curve is monotone), got " +
                         FormatNumber(curve->increments[i]));
    }
  }
  return Status::Ok();
}

// The optional speed_min_mps and speed_max_mps of bin b of a table of
// width bin_width_mps (default b w and (b + 1) w), which must be those.
Status BinRange(const YamlReader& r, const YAML::Node& row,
                const std::string& key, std::size_t b, double bin_width_mps,
                double* lo, double* hi) {
  *lo = b * bin_width_mps;
  *hi = (b + 1) * bin_width_mps;
  LOSTPLOT_RETURN_IF_ERROR(r.Number(row, key, "speed_min_mps", false, 0, kBig, lo));
  LOSTPLOT_RETURN_IF_ERROR(r.Number(row, key, "speed_max_mps", false, 0, kBig, hi));
  const double tolerance = 1e-9 * std::max(1.0, *hi);
  if (std::fabs(*lo - b * bin_width_mps) > tolerance ||
      std::fabs(*hi - (b + 1) * bin_width_mps) > tolerance) {
    return r.Error(row, key,
                   "bins must be contiguous from 0 m/s with width " +
                       FormatNumber(bin_width_mps) + ": expected [" +
                       FormatNumber(b * bin_width_mps) + ", " +
                       FormatNumber((b + 1) * bin_width_mps) + ")");
  }
  return Status::Ok();
}

// The `imu:` block (configs/detector/example.yaml); its bins have the
// velocity channel's width.
Status ParseImu(const YamlReader& r, const YAML::Node& node,
                double bin_width_mps, ImuChannelSpec* imu) {
  ImuChannelSpec spec;
  spec.bin_width_mps = bin_width_mps;
  LOSTPLOT_RETURN_IF_ERROR(
      r.Map(node, "imu", {"gravity_mps2", "bias_horizon_s", "latency_s",
                          "threshold", "joint_threshold", "healthy_windows",
                          "tail_step_decades", "velocity_tail_log10",
                          "imu_tail_log10", "bins"}));
  LOSTPLOT_RETURN_IF_ERROR(r.Number(node, "imu", "gravity_mps2", false, 9,
                                    10.5, &spec.residual.gravity_mps2));
  LOSTPLOT_RETURN_IF_ERROR(r.Number(node, "imu", "bias_horizon_s", false, 1,
                                    600, &spec.residual.bias_horizon_s));
  LOSTPLOT_RETURN_IF_ERROR(
      r.Number(node, "imu", "latency_s", false, -1, 1, &spec.latency_s));
  LOSTPLOT_RETURN_IF_ERROR(
      r.Number(node, "imu", "threshold", true, 1e-300, kBig, &spec.threshold));
  LOSTPLOT_RETURN_IF_ERROR(r.Number(node, "imu", "joint_threshold", true,
                                    1e-300, kBig, &spec.joint_threshold));
  LOSTPLOT_RETURN_IF_ERROR(r.Integer(node, "imu", "healthy_windows", false, 0,
                                     1e15, &spec.healthy_windows));
  double step = spec.imu_tail.step_decades;
  LOSTPLOT_RETURN_IF_ERROR(
      r.Number(node, "imu", "tail_step_decades", false, 1e-3, 1, &step));
  spec.velocity_tail.step_decades = spec.imu_tail.step_decades = step;
  for (auto [key, table] : {std::pair{"velocity_tail_log10", &spec.velocity_tail},
                            std::pair{"imu_tail_log10", &spec.imu_tail}}) {
    if (!node[key].IsDefined()) {
      return r.Error(node, std::string("imu.") + key,
                     "missing (required; a config from before the tail tables: "
                     "calibrate again)");
    }
    LOSTPLOT_RETURN_IF_ERROR(r.NumberList(node, "imu", key, &table->log10_ratio));
    if (table->log10_ratio.empty()) {
      return r.Error(node[key], std::string("imu.") + key, "expected a non-empty list");
    }
    for (std::size_t k = 1; k < table->log10_ratio.size(); ++k) {
      if (table->log10_ratio[k] < table->log10_ratio[k - 1]) {
        return r.Error(node[key], std::string("imu.") + key,
                       "entry " + std::to_string(k) + " (" +
                           FormatNumber(table->log10_ratio[k]) +
                           ") is below the entry before: must be non-decreasing");
      }
    }
  }
  const YAML::Node bins = node["bins"];
  if (!bins.IsDefined()) return r.Error(node, "imu.bins", "missing (required)");
  if (!bins.IsSequence() || bins.size() == 0) {
    return r.Error(bins, "imu.bins", "expected a non-empty list of bins");
  }
  for (std::size_t b = 0; b < bins.size(); ++b) {
    const YAML::Node row = bins[b];
    const std::string key = "imu.bins[" + std::to_string(b) + "]";
    LOSTPLOT_RETURN_IF_ERROR(r.Map(
        row, key,
        {"speed_min_mps", "speed_max_mps", "median_score_m2_s4", "extrapolated"}));
    double lo = 0.0, hi = 0.0;
    LOSTPLOT_RETURN_IF_ERROR(BinRange(r, row, key, b, bin_width_mps, &lo, &hi));
    double median = 0.0;
    LOSTPLOT_RETURN_IF_ERROR(r.Number(row, key, "median_score_m2_s4", true,
                                      1e-300, kBig, &median));
    bool extrapolated = false;
    LOSTPLOT_RETURN_IF_ERROR(r.Bool(row, key, "extrapolated", &extrapolated));
    spec.bin_median_m2_s4.push_back(median);
    spec.bin_extrapolated.push_back(extrapolated ? 1 : 0);
  }
  *imu = std::move(spec);
  return Status::Ok();
}

Status ParseDocument(const YamlReader& r, const YAML::Node& root,
                     DetectorConfig* out) {
  DetectorConfig c;
  if (!root.IsMap()) return r.Error(root, "", "expected a map of keys");
  // The schema version first, so that a newer file fails on it and not on a
  // key this version does not know.
  {
    const YAML::Node node = root["schema_version"];
    double version = 0.0;
    if (!node.IsDefined()) {
      return r.Error(root, "schema_version", "missing (required)");
    }
    if (!node.IsScalar() || !ParseNumber(node.Scalar(), &version) ||
        version != std::floor(version)) {
      return r.Error(node, "schema_version",
                     "expected an integer, got " + DescribeYamlValue(node));
    }
    if (version != kDetectorConfigSchemaVersion) {
      return r.Error(node, "schema_version",
                     "unknown schema version " + node.Scalar() +
                         " (this lostplot reads version " +
                         std::to_string(kDetectorConfigSchemaVersion) + ")");
    }
    c.schema_version = kDetectorConfigSchemaVersion;
  }
  LOSTPLOT_RETURN_IF_ERROR(r.Map(root, "", {"schema_version", "estimator",
                                            "signal", "speed_bins", "cutoff",
                                            "threshold", "fallback", "debounce",
                                            "bins", "speed_model", "imu",
                                            "provenance"}));
  LOSTPLOT_RETURN_IF_ERROR(r.String(root, "", "estimator", &c.estimator));

  // signal
  const YAML::Node signal = root["signal"];
  if (!signal.IsDefined()) return r.Error(root, "signal", "missing (required)");
  LOSTPLOT_RETURN_IF_ERROR(
      r.Map(signal, "signal", {"sample_rate_hz", "window_s", "window_samples",
                               "hop_s", "segment_length", "min_window_samples",
                               "max_gap_periods"}));
  LOSTPLOT_RETURN_IF_ERROR(r.Number(signal, "signal", "sample_rate_hz", true,
                                    1e-9, 1e5, &c.signal.sample_rate_hz));
  LOSTPLOT_RETURN_IF_ERROR(
      r.Number(signal, "signal", "window_s", false, 1e-9, 3600, &c.signal.window_s));
  LOSTPLOT_RETURN_IF_ERROR(
      r.Number(signal, "signal", "hop_s", false, 1e-9, c.signal.window_s, &c.signal.hop_s));
  LOSTPLOT_RETURN_IF_ERROR(r.Integer(signal, "signal", "min_window_samples",
                                     false, 4, 1e7, &c.signal.min_window_samples));
  LOSTPLOT_RETURN_IF_ERROR(r.Number(signal, "signal", "max_gap_periods", false,
                                    1.01, 1e6, &c.signal.max_gap_periods));
  {
    const int n = c.signal.WindowSamples();
    int window_samples = n;
    LOSTPLOT_RETURN_IF_ERROR(r.Integer(signal, "signal", "window_samples",
                                       false, 4, 1e7, &window_samples));
    if (window_samples != n) {
      return r.Error(signal["window_samples"], "signal.window_samples",
                     "is " + std::to_string(window_samples) +
                         " but window_s and sample_rate_hz give " +
                         std::to_string(n));
    }
    LOSTPLOT_RETURN_IF_ERROR(r.Integer(signal, "signal", "segment_length",
                                       false, 0, n, &c.signal.segment_length));
    if (c.signal.segment_length != 0 && c.signal.segment_length < std::max(2, n / 2)) {
      return r.Error(signal["segment_length"], "signal.segment_length",
                     "must be 0 (N/2) or in [" + std::to_string(std::max(2, n / 2)) +
                         ", " + std::to_string(n) + "] for N = " +
                         std::to_string(n) + ", got " +
                         std::to_string(c.signal.segment_length));
    }
  }
  const double nyquist_hz = c.signal.sample_rate_hz / 2.0;

  // speed_bins
  if (root["speed_bins"].IsDefined()) {
    const YAML::Node node = root["speed_bins"];
    LOSTPLOT_RETURN_IF_ERROR(r.Map(node, "speed_bins", {"bin_width_mps"}));
    LOSTPLOT_RETURN_IF_ERROR(r.Number(node, "speed_bins", "bin_width_mps",
                                      false, 1e-6, 100, &c.bin_width_mps));
  }
  // cutoff
  if (root["cutoff"].IsDefined()) {
    const YAML::Node node = root["cutoff"];
    LOSTPLOT_RETURN_IF_ERROR(r.Map(node, "cutoff", {"rule", "fraction",
                                                    "power_m2_s2", "fixed_hz"}));
    int rule = 0;
    LOSTPLOT_RETURN_IF_ERROR(r.Choice(node, "cutoff", "rule",
                                      {"relative", "absolute", "fixed", "detectable"},
                                      &rule));
    c.cutoff.rule = static_cast<CutoffRule>(rule);
    LOSTPLOT_RETURN_IF_ERROR(r.Number(node, "cutoff", "fraction", false, 1e-12,
                                      1 - 1e-12, &c.cutoff.fraction));
    LOSTPLOT_RETURN_IF_ERROR(r.Number(node, "cutoff", "power_m2_s2", false,
                                      1e-300, 1e6, &c.cutoff.power_m2_s2));
    LOSTPLOT_RETURN_IF_ERROR(r.Number(node, "cutoff", "fixed_hz", false, 0,
                                      nyquist_hz, &c.cutoff.fixed_hz));
  }
  // threshold
  {
    const YAML::Node node = root["threshold"];
    if (!node.IsDefined()) {
      return r.Error(root, "threshold", "missing (required)");
    }
    LOSTPLOT_RETURN_IF_ERROR(r.Map(
        node, "threshold",
        {"rule", "fp_rate", "value_m2_s2", "min_bin_windows", "pooling",
         "flights", "flight_spread_log", "flight_factor"}));
    int rule = 0;
    LOSTPLOT_RETURN_IF_ERROR(
        r.Choice(node, "threshold", "rule", {"pooled", "per_bin"}, &rule));
    c.threshold_rule = static_cast<ThresholdRule>(rule);
    LOSTPLOT_RETURN_IF_ERROR(r.Number(node, "threshold", "fp_rate", false,
                                      1e-12, 0.5, &c.fp_rate));
    LOSTPLOT_RETURN_IF_ERROR(r.Number(node, "threshold", "value_m2_s2", true, 0,
                                      kBig, &c.threshold_m2_s2));
    LOSTPLOT_RETURN_IF_ERROR(r.Integer(node, "threshold", "min_bin_windows",
                                       false, 1, 1e9, &c.min_threshold_windows));
    int pooling = 0;
    LOSTPLOT_RETURN_IF_ERROR(r.Choice(node, "threshold", "pooling",
                                      {"windows", "flights", "next_flight"},
                                      &pooling));
    c.threshold_pooling = static_cast<ThresholdPooling>(pooling);
    LOSTPLOT_RETURN_IF_ERROR(r.Integer(node, "threshold", "flights", false, 0,
                                       1e9, &c.pooling_flights));
    LOSTPLOT_RETURN_IF_ERROR(r.Number(node, "threshold", "flight_spread_log",
                                      false, 0, 100, &c.flight_spread_log));
    LOSTPLOT_RETURN_IF_ERROR(r.Number(node, "threshold", "flight_factor", false,
                                      1e-300, 1e12, &c.flight_factor));
  }
  // fallback
  if (root["fallback"].IsDefined()) {
    const YAML::Node node = root["fallback"];
    LOSTPLOT_RETURN_IF_ERROR(
        r.Map(node, "fallback", {"method", "min_bin_windows"}));
    int method = 0;
    LOSTPLOT_RETURN_IF_ERROR(r.Choice(node, "fallback", "method",
                                      {"nearest_below", "speed_model"}, &method));
    c.fallback = static_cast<FallbackMethod>(method);
    LOSTPLOT_RETURN_IF_ERROR(r.Integer(node, "fallback", "min_bin_windows",
                                       false, 1, 1e9, &c.min_bin_windows));
  }
  // debounce
  if (root["debounce"].IsDefined()) {
    const YAML::Node node = root["debounce"];
    LOSTPLOT_RETURN_IF_ERROR(r.Map(node, "debounce", {"k", "n"}));
    LOSTPLOT_RETURN_IF_ERROR(
        r.Integer(node, "debounce", "n", false, 1, 1000, &c.debounce.n));
    LOSTPLOT_RETURN_IF_ERROR(
        r.Integer(node, "debounce", "k", false, 1, c.debounce.n, &c.debounce.k));
  }
  // bins
  {
    const YAML::Node node = root["bins"];
    if (!node.IsDefined()) return r.Error(root, "bins", "missing (required)");
    if (!node.IsSequence() || node.size() == 0) {
      return r.Error(node, "bins", "expected a non-empty list of bins");
    }
    for (std::size_t b = 0; b < node.size(); ++b) {
      const YAML::Node row = node[b];
      const std::string key = "bins[" + std::to_string(b) + "]";
      LOSTPLOT_RETURN_IF_ERROR(
          r.Map(row, key, {"speed_min_mps", "speed_max_mps", "healthy_windows",
                           "cutoff_hz", "threshold_m2_s2", "extrapolated",
                           "source"}));
      SpeedBin bin;
      bin.threshold_m2_s2 = std::numeric_limits<double>::quiet_NaN();
      LOSTPLOT_RETURN_IF_ERROR(BinRange(r, row, key, b, c.bin_width_mps,
                                        &bin.speed_min_mps, &bin.speed_max_mps));
      LOSTPLOT_RETURN_IF_ERROR(r.Integer(row, key, "healthy_windows", false, 0,
                                         1e15, &bin.healthy_windows));
      LOSTPLOT_RETURN_IF_ERROR(r.Number(row, key, "cutoff_hz", true, 0,
                                        nyquist_hz, &bin.cutoff_hz));
      LOSTPLOT_RETURN_IF_ERROR(r.NumberOrNull(row, key, "threshold_m2_s2", 0,
                                              kBig, &bin.threshold_m2_s2));
      LOSTPLOT_RETURN_IF_ERROR(r.Bool(row, key, "extrapolated", &bin.extrapolated));
      int source = 0;
      LOSTPLOT_RETURN_IF_ERROR(r.Choice(row, key, "source",
                                        {"measured", "nearest_below",
                                         "nearest_above", "speed_model"},
                                        &source));
      bin.cutoff_source = static_cast<BinSource>(source);
      c.bins.push_back(bin);
    }
  }
  // speed_model
  if (root["speed_model"].IsDefined()) {
    const YAML::Node node = root["speed_model"];
    LOSTPLOT_RETURN_IF_ERROR(
        r.Map(node, "speed_model", {"fitted_bins", "cutoff_rms_hz",
                                    "log10_threshold_rms", "cutoff_hz",
                                    "log10_threshold"}));
    c.speed_model.present = true;
    LOSTPLOT_RETURN_IF_ERROR(r.Integer(node, "speed_model", "fitted_bins", false,
                                       0, 1e9, &c.speed_model.fitted_bins));
    LOSTPLOT_RETURN_IF_ERROR(r.Number(node, "speed_model", "cutoff_rms_hz",
                                      false, 0, kBig,
                                      &c.speed_model.cutoff_rms_hz));
    LOSTPLOT_RETURN_IF_ERROR(r.Number(node, "speed_model", "log10_threshold_rms",
                                      false, 0, kBig,
                                      &c.speed_model.log10_threshold_rms));
    for (const char* name : {"cutoff_hz", "log10_threshold"}) {
      const std::string key = std::string("speed_model.") + name;
      if (!node[name].IsDefined()) {
        return r.Error(node, key, "missing (required in a speed model)");
      }
      MonotoneCurve* curve = std::string(name) == "cutoff_hz"
                                 ? &c.speed_model.cutoff_hz
                                 : &c.speed_model.log10_threshold;
      LOSTPLOT_RETURN_IF_ERROR(ParseCurve(r, node[name], key, curve));
    }
  }
  // imu (optional: without it the IMU channel is off)
  if (root["imu"].IsDefined()) {
    LOSTPLOT_RETURN_IF_ERROR(ParseImu(r, root["imu"], c.bin_width_mps, &c.imu));
  }
  // provenance
  if (root["provenance"].IsDefined()) {
    const YAML::Node node = root["provenance"];
    Provenance& p = c.provenance;
    LOSTPLOT_RETURN_IF_ERROR(
        r.Map(node, "provenance", {"tool_version", "created_utc", "windows",
                                   "healthy_windows", "excluded_faulty_windows",
                                   "calibration_flagged_fraction", "inputs"}));
    LOSTPLOT_RETURN_IF_ERROR(
        r.String(node, "provenance", "tool_version", &p.tool_version));
    LOSTPLOT_RETURN_IF_ERROR(
        r.String(node, "provenance", "created_utc", &p.created_utc));
    LOSTPLOT_RETURN_IF_ERROR(
        r.Integer(node, "provenance", "windows", false, 0, 1e15, &p.windows));
    LOSTPLOT_RETURN_IF_ERROR(r.Integer(node, "provenance", "healthy_windows",
                                       false, 0, 1e15, &p.healthy_windows));
    LOSTPLOT_RETURN_IF_ERROR(r.Integer(node, "provenance",
                                       "excluded_faulty_windows", false, 0, 1e15,
                                       &p.excluded_faulty_windows));
    LOSTPLOT_RETURN_IF_ERROR(r.Number(node, "provenance",
                                      "calibration_flagged_fraction", false, 0,
                                      1, &p.calibration_flagged_fraction));
    const YAML::Node inputs = node["inputs"];
    if (inputs.IsDefined()) {
      if (!inputs.IsSequence()) {
        return r.Error(inputs, "provenance.inputs", "expected a list");
      }
      for (std::size_t i = 0; i < inputs.size(); ++i) {
        const std::string key = "provenance.inputs[" + std::to_string(i) + "]";
        const YAML::Node in = inputs[i];
        LOSTPLOT_RETURN_IF_ERROR(
            r.Map(in, key, {"path", "sha256", "samples", "windows",
                            "healthy_windows", "excluded_faulty_windows",
                            "held_out_flagged_fraction"}));
        InputProvenance ip;
        LOSTPLOT_RETURN_IF_ERROR(r.String(in, key, "path", &ip.path));
        LOSTPLOT_RETURN_IF_ERROR(r.String(in, key, "sha256", &ip.sha256));
        LOSTPLOT_RETURN_IF_ERROR(
            r.Integer(in, key, "samples", false, 0, 1e15, &ip.samples));
        LOSTPLOT_RETURN_IF_ERROR(
            r.Integer(in, key, "windows", false, 0, 1e15, &ip.windows));
        LOSTPLOT_RETURN_IF_ERROR(r.Integer(in, key, "healthy_windows", false, 0,
                                           1e15, &ip.healthy_windows));
        LOSTPLOT_RETURN_IF_ERROR(r.Integer(in, key, "excluded_faulty_windows",
                                           false, 0, 1e15,
                                           &ip.excluded_faulty_windows));
        LOSTPLOT_RETURN_IF_ERROR(r.NumberOrNull(in, key,
                                                "held_out_flagged_fraction", 0,
                                                1, &ip.held_out_flagged_fraction));
        p.inputs.push_back(ip);
      }
    }
  }
  // Cross-field checks the per-key reading cannot do.
  Status status = c.Validate();
  if (!status.ok()) return status;
  *out = std::move(c);
  return Status::Ok();
}

// YAML double-quoted string.
std::string Quoted(const std::string& text) {
  std::string out = "\"";
  for (unsigned char ch : text) {
    switch (ch) {
      case '"': out += "\\\""; break;
      case '\\': out += "\\\\"; break;
      case '\n': out += "\\n"; break;
      case '\t': out += "\\t"; break;
      case '\r': out += "\\r"; break;
      default:
        if (ch < 0x20 || ch == 0x7f) {
          static const char* kHex = "0123456789abcdef";
          out += "\\x";
          out += kHex[ch >> 4];
          out += kHex[ch & 15];
        } else {
          out += static_cast<char>(ch);
        }
    }
  }
  return out + "\"";
}

std::string Num(double v) { return FormatNumber(v); }
std::string Int(long long v) { return std::to_string(v); }

void Line(std::string* out, int indent, const std::string& key,
          const std::string& value, const char* comment) {
  std::string line(indent, ' ');
  line += key + ": " + value;
  if (comment && *comment) {
    if (line.size() < 40) line.resize(40, ' ');
    line += "  # ";
    line += comment;
  }
  *out += line + '\n';
}

std::string NumberList(const std::vector<double>& values) {
  std::string out = "[";
  for (std::size_t i = 0; i < values.size(); ++i) {
    if (i) out += ", ";
    out += Num(values[i]);
  }
  return out + "]";
}

void WriteCurve(std::string* out, const char* key, const MonotoneCurve& curve,
                const char* comment) {
  *out += std::string("  ") + key + ":  # " + comment + '\n';
  Line(out, 4, "offset", Num(curve.offset), "y at -infinity speed");
  Line(out, 4, "direction", Int(curve.direction),
       "1 non-decreasing, -1 non-increasing");
  Line(out, 4, "width_mps", Num(curve.width_mps), "sigmoid width, m/s, > 0");
  Line(out, 4, "knots_mps", NumberList(curve.knots_mps), "sigmoid centres, m/s");
  Line(out, 4, "increments", NumberList(curve.increments),
       "step heights, >= 0 (monotone)");
}

}  // namespace

Status ParseDetectorConfig(std::string_view yaml_text,
                           const std::string& source_name,
                           DetectorConfig* config) {
  const YamlReader reader(source_name);
  YAML::Node root;
  Status loaded = reader.Load(std::string(yaml_text), &root);
  if (!loaded.ok()) return loaded;
  if (!root.IsDefined() || root.IsNull()) {
    return Status::Config(source_name + ": the config is empty");
  }
  try {
    Status status = ParseDocument(reader, root, config);
    if (!status.ok() && status.message().rfind(source_name, 0) != 0) {
      return Status::Config(source_name + ": " + status.message());
    }
    return status;
  } catch (const YAML::Exception& e) {
    return Status::Config(source_name + ": line " +
                          std::to_string(e.mark.line + 1) + ": " + e.msg);
  }
}

Status LoadDetectorConfig(const std::string& path, DetectorConfig* config) {
  std::string text;
  Status status = ReadFile(path, &text);
  if (!status.ok()) return Status::Config(status.message());
  return ParseDetectorConfig(text, path, config);
}

std::string FormatDetectorConfig(const DetectorConfig& c) {
  std::string out;
  out += "# lostplot detector config (written by lostplot calibrate).\n";
  out += "# Every key is documented in configs/detector/example.yaml.\n";
  Line(&out, 0, "schema_version", Int(c.schema_version),
       "config format version; this lostplot reads 1");
  Line(&out, 0, "estimator", Quoted(c.estimator), "estimator name (free text)");
  out += "signal:  # how windows are made (METHOD.md, Signal)\n";
  Line(&out, 2, "sample_rate_hz", Num(c.signal.sample_rate_hz),
       "nominal input rate fs, Hz, (0, 1e5]");
  Line(&out, 2, "window_s", Num(c.signal.window_s), "window W actually used, s");
  Line(&out, 2, "window_samples", Int(c.signal.WindowSamples()),
       "N = max(round(W fs), min_window_samples)");
  Line(&out, 2, "hop_s", Num(c.signal.hop_s), "hop H between decisions, s, (0, W]");
  Line(&out, 2, "segment_length", Int(c.signal.segment_length),
       "Welch L, samples; 0 = N/2; [N/2, N]");
  Line(&out, 2, "min_window_samples", Int(c.signal.min_window_samples),
       "smallest window, samples, [4, 1e7]");
  Line(&out, 2, "max_gap_periods", Num(c.signal.max_gap_periods),
       "a longer gap resets the window, [1.01, 1e6]");
  out += "speed_bins:\n";
  Line(&out, 2, "bin_width_mps", Num(c.bin_width_mps),
       "bin b covers [b w, (b+1) w) m/s, (0, 100]");
  out += "cutoff:  # rule that chose each bin's cut-off f_co\n";
  Line(&out, 2, "rule", CutoffRuleName(c.cutoff.rule),
       "relative | absolute | fixed | detectable (one shared f_co)");
  Line(&out, 2, "fraction", Num(c.cutoff.fraction),
       "relative: median tail / median total, (0, 1)");
  Line(&out, 2, "power_m2_s2", Num(c.cutoff.power_m2_s2),
       "absolute: median tail limit, (m/s)^2, (0, 1e6]");
  Line(&out, 2, "fixed_hz", Num(c.cutoff.fixed_hz), "fixed: f_co, Hz, [0, fs/2]");
  out += "threshold:  # flag a window when its score exceeds the threshold\n";
  Line(&out, 2, "rule", ThresholdRuleName(c.threshold_rule),
       "pooled | per_bin");
  Line(&out, 2, "fp_rate", Num(c.fp_rate),
       "healthy fraction meant to exceed, (0, 0.5]");
  Line(&out, 2, "value_m2_s2", Num(c.threshold_m2_s2),
       "global threshold on the score, (m/s)^2, >= 0");
  Line(&out, 2, "min_bin_windows", Int(c.min_threshold_windows),
       "per_bin: fewest windows for a bin's own threshold");
  Line(&out, 2, "pooling", ThresholdPoolingName(c.threshold_pooling),
       "windows (paper) | flights | next_flight (respected by every flight)");
  if (c.threshold_pooling != ThresholdPooling::kWindows) {
    Line(&out, 2, "flights", Int(c.pooling_flights),
         "flights whose own quantile entered the flight effect");
    Line(&out, 2, "flight_spread_log", Num(c.flight_spread_log),
         "predictive sd of the flight effect, ln units");
    Line(&out, 2, "flight_factor", Num(c.flight_factor),
         "factor applied to the windows-pooled threshold(s)");
  }
  out += "fallback:  # bins with too few healthy windows\n";
  Line(&out, 2, "method", FallbackMethodName(c.fallback),
       "nearest_below | speed_model");
  Line(&out, 2, "min_bin_windows", Int(c.min_bin_windows),
       "fewer healthy windows than this: fallback, >= 1");
  out += "debounce:  # flag when k of the last n scored windows exceed\n";
  Line(&out, 2, "k", Int(c.debounce.k), "[1, n]; k = n = 1 is off");
  Line(&out, 2, "n", Int(c.debounce.n), "[1, 1000]");
  out += "# Per-bin table: speed range (m/s), healthy calibration windows, cut-off\n";
  out += "# (Hz), threshold ((m/s)^2, rule per_bin or an extrapolated bin beyond\n";
  out += "# the calibrated speeds; null = global),\n";
  out += "# extrapolated (not from enough own windows), source (measured |\n";
  out += "# nearest_below | nearest_above | speed_model). Speeds beyond the last\n";
  out += "# bin use the last bin and are reported as extrapolated.\n";
  out += "bins:\n";
  for (const SpeedBin& bin : c.bins) {
    out += "  - {speed_min_mps: " + Num(bin.speed_min_mps) +
           ", speed_max_mps: " + Num(bin.speed_max_mps) +
           ", healthy_windows: " + Int(bin.healthy_windows) +
           ", cutoff_hz: " + Num(bin.cutoff_hz) + ", threshold_m2_s2: " +
           (std::isfinite(bin.threshold_m2_s2) ? Num(bin.threshold_m2_s2)
                                               : std::string("null")) +
           ", extrapolated: " + (bin.extrapolated ? "true" : "false") +
           ", source: " + BinSourceName(bin.cutoff_source) + "}\n";
  }
  if (c.speed_model.present) {
    out += "speed_model:  # monotone fit vs speed (calibrate --speed-model)\n";
    Line(&out, 2, "fitted_bins", Int(c.speed_model.fitted_bins),
         "populated bins the fit used");
    Line(&out, 2, "cutoff_rms_hz", Num(c.speed_model.cutoff_rms_hz),
         "weighted RMS residual, Hz");
    Line(&out, 2, "log10_threshold_rms", Num(c.speed_model.log10_threshold_rms),
         "weighted RMS residual, decades");
    WriteCurve(&out, "cutoff_hz", c.speed_model.cutoff_hz, "f_co(s), Hz");
    WriteCurve(&out, "log10_threshold", c.speed_model.log10_threshold,
               "log10 of threshold(s) in (m/s)^2");
  }
  if (c.has_imu()) {
    const ImuChannelSpec& imu = c.imu;
    out += "imu:  # the IMU consistency channel (detector/IMU_CONSISTENCY.md)\n";
    Line(&out, 2, "gravity_mps2", Num(imu.residual.gravity_mps2),
         "g, m/s^2, world z up, [9, 10.5]");
    Line(&out, 2, "bias_horizon_s", Num(imu.residual.bias_horizon_s),
         "IMU bias: median of the window-long block means over this long before, s, [1, 600]");
    Line(&out, 2, "latency_s", Num(imu.latency_s),
         "subtracted from the IMU's stamps, s, [-1, 1]");
    Line(&out, 2, "threshold", Num(imu.threshold),
         "IMU alone flags when score / bin median > this, > 0");
    Line(&out, 2, "joint_threshold", Num(imu.joint_threshold),
         "black box flags when -log10 of the joint tail probability > this, > 0");
    Line(&out, 2, "healthy_windows", Int(imu.healthy_windows),
         "healthy windows the IMU channel scored");
    Line(&out, 2, "tail_step_decades", Num(imu.imu_tail.step_decades),
         "entry k of the tails: fraction 10^(-k step) of healthy windows, (0, 1]");
    Line(&out, 2, "velocity_tail_log10", NumberList(imu.velocity_tail.log10_ratio),
         "log10 velocity score / its threshold reached by that fraction");
    Line(&out, 2, "imu_tail_log10", NumberList(imu.imu_tail.log10_ratio),
         "log10 IMU score / median / threshold reached by that fraction");
    out += "  # Per bin of speed_bins.bin_width_mps: the median healthy IMU score,\n";
    out += "  # (m/s^2)^2, > 0; extrapolated: taken from another bin.\n";
    out += "  bins:\n";
    for (std::size_t b = 0; b < imu.bin_median_m2_s4.size(); ++b) {
      const bool extrapolated =
          b < imu.bin_extrapolated.size() && imu.bin_extrapolated[b];
      out += "    - {speed_min_mps: " + Num(b * c.bin_width_mps) +
             ", speed_max_mps: " + Num((b + 1) * c.bin_width_mps) +
             ", median_score_m2_s4: " + Num(imu.bin_median_m2_s4[b]) +
             ", extrapolated: " + (extrapolated ? "true" : "false") + "}\n";
    }
  }
  const Provenance& p = c.provenance;
  out += "provenance:  # where this config came from\n";
  Line(&out, 2, "tool_version", Quoted(p.tool_version), "lostplot version");
  Line(&out, 2, "created_utc", Quoted(p.created_utc), "ISO 8601, UTC");
  Line(&out, 2, "windows", Int(p.windows), "analysis windows in all inputs");
  Line(&out, 2, "healthy_windows", Int(p.healthy_windows), "windows used");
  Line(&out, 2, "excluded_faulty_windows", Int(p.excluded_faulty_windows),
       "windows labelled faulty, left out");
  Line(&out, 2, "calibration_flagged_fraction",
       Num(p.calibration_flagged_fraction),
       "fraction of healthy windows flagged, [0, 1]");
  if (p.inputs.empty()) {
    out += "  inputs: []\n";
  } else {
    out += "  inputs:  # path as given, SHA-256 of the file, counts; held_out_\n";
    out += "           # flagged_fraction: flagged by a calibration without it\n";
    for (const InputProvenance& in : p.inputs) {
      out += "    - {path: " + Quoted(in.path) + ", sha256: " + Quoted(in.sha256) +
             ", samples: " + Int(in.samples) + ", windows: " + Int(in.windows) +
             ", healthy_windows: " + Int(in.healthy_windows) +
             ", excluded_faulty_windows: " + Int(in.excluded_faulty_windows) +
             (std::isnan(in.held_out_flagged_fraction)
                  ? std::string()
                  : ", held_out_flagged_fraction: " +
                        Num(in.held_out_flagged_fraction)) +
             "}\n";
    }
  }
  return out;
}

Status SaveDetectorConfig(const std::string& path,
                          const DetectorConfig& config) {
  Status status = config.Validate();
  if (!status.ok()) return status;
  status = WriteFileAtomically(path, FormatDetectorConfig(config));
  return status;
}

}  // namespace lostplot
