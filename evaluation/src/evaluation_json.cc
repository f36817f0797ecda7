#include "lostplot/evaluation/evaluation_json.h"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <limits>

#include "lostplot/base/json_writer.h"

namespace lostplot::evaluation {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

void WriteEvents(const calib::EventMetrics& events, JsonWriter* j) {
  j->Key("events").BeginObject();
  j->Key("count").Int(events.count);
  j->Key("detected").Int(events.detected);
  j->Key("median_latency_s").Number(events.median_latency_s);
  j->Key("p90_latency_s").Number(events.p90_latency_s);
  j->EndObject();
}

void WriteSweepRow(const SweepRow& row, JsonWriter* j) {
  const calib::ScoreEvaluation& s = row.score;
  j->BeginObject();
  j->Key("rule").String(row.rule);
  j->Key("cutoff_hz").Number(row.cutoff_hz);
  if (row.rule == "relative") j->Key("fraction").Number(row.parameter);
  if (row.rule == "absolute") j->Key("power_m2_s2").Number(row.parameter);
  j->Key("th_f1").Number(s.best.threshold);
  j->Key("pr_auc").Number(s.pr_auc);
  j->Key("precision").Number(s.best.precision);
  j->Key("recall").Number(s.best.recall);
  j->Key("f1").Number(s.best.f1);
  j->Key("th_fp_rate").Number(s.fp_threshold);
  j->Key("precision_at_fp_rate").Number(s.fp_precision);
  j->Key("recall_at_fp_rate").Number(s.fp_recall);
  if (!row.ok) j->Key("note").String(row.note);
  j->EndObject();
}

// The keys `baselines`, `imu_channel`, `baselines_skipped` and `by_fault`.
void WriteBaselines(const BaselineEvaluation& b, JsonWriter* j) {
  j->Key("baselines").BeginArray();
  for (const calib::DetectorSummary& s : b.summaries) {
    j->BeginObject();
    j->Key("name").String(s.name);
    j->Key("threshold").Number(s.threshold);
    j->Key("pr_auc").Number(s.pr_auc);
    j->Key("precision").Number(s.metrics.precision);
    j->Key("recall").Number(s.metrics.recall);
    j->Key("f1").Number(s.metrics.f1);
    j->Key("false_positive_rate").Number(s.metrics.false_positive_rate);
    WriteEvents(s.events, j);
    j->EndObject();
  }
  j->EndArray();
  // The IMU channel's rows (imu, spectral_imu, nis_imu), on or off.
  j->Key("imu_channel").BeginObject();
  j->Key("on").Bool(b.imu_on);
  j->Key("reason").String(b.imu_reason);
  // Only with the channel on, so that runs without it keep their bytes.
  if (b.imu_on) j->Key("calibration").String(b.imu_calibration);
  j->EndObject();
  j->Key("baselines_skipped").BeginArray();
  for (const auto& [name, reason] : b.skipped) {
    j->BeginObject();
    j->Key("name").String(name);
    j->Key("reason").String(reason);
    j->EndObject();
  }
  j->EndArray();
  j->Key("by_fault").BeginArray();
  for (const calib::FaultBreakdown& row : b.by_fault) {
    j->BeginObject();
    j->Key("fault").String(row.fault);
    j->Key("faulty_windows").Int(row.faulty_windows);
    j->Key("detectors").BeginArray();
    for (std::size_t d = 0; d < row.recall.size(); ++d) {
      j->BeginObject();
      j->Key("name").String(d < b.summaries.size() ? b.summaries[d].name : "");
      j->Key("recall").Number(row.recall[d]);
      j->Key("events").Int(row.events[d]);
      j->Key("detected").Int(row.detected[d]);
      j->Key("median_latency_s").Number(row.median_latency_s[d]);
      j->EndObject();
    }
    j->EndArray();
    j->EndObject();
  }
  j->EndArray();
}

// Kinds of a node that may be undefined (a missing member: yaml-cpp throws
// when asked the type of one).
bool IsMap(const YAML::Node& node) { return node && node.IsMap(); }
bool IsSequence(const YAML::Node& node) { return node && node.IsSequence(); }
bool IsScalar(const YAML::Node& node) { return node && node.IsScalar(); }

// Members of a parsed document: numbers (NaN when missing, null or not a
// number), counts (0 then), strings ("" then).
double Number(const YAML::Node& node, const char* key) {
  if (!IsMap(node)) return kNaN;
  const YAML::Node v = node[key];
  if (!v || v.IsNull() || !v.IsScalar()) return kNaN;
  try {
    return v.as<double>();
  } catch (const YAML::Exception&) {
    return kNaN;
  }
}

long long Count(const YAML::Node& node, const char* key) {
  const double v = Number(node, key);
  return std::isfinite(v) ? static_cast<long long>(v) : 0;
}

std::string Text(const YAML::Node& node, const char* key,
                 const std::string& otherwise = "") {
  if (!IsMap(node)) return otherwise;
  const YAML::Node v = node[key];
  if (!IsScalar(v)) return otherwise;
  return v.as<std::string>();
}

YAML::Node Member(const YAML::Node& node, const char* key) {
  return IsMap(node) ? node[key] : YAML::Node();
}

calib::EventMetrics ReadEvents(const YAML::Node& node) {
  calib::EventMetrics e;
  e.count = static_cast<int>(Count(node, "count"));
  e.detected = static_cast<int>(Count(node, "detected"));
  e.median_latency_s = Number(node, "median_latency_s");
  e.p90_latency_s = Number(node, "p90_latency_s");
  return e;
}

SweepRow ReadSweepRow(const YAML::Node& r) {
  SweepRow row;
  row.rule = Text(r, "rule", "?");
  row.cutoff_hz = Number(r, "cutoff_hz");
  row.parameter = row.rule == "relative"   ? Number(r, "fraction")
                  : row.rule == "absolute" ? Number(r, "power_m2_s2")
                                           : kNaN;
  calib::ScoreEvaluation& s = row.score;
  s.best.threshold = Number(r, "th_f1");
  s.pr_auc = Number(r, "pr_auc");
  s.best.precision = Number(r, "precision");
  s.best.recall = Number(r, "recall");
  s.best.f1 = Number(r, "f1");
  s.fp_threshold = Number(r, "th_fp_rate");
  s.fp_precision = Number(r, "precision_at_fp_rate");
  s.fp_recall = Number(r, "recall_at_fp_rate");
  const YAML::Node note = Member(r, "note");
  row.ok = !note;
  if (note) row.note = Text(r, "note");
  return row;
}

BaselineEvaluation ReadBaselines(const YAML::Node& root) {
  BaselineEvaluation b;
  const YAML::Node summaries = root["baselines"];
  if (IsSequence(summaries)) {
    for (const YAML::Node& n : summaries) {
      calib::DetectorSummary s;
      s.name = Text(n, "name");
      s.threshold = Number(n, "threshold");
      s.pr_auc = Number(n, "pr_auc");
      s.metrics.precision = Number(n, "precision");
      s.metrics.recall = Number(n, "recall");
      s.metrics.f1 = Number(n, "f1");
      s.metrics.false_positive_rate = Number(n, "false_positive_rate");
      s.events = ReadEvents(Member(n, "events"));
      b.summaries.push_back(std::move(s));
    }
  }
  const YAML::Node imu = root["imu_channel"];
  const YAML::Node on = Member(imu, "on");
  b.imu_on = on && IsScalar(on) && on.as<std::string>() == "true";
  b.imu_reason = Text(imu, "reason");
  b.imu_calibration = Text(imu, "calibration");
  const YAML::Node skipped = root["baselines_skipped"];
  if (IsSequence(skipped)) {
    for (const YAML::Node& n : skipped) {
      b.skipped.emplace_back(Text(n, "name"), Text(n, "reason"));
    }
  }
  const YAML::Node by_fault = root["by_fault"];
  if (IsSequence(by_fault)) {
    for (const YAML::Node& n : by_fault) {
      calib::FaultBreakdown row;
      row.fault = Text(n, "fault");
      row.faulty_windows = Count(n, "faulty_windows");
      const YAML::Node detectors = Member(n, "detectors");
      if (IsSequence(detectors)) {
        for (const YAML::Node& d : detectors) {
          row.recall.push_back(Number(d, "recall"));
          row.events.push_back(static_cast<int>(Count(d, "events")));
          row.detected.push_back(static_cast<int>(Count(d, "detected")));
          row.median_latency_s.push_back(Number(d, "median_latency_s"));
        }
      }
      b.by_fault.push_back(std::move(row));
    }
  }
  return b;
}

}  // namespace

std::string EvaluationJson(const Evaluation& e) {
  JsonWriter j;
  j.BeginObject();
  j.Key("config").String(e.config_name);
  j.Key("inputs").BeginArray();
  for (const std::string& in : e.inputs) j.String(in);
  j.EndArray();
  j.Key("windows").Int(e.metrics.windows);
  j.Key("positives").Int(e.metrics.positives);
  j.Key("unknown_windows").Int(e.unknown_windows);
  j.Key("true_positives").Int(e.metrics.true_positives);
  j.Key("false_positives").Int(e.metrics.false_positives);
  j.Key("precision").Number(e.metrics.precision);
  j.Key("recall").Number(e.metrics.recall);
  j.Key("f1").Number(e.metrics.f1);
  j.Key("false_positive_rate").Number(e.metrics.false_positive_rate);
  j.Key("pr_auc").Number(e.pr_auc);
  j.Key("best_f1").BeginObject();
  j.Key("threshold").Number(e.best_f1.threshold);
  j.Key("precision").Number(e.best_f1.precision);
  j.Key("recall").Number(e.best_f1.recall);
  j.Key("f1").Number(e.best_f1.f1);
  j.EndObject();
  WriteEvents(e.events, &j);
  j.Key("sweep").BeginArray();
  for (const SweepRow& row : e.sweep) WriteSweepRow(row, &j);
  j.EndArray();
  if (e.baselines) WriteBaselines(*e.baselines, &j);
  j.EndObject();
  return j.str();
}

Status ReadEvaluationJson(const std::string& text, const std::string& path,
                          Evaluation* evaluation, EvaluationPresence* present) {
  // JSON is YAML 1.2, so yaml-cpp (the project's config reader) parses it.
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    return Status::Input(path + ": not a JSON document: " + e.what());
  }
  if (!IsMap(root) || !root["pr_auc"]) {
    return Status::Input(path +
                         ": not the output of `lostplot evaluate --json` "
                         "(no pr_auc key)");
  }
  const YAML::Node version = root["evaluation_schema"];
  if (version) {
    const std::string v = IsScalar(version) ? version.as<std::string>() : "?";
    if (v != std::to_string(kEvaluationSchemaVersion)) {
      return Status::Input(path + ": evaluation_schema " + v +
                           ": this lostplot reads version " +
                           std::to_string(kEvaluationSchemaVersion) +
                           " (written by `lostplot evaluate --json`)");
    }
  }
  Evaluation e;
  e.config_name = Text(root, "config");
  const YAML::Node inputs = root["inputs"];
  if (IsSequence(inputs)) {
    for (const YAML::Node& n : inputs) {
      e.inputs.push_back(IsScalar(n) ? n.as<std::string>() : "");
    }
  }
  e.metrics.windows = Count(root, "windows");
  e.metrics.positives = Count(root, "positives");
  e.unknown_windows = Count(root, "unknown_windows");
  e.metrics.true_positives = Count(root, "true_positives");
  e.metrics.false_positives = Count(root, "false_positives");
  e.metrics.precision = Number(root, "precision");
  e.metrics.recall = Number(root, "recall");
  e.metrics.f1 = Number(root, "f1");
  e.metrics.false_positive_rate = Number(root, "false_positive_rate");
  e.pr_auc = Number(root, "pr_auc");
  const YAML::Node best = root["best_f1"];
  e.best_f1 = {Number(best, "threshold"), Number(best, "precision"),
               Number(best, "recall"), Number(best, "f1")};
  const YAML::Node events = root["events"];
  e.events = ReadEvents(events);
  const YAML::Node sweep = root["sweep"];
  if (IsSequence(sweep)) {
    for (const YAML::Node& r : sweep) e.sweep.push_back(ReadSweepRow(r));
  }
  if (root["baselines"]) e.baselines = ReadBaselines(root);
  if (present) {
    present->sweep = IsSequence(sweep);
    present->best_f1 = IsMap(best);
    present->events = IsMap(events);
  }
  *evaluation = std::move(e);
  return Status::Ok();
}

}  // namespace lostplot::evaluation
