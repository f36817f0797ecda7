#include "lostplot/service/json_lines.h"

#include <cmath>

#include "lostplot/base/number_format.h"

namespace lostplot::service {

void AppendJsonString(std::string_view value, std::string* out) {
  out->push_back('"');
  for (char c : value) {
    switch (c) {
      case '"': out->append("\\\""); break;
      case '\\': out->append("\\\\"); break;
      case '\n': out->append("\\n"); break;
      case '\r': out->append("\\r"); break;
      case '\t': out->append("\\t"); break;
      default:
        if (static_cast<unsigned char>(c) < 0x20) {
          static const char* hex = "0123456789abcdef";
          out->append("\\u00");
          out->push_back(hex[(c >> 4) & 0xf]);
          out->push_back(hex[c & 0xf]);
        } else {
          out->push_back(c);
        }
    }
  }
  out->push_back('"');
}

JsonLinesListener::JsonLinesListener(std::function<void(std::string_view)> sink)
    : sink_(std::move(sink)) {
  line_.reserve(4096);
}

void JsonLinesListener::Begin(const char* type) {
  line_.clear();
  line_.append("{\"type\":\"");
  line_.append(type);
  line_.push_back('"');
}
void JsonLinesListener::Key(const char* key) {
  line_.append(",\"");
  line_.append(key);
  line_.append("\":");
}
void JsonLinesListener::Str(std::string_view value) { AppendJsonString(value, &line_); }
void JsonLinesListener::Num(double value) {
  if (std::isfinite(value)) {
    AppendNumber(value, &line_);
  } else {
    line_.append("null");
  }
}
void JsonLinesListener::Int(long long value) { AppendInt(value, &line_); }
void JsonLinesListener::Bool(bool value) { line_.append(value ? "true" : "false"); }
void JsonLinesListener::Name(int estimator) {
  Key("estimator");
  if (service_ != nullptr && estimator >= 0 && estimator < service_->estimators()) {
    Str(service_->config().estimators[estimator].name);
  } else {
    line_.append("null");
  }
}
void JsonLinesListener::End() {
  line_.append("}\n");
  sink_(line_);
}

void JsonLinesListener::WriteStart(const std::string& version, const std::string& input,
                                   int udp_port) {
  Begin("start");
  Key("version");
  Str(version);
  Key("input");
  Str(input);
  Key("udp_port");
  if (udp_port > 0) {
    Int(udp_port);
  } else {
    line_.append("null");
  }
  Key("estimators");
  line_.push_back('[');
  if (service_ != nullptr) {
    for (int i = 0; i < service_->estimators(); ++i) {
      if (i > 0) line_.push_back(',');
      Str(service_->config().estimators[i].name);
    }
  }
  line_.push_back(']');
  End();
}

void JsonLinesListener::OnDecision(int estimator, const Decision& d, Health health) {
  Begin("decision");
  Name(estimator);
  Key("t");
  Num(d.t_end_s);
  Key("status");
  Str(DecisionStatusName(d.status));
  Key("speed_mps");
  Num(d.speed_mps);
  Key("bin");
  Int(d.bin);
  Key("cutoff_hz");
  Num(d.cutoff_hz);
  Key("score_m2_s2");
  Num(d.score_m2_s2);
  Key("threshold_m2_s2");
  Num(d.threshold_m2_s2);
  Key("window_flagged");
  Bool(d.window_flagged);
  Key("flagged");
  Bool(d.flagged);
  Key("health");
  Str(HealthName(health));
  End();
}

void JsonLinesListener::OnHealthChange(int estimator, double t_s, Health from, Health to) {
  Begin("state");
  Name(estimator);
  Key("t");
  Num(t_s);
  Key("from");
  Str(HealthName(from));
  Key("to");
  Str(HealthName(to));
  End();
}

void JsonLinesListener::OnError(const ServiceError& e) {
  Begin("error");
  Key("kind");
  Str(ErrorKindName(e.kind));
  Name(e.estimator);
  Key("line");
  Int(e.line_number);
  Key("message");
  // Raw bytes of a hostile line escaped, so that the output stays UTF-8.
  Str(EscapeBytes(e.message));
  End();
}

void JsonLinesListener::OnConfig(int estimator, const std::string& path,
                                 const std::string& reason, double t_s) {
  Begin("config");
  Name(estimator);
  Key("path");
  Str(path);
  Key("reason");
  Str(reason);
  Key("after_t");
  Num(t_s);
  End();
}

void JsonLinesListener::OnLearning(int estimator, bool learning, std::int64_t windows) {
  Begin("learn");
  Name(estimator);
  Key("learning");
  Bool(learning);
  Key("windows");
  Int(windows);
  End();
}

void JsonLinesListener::OnCommit(int estimator, const std::string& config_path,
                                 const std::string& stats_path,
                                 const calib::StatsConfigSummary& s,
                                 const DetectorConfig& config) {
  Begin("commit");
  Name(estimator);
  Key("config");
  Str(config_path);
  Key("stats");
  Str(stats_path);
  Key("windows");
  Int(s.windows);
  Key("populated_bins");
  Int(s.populated_bins);
  Key("threshold_m2_s2");
  Num(config.threshold_m2_s2);
  Key("relative_error_bound");
  Num(s.relative_error_bound);
  Key("marginal_cutoff_bins");
  Int(s.marginal_cutoff_bins);
  Key("out_of_range_quantiles");
  Int(s.out_of_range_quantiles);
  End();
}

void JsonLinesListener::OnStatus(const ServiceStatus& s) {
  Begin("status");
  Key("uptime_s");
  Num(s.uptime_s);
  Key("lines");
  Int(s.lines);
  Key("received");
  Int(s.received);
  Key("dropped");
  Int(s.dropped);
  Key("malformed");
  Int(s.malformed);
  Key("suppressed_errors");
  Int(s.suppressed_errors);
  Key("estimators");
  line_.push_back('[');
  bool first = true;
  for (const EstimatorStatus& e : s.estimators) {
    if (!first) line_.push_back(',');
    first = false;
    line_.append("{\"name\":");
    Str(e.name);
    Key("health");
    Str(HealthName(e.health));
    Key("config");
    Str(e.config_path);
    Key("samples");
    Int(e.samples);
    Key("rejected");
    Int(e.rejected);
    Key("invalid");
    Int(e.invalid);
    Key("rate_hz");
    Num(e.rate_hz);
    Key("decisions");
    Int(e.decisions);
    Key("scored");
    Int(e.scored);
    Key("flagged");
    Int(e.flagged);
    Key("last_t");
    Num(e.last_t_s);
    Key("silent_s");
    Num(e.silent_s);
    Key("learning");
    Bool(e.learning);
    Key("learned_windows");
    Int(e.learned_windows);
    Key("learned_s");
    Num(e.learned_s);
    Key("switches");
    Int(e.switches);
    line_.push_back('}');
  }
  line_.push_back(']');
  End();
}

}  // namespace lostplot::service
