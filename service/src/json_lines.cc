#include "lostplot/service/json_lines.h"

#include "lostplot/base/number_format.h"

namespace lostplot::service {

JsonLinesListener::JsonLinesListener(std::function<void(std::string_view)> sink)
    : sink_(std::move(sink)) {
  json_.Reserve(4096, 8);
  line_.reserve(4096);
}

void JsonLinesListener::Begin(const char* type) {
  json_.Clear();
  json_.BeginObject().Key("type").String(type);
}
void JsonLinesListener::Key(const char* key) { json_.Key(key); }
void JsonLinesListener::Str(std::string_view value) { json_.String(value); }
void JsonLinesListener::Num(double value) { json_.Number(value); }
void JsonLinesListener::Int(long long value) { json_.Int(value); }
void JsonLinesListener::Bool(bool value) { json_.Bool(value); }
void JsonLinesListener::Name(int estimator) {
  Key("estimator");
  if (service_ != nullptr && estimator >= 0 && estimator < service_->estimators()) {
    Str(service_->config().estimators[estimator].name);
  } else {
    json_.Null();
  }
}
void JsonLinesListener::End() {
  json_.EndObject();
  // The line with its newline, in memory reserved at construction.
  line_.assign(json_.text());
  line_.push_back('\n');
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
    json_.Null();
  }
  Key("estimators");
  json_.BeginArray();
  if (service_ != nullptr) {
    for (int i = 0; i < service_->estimators(); ++i) {
      Str(service_->config().estimators[i].name);
    }
  }
  json_.EndArray();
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
  Key("threshold_error_bound");
  Num(s.threshold_error_bound);
  Key("marginal_cutoff_bins");
  Int(s.marginal_cutoff_bins);
  Key("out_of_range_quantiles");
  Int(s.out_of_range_quantiles);
  Key("cutoff_hz");
  Num(config.bins.empty() ? 0.0 : config.bins[0].cutoff_hz);
  Key("threshold_pooling");
  Str(ThresholdPoolingName(config.threshold_pooling));
  Key("pooling_flights");
  Int(config.pooling_flights);
  Key("pooling_note");
  Str(s.pooling_note);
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
  json_.BeginArray();
  for (const EstimatorStatus& e : s.estimators) {
    json_.BeginObject();
    Key("name");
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
    Key("wrong_rate");
    Int(e.wrong_rate);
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
    Key("learned_flights");
    Int(e.learned_flights);
    Key("learned_s");
    Num(e.learned_s);
    Key("switches");
    Int(e.switches);
    json_.EndObject();
  }
  json_.EndArray();
  End();
}

}  // namespace lostplot::service
