// Parsing of multi-estimator scenario files (multi_estimator.h): the
// `estimators` and `fly_on` keys are read here and removed; the rest goes to
// ParseScenario unchanged (re-emitted, so its error messages give line
// numbers of the re-emitted text, not of the file).
#include <yaml-cpp/yaml.h>

#include <set>

#include "lostplot/base/file_io.h"
#include "lostplot/sim/multi_estimator.h"
#include "yaml_util.h"

namespace lostplot::sim {
namespace {

Status ReadSmoother(const YAML::Node& node, const yaml::Where& where,
                    SmootherConfig* out) {
  LOSTPLOT_RETURN_IF_ERROR(yaml::CheckMap(
      node, where,
      {"window_keyframes", "keyframe_min_interval_s", "max_iterations",
       "prior_position_sigma_m", "prior_velocity_sigma_mps",
       "prior_attitude_sigma_rad", "prior_accel_bias_sigma_mps2",
       "prior_gyro_bias_sigma_rps", "imu_noise_scale",
       "measurement_noise_scale"}));
  LOSTPLOT_RETURN_IF_ERROR(
      yaml::GetInt(node, "window_keyframes", where, &out->window_keyframes));
  LOSTPLOT_RETURN_IF_ERROR(yaml::GetDouble(node, "keyframe_min_interval_s", where,
                               &out->keyframe_min_interval_s));
  LOSTPLOT_RETURN_IF_ERROR(
      yaml::GetInt(node, "max_iterations", where, &out->max_iterations));
  LOSTPLOT_RETURN_IF_ERROR(yaml::GetDouble(node, "prior_position_sigma_m", where,
                               &out->prior_position_sigma_m));
  LOSTPLOT_RETURN_IF_ERROR(yaml::GetDouble(node, "prior_velocity_sigma_mps", where,
                               &out->prior_velocity_sigma_mps));
  LOSTPLOT_RETURN_IF_ERROR(yaml::GetDouble(node, "prior_attitude_sigma_rad", where,
                               &out->prior_attitude_sigma_rad));
  LOSTPLOT_RETURN_IF_ERROR(yaml::GetDouble(node, "prior_accel_bias_sigma_mps2", where,
                               &out->prior_accel_bias_sigma_mps2));
  LOSTPLOT_RETURN_IF_ERROR(yaml::GetDouble(node, "prior_gyro_bias_sigma_rps", where,
                               &out->prior_gyro_bias_sigma_rps));
  LOSTPLOT_RETURN_IF_ERROR(
      yaml::GetDouble(node, "imu_noise_scale", where, &out->imu_noise_scale));
  LOSTPLOT_RETURN_IF_ERROR(yaml::GetDouble(node, "measurement_noise_scale", where,
                               &out->measurement_noise_scale));
  const Status valid = out->Validate();
  if (!valid.ok()) return yaml::Error(where, node, valid.message());
  return Status::Ok();
}

}  // namespace

Status MultiScenarioConfig::Validate() const {
  LOSTPLOT_RETURN_IF_ERROR(scenario.Validate());
  const std::string& source = scenario.source;
  if (estimators.empty())
    return Status::Config(source + ": estimators: at least one is needed");
  std::set<std::string> names;
  for (const EstimatorSpec& e : estimators) {
    if (e.name.empty() || e.name.find('/') != std::string::npos ||
        !names.insert(e.name).second) {
      return Status::Config(source + ": estimators: name '" + e.name +
                            "' is empty, has a '/' or is repeated");
    }
    if (!(e.output_rate_hz >= 1.0 && e.output_rate_hz <= 1000.0)) {
      return Status::Config(source + ": estimators: " + e.name +
                            ": output_rate_hz out of [1, 1000]");
    }
    if (e.sensors.empty()) {
      return Status::Config(source + ": estimators: " + e.name +
                            ": sensors: at least one is needed");
    }
    for (const std::string& s : e.sensors) {
      bool found = false;
      for (const SensorConfig& c : scenario.sensors) found |= c.name == s;
      if (!found) {
        return Status::Config(source + ": estimators: " + e.name +
                              ": sensor '" + s + "' is not in sensors");
      }
    }
    LOSTPLOT_RETURN_IF_ERROR(e.smoother.Validate());
  }
  if (fly_on < 0 || fly_on >= static_cast<int>(estimators.size()))
    return Status::Config(source + ": fly_on: not an estimator name");
  return Status::Ok();
}

Status ParseMultiScenario(const std::string& text, const std::string& source,
                          const std::string& base_dir,
                          MultiScenarioConfig* config) {
  *config = MultiScenarioConfig();
  YAML::Node root;
  LOSTPLOT_RETURN_IF_ERROR(yaml::Parse(text, source, &root));
  const yaml::Where where{source, ""};
  if (!root.IsMap() || !root["estimators"] ||
      !root["estimators"].IsSequence()) {
    return yaml::Error(where.Child("estimators"), root,
                       "missing (a list of estimators)");
  }
  const YAML::Node list = root["estimators"];
  for (std::size_t i = 0; i < list.size(); ++i) {
    const YAML::Node node = list[i];
    const yaml::Where at = where.Child("estimators").Index(i);
    LOSTPLOT_RETURN_IF_ERROR(yaml::CheckMap(
        node, at,
        {"name", "backend", "sensors", "output_rate_hz", "smoother"}));
    EstimatorSpec spec;
    LOSTPLOT_RETURN_IF_ERROR(yaml::GetString(node, "name", at, &spec.name));
    std::string backend = "ekf";
    LOSTPLOT_RETURN_IF_ERROR(yaml::GetString(node, "backend", at, &backend));
    if (backend == "ekf") {
      spec.backend = EstimatorBackend::kEkf;
    } else if (backend == "smoother") {
      spec.backend = EstimatorBackend::kSmoother;
    } else {
      return yaml::Error(at.Child("backend"), node["backend"],
                         "must be ekf or smoother");
    }
    LOSTPLOT_RETURN_IF_ERROR(yaml::GetStringList(node, "sensors", at, &spec.sensors));
    LOSTPLOT_RETURN_IF_ERROR(
        yaml::GetDouble(node, "output_rate_hz", at, &spec.output_rate_hz));
    if (node["smoother"]) {
      LOSTPLOT_RETURN_IF_ERROR(
          ReadSmoother(node["smoother"], at.Child("smoother"), &spec.smoother));
    }
    config->estimators.push_back(spec);
  }
  std::string fly_on = config->estimators.empty()
                           ? std::string()
                           : config->estimators.front().name;
  LOSTPLOT_RETURN_IF_ERROR(yaml::GetString(root, "fly_on", where, &fly_on));
  config->fly_on = -1;
  for (std::size_t i = 0; i < config->estimators.size(); ++i) {
    if (config->estimators[i].name == fly_on)
      config->fly_on = static_cast<int>(i);
  }
  root.remove("estimators");
  root.remove("fly_on");
  YAML::Emitter emitter;
  emitter << root;
  LOSTPLOT_RETURN_IF_ERROR(
      ParseScenario(emitter.c_str(), source, base_dir, &config->scenario));
  return config->Validate();
}

Status LoadMultiScenario(const std::string& path, MultiScenarioConfig* config) {
  std::string text;
  LOSTPLOT_RETURN_IF_ERROR(ReadFile(path, &text));
  return ParseMultiScenario(text, path, yaml::DirName(path), config);
}

}  // namespace lostplot::sim
