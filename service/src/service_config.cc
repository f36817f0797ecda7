// YAML reading of the service config. Every level has a list of allowed
// keys (YamlReader, in the service config's wording), so that unknown keys,
// wrong types and out-of-range values are errors naming the key and its line.
#include "lostplot/service/service_config.h"

#include <yaml-cpp/yaml.h>

#include "lostplot/base/file_io.h"
#include "lostplot/base/yaml_reader.h"

namespace lostplot::service {
namespace {

// The service config's wording of the shared reader's errors: the top level
// is called '(top)', no value is quoted back, and a null string is "".
YamlWording ServiceWording() {
  YamlWording w;
  w.top_level_key = "(top)";
  w.non_scalar_key = "keys must be names";
  w.describe = nullptr;
  w.null_string_is_empty = true;
  return w;
}

// The shared strict reader, plus paths resolved against the config's folder.
class Reader : public YamlReader {
 public:
  Reader(std::string source, std::string base_dir)
      : YamlReader(std::move(source), ServiceWording()),
        base_dir_(std::move(base_dir)) {}

  // A string; a relative path is made relative to the config's folder.
  Status Path(const YAML::Node& map, const std::string& parent,
              const char* name, std::string* out) const {
    Status status = String(map, parent, name, out);
    if (status.ok() && !out->empty() && (*out)[0] != '/' && !base_dir_.empty()) {
      *out = base_dir_ + "/" + *out;
    }
    return status;
  }

 private:
  std::string base_dir_;
};

Status ParseEstimator(const Reader& r, const YAML::Node& node,
                      const std::string& key, EstimatorSpec* e) {
  LOSTPLOT_RETURN_IF_ERROR(r.Map(node, key,
                                 {"name", "config", "learned_config",
                                  "stale_timeout_s", "hysteresis", "learn"}));
  if (!node["name"].IsDefined()) return r.Error(node, Reader::Join(key, "name"), "missing (required)");
  if (!node["config"].IsDefined()) return r.Error(node, Reader::Join(key, "config"), "missing (required)");
  LOSTPLOT_RETURN_IF_ERROR(r.String(node, key, "name", &e->name));
  LOSTPLOT_RETURN_IF_ERROR(r.Path(node, key, "config", &e->config_path));
  LOSTPLOT_RETURN_IF_ERROR(r.Path(node, key, "learned_config", &e->learned_config_path));
  LOSTPLOT_RETURN_IF_ERROR(r.Number(node, key, "stale_timeout_s", false, 1e-3, 3600, &e->stale_timeout_s));
  if (node["hysteresis"].IsDefined()) {
    const YAML::Node h = node["hysteresis"];
    const std::string hk = Reader::Join(key, "hysteresis");
    LOSTPLOT_RETURN_IF_ERROR(r.Map(h, hk, {"degrade_after", "recover_after"}));
    LOSTPLOT_RETURN_IF_ERROR(r.Integer(h, hk, "degrade_after", false, 1, 10000, &e->hysteresis.degrade_after));
    LOSTPLOT_RETURN_IF_ERROR(r.Integer(h, hk, "recover_after", false, 1, 10000, &e->hysteresis.recover_after));
  }
  if (node["learn"].IsDefined()) {
    const YAML::Node l = node["learn"];
    const std::string lk = Reader::Join(key, "learn");
    LOSTPLOT_RETURN_IF_ERROR(r.Map(l, lk, {"enabled", "max_speed_mps", "histogram_min_m2_s2",
                                           "histogram_max_m2_s2", "bins_per_decade", "max_flights",
                                           "threshold_pooling", "stats"}));
    LearnSpec& s = e->learn;
    LOSTPLOT_RETURN_IF_ERROR(r.Bool(l, lk, "enabled", &s.enabled));
    LOSTPLOT_RETURN_IF_ERROR(r.Number(l, lk, "max_speed_mps", false, 1e-3, 1000, &s.max_speed_mps));
    LOSTPLOT_RETURN_IF_ERROR(r.Number(l, lk, "histogram_min_m2_s2", false, 1e-300, 1, &s.histogram_min_m2_s2));
    LOSTPLOT_RETURN_IF_ERROR(r.Number(l, lk, "histogram_max_m2_s2", false, 1e-300, 1e12, &s.histogram_max_m2_s2));
    LOSTPLOT_RETURN_IF_ERROR(r.Integer(l, lk, "bins_per_decade", false, 1, 10000, &s.bins_per_decade));
    LOSTPLOT_RETURN_IF_ERROR(r.Integer(l, lk, "max_flights", false, 1, 10000, &s.max_flights));
    int pooling = static_cast<int>(s.threshold_pooling);
    LOSTPLOT_RETURN_IF_ERROR(r.Choice(l, lk, "threshold_pooling",
                                      {"windows", "flights", "next_flight"}, &pooling));
    s.threshold_pooling = static_cast<ThresholdPooling>(pooling);
    LOSTPLOT_RETURN_IF_ERROR(r.Path(l, lk, "stats", &s.stats_path));
  }
  return Status::Ok();
}

bool ValidName(const std::string& name) {
  if (name.empty() || name.size() > 64) return false;
  for (char c : name) {
    const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') ||
                    (c >= '0' && c <= '9') || c == '_' || c == '-' || c == '.';
    if (!ok) return false;
  }
  return true;
}

}  // namespace

const char* InputSourceName(InputSource source) {
  return source == InputSource::kUdp ? "udp" : "stdin";
}

const char* InputFormatName(InputFormat format) {
  switch (format) {
    case InputFormat::kCsv: return "csv";
    case InputFormat::kJson: return "json";
    default: return "auto";
  }
}

Status ServiceConfig::Validate() const {
  if (schema_version != kServiceConfigSchemaVersion) {
    return Status::Config("key 'schema_version': unsupported version " +
                          std::to_string(schema_version) + " (this build reads " +
                          std::to_string(kServiceConfigSchemaVersion) + ")");
  }
  if (input.udp_port < 0 || input.udp_port > 65535) {
    return Status::Config("key 'input.udp_port': must be in [0, 65535]");
  }
  if (input.queue_capacity < 1 || input.queue_capacity > 1000000) {
    return Status::Config("key 'input.queue_capacity': must be in [1, 1e6]");
  }
  if (input.max_line_bytes < 64 || input.max_line_bytes > 65536) {
    return Status::Config("key 'input.max_line_bytes': must be in [64, 65536]");
  }
  if (input.on_full == OverflowPolicy::kBlock && input.source == InputSource::kUdp) {
    return Status::Config("key 'input.on_full': 'block' is only for stdin input");
  }
  if (!(status_interval_s >= 0.0 && status_interval_s <= 86400.0)) {
    return Status::Config("key 'status_interval_s': must be in [0, 86400]");
  }
  if (max_errors_per_s < 1 || max_errors_per_s > 1000000) {
    return Status::Config("key 'max_errors_per_s': must be in [1, 1e6]");
  }
  if (estimators.empty()) {
    return Status::Config("key 'estimators': at least one estimator is required");
  }
  for (std::size_t i = 0; i < estimators.size(); ++i) {
    const EstimatorSpec& e = estimators[i];
    const std::string key = "estimators[" + std::to_string(i) + "]";
    if (!ValidName(e.name)) {
      return Status::Config("key '" + key + ".name': '" + e.name +
                            "' must be 1 to 64 of A-Z a-z 0-9 _ . -");
    }
    for (std::size_t j = 0; j < i; ++j) {
      if (estimators[j].name == e.name) {
        return Status::Config("key '" + key + ".name': duplicate name '" + e.name + "'");
      }
    }
    if (e.config_path.empty()) {
      return Status::Config("key '" + key + ".config': must name a detector config");
    }
    if (!(e.stale_timeout_s > 0.0 && e.stale_timeout_s <= 3600.0)) {
      return Status::Config("key '" + key + ".stale_timeout_s': must be in (0, 3600]");
    }
    if (e.hysteresis.degrade_after < 1 || e.hysteresis.degrade_after > 10000 ||
        e.hysteresis.recover_after < 1 || e.hysteresis.recover_after > 10000) {
      return Status::Config("key '" + key + ".hysteresis': counts must be in [1, 10000]");
    }
    const LearnSpec& l = e.learn;
    if (!(l.max_speed_mps > 0.0 && l.max_speed_mps <= 1000.0)) {
      return Status::Config("key '" + key + ".learn.max_speed_mps': must be in (0, 1000]");
    }
    if (!(l.histogram_min_m2_s2 > 0.0 && l.histogram_min_m2_s2 < 1.0 &&
          l.histogram_max_m2_s2 > l.histogram_min_m2_s2 &&
          l.histogram_max_m2_s2 <= 1e12)) {
      return Status::Config("key '" + key +
                            ".learn.histogram_*': need 0 < min < 1, min < max <= 1e12");
    }
    if (l.bins_per_decade < 1 || l.bins_per_decade > 10000) {
      return Status::Config("key '" + key + ".learn.bins_per_decade': must be in [1, 10000]");
    }
    if (l.max_flights < 1 || l.max_flights > 10000) {
      return Status::Config("key '" + key + ".learn.max_flights': must be in [1, 10000]");
    }
  }
  return Status::Ok();
}

int ServiceConfig::EstimatorIndex(std::string_view name) const {
  for (std::size_t i = 0; i < estimators.size(); ++i) {
    if (estimators[i].name == name) return static_cast<int>(i);
  }
  return -1;
}

Status ParseServiceConfig(std::string_view yaml_text,
                          const std::string& source_name,
                          const std::string& base_dir, ServiceConfig* config) {
  *config = ServiceConfig();
  const Reader r(source_name, base_dir);
  YAML::Node root;
  LOSTPLOT_RETURN_IF_ERROR(r.Load(std::string(yaml_text), &root));
  LOSTPLOT_RETURN_IF_ERROR(r.Map(root, "", {"schema_version", "input", "emit_decisions",
                                            "status_interval_s", "max_errors_per_s",
                                            "estimators"}));
  if (!root["schema_version"].IsDefined()) {
    return r.Error(root, "schema_version", "missing (required)");
  }
  LOSTPLOT_RETURN_IF_ERROR(r.Integer(root, "", "schema_version", false, 0, 1e6, &config->schema_version));
  if (config->schema_version != kServiceConfigSchemaVersion) {
    return r.Error(root["schema_version"], "schema_version",
                   "unsupported version " + std::to_string(config->schema_version) +
                       " (this build reads " + std::to_string(kServiceConfigSchemaVersion) + ")");
  }
  if (root["input"].IsDefined()) {
    const YAML::Node in = root["input"];
    LOSTPLOT_RETURN_IF_ERROR(r.Map(in, "input", {"source", "udp_port", "format",
                                                 "queue_capacity", "max_line_bytes", "on_full",
                                                 "max_speed_mps"}));
    LOSTPLOT_RETURN_IF_ERROR(r.Number(in, "input", "max_speed_mps", false, 1e-3, 1e7,
                                      &config->input.max_speed_mps));
    int source = static_cast<int>(config->input.source);
    LOSTPLOT_RETURN_IF_ERROR(r.Choice(in, "input", "source", {"stdin", "udp"}, &source));
    config->input.source = static_cast<InputSource>(source);
    LOSTPLOT_RETURN_IF_ERROR(r.Integer(in, "input", "udp_port", false, 0, 65535, &config->input.udp_port));
    int format = static_cast<int>(config->input.format);
    LOSTPLOT_RETURN_IF_ERROR(r.Choice(in, "input", "format", {"auto", "csv", "json"}, &format));
    config->input.format = static_cast<InputFormat>(format);
    LOSTPLOT_RETURN_IF_ERROR(r.Integer(in, "input", "queue_capacity", false, 1, 1e6,
                                       &config->input.queue_capacity));
    LOSTPLOT_RETURN_IF_ERROR(r.Integer(in, "input", "max_line_bytes", false, 64, 65536,
                                       &config->input.max_line_bytes));
    int on_full = static_cast<int>(config->input.on_full);
    LOSTPLOT_RETURN_IF_ERROR(r.Choice(in, "input", "on_full", {"drop", "block"}, &on_full));
    config->input.on_full = static_cast<OverflowPolicy>(on_full);
  }
  LOSTPLOT_RETURN_IF_ERROR(r.Bool(root, "", "emit_decisions", &config->emit_decisions));
  LOSTPLOT_RETURN_IF_ERROR(r.Number(root, "", "status_interval_s", false, 0, 86400,
                                    &config->status_interval_s));
  LOSTPLOT_RETURN_IF_ERROR(r.Integer(root, "", "max_errors_per_s", false, 1, 1e6,
                                     &config->max_errors_per_s));
  const YAML::Node list = root["estimators"];
  if (!list.IsDefined() || !list.IsSequence() || list.size() == 0) {
    return r.Error(list.IsDefined() ? list : root, "estimators",
                   "expected a non-empty list of estimators");
  }
  for (std::size_t i = 0; i < list.size(); ++i) {
    EstimatorSpec e;
    LOSTPLOT_RETURN_IF_ERROR(ParseEstimator(r, list[i], "estimators[" + std::to_string(i) + "]", &e));
    config->estimators.push_back(std::move(e));
  }
  const Status status = config->Validate();
  if (!status.ok()) return Status::Config(source_name + ": " + status.message());
  return Status::Ok();
}

Status LoadServiceConfig(const std::string& path, ServiceConfig* config) {
  std::string text;
  const Status status = ReadFile(path, &text);
  if (!status.ok()) return Status::Config(status.message());
  std::string base_dir;
  const auto slash = path.find_last_of('/');
  if (slash != std::string::npos) base_dir = path.substr(0, slash == 0 ? 1 : slash);
  return ParseServiceConfig(text, path, base_dir, config);
}

}  // namespace lostplot::service
