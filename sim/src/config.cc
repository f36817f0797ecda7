#include "lostplot/sim/config.h"

#include <cmath>
#include <cstdlib>
#include <set>

#include "lostplot/base/file_io.h"
#include "lostplot/base/number_format.h"
#include "yaml_util.h"

#ifndef LOSTPLOT_SIM_MODELS_DIR
#define LOSTPLOT_SIM_MODELS_DIR "models"
#endif

namespace lostplot::sim {
namespace {

using yaml::Where;

// Range checks that name the file, the key and the value.
struct RangeChecker {
  const std::string& source;
  Status status;
  void Check(const std::string& key, double value, double low, double high,
             bool low_open = false) {
    if (!status.ok()) return;
    const bool ok = std::isfinite(value) &&
                    (low_open ? value > low : value >= low) && value <= high;
    if (!ok) {
      status = Status::Config(source + ": key '" + key + "': value " +
                              FormatNumber(value) + " out of range " +
                              (low_open ? "(" : "[") + FormatNumber(low) +
                              ", " + FormatNumber(high) + "]");
    }
  }
};

const char* kTrajectoryNames[] = {"hover", "circle", "figure8", "lawnmower",
                                  "waypoints"};
const char* kFaultNames[] = {"noise_inflation", "heavy_tailed_noise",
                             "uniform_garbage", "spikes",
                             "bias_step",       "drift",
                             "scale",           "stuck",
                             "dropout",         "delay",
                             "time_offset",     "intermittent",
                             "imu_vibration",   "imu_bias_step",
                             "degeneracy",      "moving_reference"};
constexpr int kFaultTypeCount = 16;

Status ReadTrajectory(const YAML::Node& node, const Where& where,
                      TrajectoryConfig* t) {
  LOSTPLOT_RETURN_IF_ERROR(yaml::CheckMap(
      node, where,
      {"type", "altitude_m", "speed_mps", "size_m", "spacing_m", "lines",
       "waypoints", "takeoff_s", "ramp_s", "landing_s"}));
  std::string type;
  LOSTPLOT_RETURN_IF_ERROR(yaml::GetString(node, "type", where, &type));
  if (!type.empty()) {
    bool found = false;
    for (int i = 0; i < 5; ++i) {
      if (type == kTrajectoryNames[i]) {
        t->type = static_cast<TrajectoryType>(i);
        found = true;
      }
    }
    if (!found) {
      return yaml::Error(
          where.Child("type"), node["type"],
          "unknown trajectory '" + type +
              "' (hover, circle, figure8, lawnmower, waypoints)");
    }
  }
  LOSTPLOT_RETURN_IF_ERROR(yaml::GetDouble(node, "altitude_m", where, &t->altitude_m));
  LOSTPLOT_RETURN_IF_ERROR(yaml::GetDouble(node, "speed_mps", where, &t->speed_mps));
  LOSTPLOT_RETURN_IF_ERROR(yaml::GetDouble(node, "size_m", where, &t->size_m));
  LOSTPLOT_RETURN_IF_ERROR(yaml::GetDouble(node, "spacing_m", where, &t->spacing_m));
  LOSTPLOT_RETURN_IF_ERROR(yaml::GetInt(node, "lines", where, &t->lines));
  LOSTPLOT_RETURN_IF_ERROR(yaml::GetInt(node, "waypoints", where, &t->waypoints));
  LOSTPLOT_RETURN_IF_ERROR(yaml::GetDouble(node, "takeoff_s", where, &t->takeoff_s));
  LOSTPLOT_RETURN_IF_ERROR(yaml::GetDouble(node, "ramp_s", where, &t->ramp_s));
  LOSTPLOT_RETURN_IF_ERROR(yaml::GetDouble(node, "landing_s", where, &t->landing_s));
  return Status::Ok();
}

Status ReadController(const YAML::Node& node, const Where& where,
                      ControllerConfig* c) {
  LOSTPLOT_RETURN_IF_ERROR(yaml::CheckMap(
      node, where,
      {"fly_on_truth", "position_gain", "velocity_gain", "integral_gain",
       "attitude_gain", "rate_gain", "max_tilt_rad"}));
  LOSTPLOT_RETURN_IF_ERROR(yaml::GetBool(node, "fly_on_truth", where, &c->fly_on_truth));
  LOSTPLOT_RETURN_IF_ERROR(yaml::GetDouble(node, "position_gain", where, &c->position_gain));
  LOSTPLOT_RETURN_IF_ERROR(yaml::GetDouble(node, "velocity_gain", where, &c->velocity_gain));
  LOSTPLOT_RETURN_IF_ERROR(yaml::GetDouble(node, "integral_gain", where, &c->integral_gain));
  LOSTPLOT_RETURN_IF_ERROR(yaml::GetDouble(node, "attitude_gain", where, &c->attitude_gain));
  LOSTPLOT_RETURN_IF_ERROR(yaml::GetDouble(node, "rate_gain", where, &c->rate_gain));
  LOSTPLOT_RETURN_IF_ERROR(yaml::GetDouble(node, "max_tilt_rad", where, &c->max_tilt_rad));
  return Status::Ok();
}

Status ReadWind(const YAML::Node& node, const Where& where, WindConfig* w) {
  LOSTPLOT_RETURN_IF_ERROR(yaml::CheckMap(
      node, where, {"mean_mps", "turbulence_sigma_mps", "length_scale_m"}));
  LOSTPLOT_RETURN_IF_ERROR(yaml::GetVector3(node, "mean_mps", where, &w->mean_mps));
  LOSTPLOT_RETURN_IF_ERROR(yaml::GetDouble(node, "turbulence_sigma_mps", where,
                         &w->turbulence_sigma_mps));
  LOSTPLOT_RETURN_IF_ERROR(yaml::GetDouble(node, "length_scale_m", where, &w->length_scale_m));
  return Status::Ok();
}

Status ReadImu(const YAML::Node& node, const Where& where, ImuConfig* imu) {
  LOSTPLOT_RETURN_IF_ERROR(yaml::CheckMap(
      node, where,
      {"rate_hz", "latency_s", "accelerometer_noise_density",
       "gyroscope_noise_density", "accelerometer_random_walk",
       "gyroscope_random_walk", "accelerometer_turn_on_bias_sigma",
       "gyroscope_turn_on_bias_sigma", "accelerometer_saturation",
       "gyroscope_saturation", "vibration_accel_amplitude",
       "vibration_gyro_amplitude"}));
  LOSTPLOT_RETURN_IF_ERROR(yaml::GetDouble(node, "rate_hz", where, &imu->rate_hz));
  LOSTPLOT_RETURN_IF_ERROR(yaml::GetDouble(node, "latency_s", where, &imu->latency_s));
  LOSTPLOT_RETURN_IF_ERROR(yaml::GetDouble(node, "accelerometer_noise_density", where,
                         &imu->accelerometer_noise_density));
  LOSTPLOT_RETURN_IF_ERROR(yaml::GetDouble(node, "gyroscope_noise_density", where,
                         &imu->gyroscope_noise_density));
  LOSTPLOT_RETURN_IF_ERROR(yaml::GetDouble(node, "accelerometer_random_walk", where,
                         &imu->accelerometer_random_walk));
  LOSTPLOT_RETURN_IF_ERROR(yaml::GetDouble(node, "gyroscope_random_walk", where,
                         &imu->gyroscope_random_walk));
  LOSTPLOT_RETURN_IF_ERROR(yaml::GetDouble(node, "accelerometer_turn_on_bias_sigma", where,
                         &imu->accelerometer_turn_on_bias_sigma));
  LOSTPLOT_RETURN_IF_ERROR(yaml::GetDouble(node, "gyroscope_turn_on_bias_sigma", where,
                         &imu->gyroscope_turn_on_bias_sigma));
  LOSTPLOT_RETURN_IF_ERROR(yaml::GetDouble(node, "accelerometer_saturation", where,
                         &imu->accelerometer_saturation));
  LOSTPLOT_RETURN_IF_ERROR(yaml::GetDouble(node, "gyroscope_saturation", where,
                         &imu->gyroscope_saturation));
  LOSTPLOT_RETURN_IF_ERROR(yaml::GetDouble(node, "vibration_accel_amplitude", where,
                         &imu->vibration_accel_amplitude));
  LOSTPLOT_RETURN_IF_ERROR(yaml::GetDouble(node, "vibration_gyro_amplitude", where,
                         &imu->vibration_gyro_amplitude));
  return Status::Ok();
}

Status ReadSensor(const YAML::Node& node, const Where& where, SensorConfig* s) {
  LOSTPLOT_RETURN_IF_ERROR(yaml::CheckMap(
      node, where,
      {"name", "type", "rate_hz", "latency_s", "position_noise_m",
       "attitude_noise_rad", "velocity_noise_mps", "noise_speed_gain"}));
  if (!node["name"]) return yaml::Error(where.Child("name"), node, "missing");
  if (!node["type"]) return yaml::Error(where.Child("type"), node, "missing");
  LOSTPLOT_RETURN_IF_ERROR(yaml::GetString(node, "name", where, &s->name));
  std::string type;
  LOSTPLOT_RETURN_IF_ERROR(yaml::GetString(node, "type", where, &type));
  if (type == "pose") {
    s->kind = SensorKind::kPose;
  } else if (type == "body_velocity") {
    s->kind = SensorKind::kBodyVelocity;
  } else if (type == "position") {
    s->kind = SensorKind::kPosition;
  } else {
    return yaml::Error(
        where.Child("type"), node["type"],
        "unknown sensor type '" + type + "' (pose, body_velocity, position)");
  }
  LOSTPLOT_RETURN_IF_ERROR(yaml::GetDouble(node, "rate_hz", where, &s->rate_hz));
  LOSTPLOT_RETURN_IF_ERROR(yaml::GetDouble(node, "latency_s", where, &s->latency_s));
  LOSTPLOT_RETURN_IF_ERROR(
      yaml::GetDouble(node, "position_noise_m", where, &s->position_noise_m));
  LOSTPLOT_RETURN_IF_ERROR(yaml::GetDouble(node, "attitude_noise_rad", where,
                         &s->attitude_noise_rad));
  LOSTPLOT_RETURN_IF_ERROR(yaml::GetDouble(node, "velocity_noise_mps", where,
                         &s->velocity_noise_mps));
  LOSTPLOT_RETURN_IF_ERROR(
      yaml::GetDouble(node, "noise_speed_gain", where, &s->noise_speed_gain));
  return Status::Ok();
}

Status ReadEkf(const YAML::Node& node, const Where& where, EkfConfig* e) {
  LOSTPLOT_RETURN_IF_ERROR(yaml::CheckMap(
      node, where,
      {"chi2_gating", "gate_probability", "gate_timeout_s",
       "initial_position_sigma_m", "initial_velocity_sigma_mps",
       "initial_attitude_sigma_rad", "initial_accel_bias_sigma_mps2",
       "initial_gyro_bias_sigma_rps", "imu_noise_scale",
       "measurement_noise_scale"}));
  LOSTPLOT_RETURN_IF_ERROR(yaml::GetBool(node, "chi2_gating", where, &e->chi2_gating));
  LOSTPLOT_RETURN_IF_ERROR(
      yaml::GetDouble(node, "gate_probability", where, &e->gate_probability));
  LOSTPLOT_RETURN_IF_ERROR(yaml::GetDouble(node, "gate_timeout_s", where, &e->gate_timeout_s));
  LOSTPLOT_RETURN_IF_ERROR(yaml::GetDouble(node, "initial_position_sigma_m", where,
                         &e->initial_position_sigma_m));
  LOSTPLOT_RETURN_IF_ERROR(yaml::GetDouble(node, "initial_velocity_sigma_mps", where,
                         &e->initial_velocity_sigma_mps));
  LOSTPLOT_RETURN_IF_ERROR(yaml::GetDouble(node, "initial_attitude_sigma_rad", where,
                         &e->initial_attitude_sigma_rad));
  LOSTPLOT_RETURN_IF_ERROR(yaml::GetDouble(node, "initial_accel_bias_sigma_mps2", where,
                         &e->initial_accel_bias_sigma_mps2));
  LOSTPLOT_RETURN_IF_ERROR(yaml::GetDouble(node, "initial_gyro_bias_sigma_rps", where,
                         &e->initial_gyro_bias_sigma_rps));
  LOSTPLOT_RETURN_IF_ERROR(yaml::GetDouble(node, "imu_noise_scale", where, &e->imu_noise_scale));
  LOSTPLOT_RETURN_IF_ERROR(yaml::GetDouble(node, "measurement_noise_scale", where,
                         &e->measurement_noise_scale));
  return Status::Ok();
}

std::string ResolveAirframe(const std::string& airframe,
                            const std::string& base_dir) {
  if (airframe.find('/') == std::string::npos &&
      airframe.find(".xml") == std::string::npos) {
    return ModelsDir() + "/" + airframe + ".xml";
  }
  return yaml::Resolve(base_dir, airframe);
}

// Which fault parameters each type takes.
struct ParamSpec {
  const char* key;
  bool vector;
};

std::vector<ParamSpec> ParamsOf(FaultType type) {
  switch (type) {
    case FaultType::kNoiseInflation:
      return {{"factor", false}};
    case FaultType::kHeavyTailedNoise:
      return {{"scale", false}, {"dof", false}};
    case FaultType::kUniformGarbage:
      return {{"probability", false}, {"half_range", false}};
    case FaultType::kSpikes:
      return {{"probability", false}, {"magnitude", false}};
    case FaultType::kBiasStep:
      return {{"offset", true}};
    case FaultType::kDrift:
      return {{"rate", true}};
    case FaultType::kScale:
      return {{"factor", false}};
    case FaultType::kStuck:
      return {};
    case FaultType::kDropout:
      return {};
    case FaultType::kDelay:
      return {{"extra_latency_s", false}};
    case FaultType::kTimeOffset:
      return {{"offset_s", false}};
    case FaultType::kIntermittent:
      return {{"loss_fraction", false}, {"burst_s", false}};
    case FaultType::kImuVibration:
      return {{"accel_amplitude", false}, {"gyro_amplitude", false}};
    case FaultType::kImuBiasStep:
      return {{"accel_offset", true}, {"gyro_offset", true}};
    case FaultType::kDegeneracy:
      return {{"axis", true}, {"mode", false}, {"sigma", false}};
    case FaultType::kMovingReference:
      return {{"velocity", true}};
  }
  return {};
}

Status ReadFault(const YAML::Node& node, const Where& where, FaultSpec* f) {
  LOSTPLOT_RETURN_IF_ERROR(yaml::CheckMap(
      node, where,
      {"name", "type", "sensor", "start_s", "duration_s", "parameters"}));
  for (const char* key : {"type", "sensor", "start_s", "duration_s"}) {
    if (!node[key]) return yaml::Error(where.Child(key), node, "missing");
  }
  std::string type;
  LOSTPLOT_RETURN_IF_ERROR(yaml::GetString(node, "type", where, &type));
  bool found = false;
  for (int i = 0; i < kFaultTypeCount; ++i) {
    if (type == kFaultNames[i]) {
      f->type = static_cast<FaultType>(i);
      found = true;
    }
  }
  if (!found) {
    std::string list;
    for (const char* n : kFaultNames)
      list += (list.empty() ? "" : ", ") + std::string(n);
    return yaml::Error(where.Child("type"), node["type"],
                       "unknown fault type '" + type + "' (" + list + ")");
  }
  f->name = type;
  f->source = where.source;
  f->line = node.Mark().line >= 0 ? node.Mark().line + 1 : 0;
  LOSTPLOT_RETURN_IF_ERROR(yaml::GetString(node, "name", where, &f->name));
  LOSTPLOT_RETURN_IF_ERROR(yaml::GetString(node, "sensor", where, &f->sensor));
  LOSTPLOT_RETURN_IF_ERROR(yaml::GetDouble(node, "start_s", where, &f->start_s));
  LOSTPLOT_RETURN_IF_ERROR(yaml::GetDouble(node, "duration_s", where, &f->duration_s));
  const std::vector<ParamSpec> params = ParamsOf(f->type);
  const YAML::Node p = node["parameters"];
  const Where pw = where.Child("parameters");
  if (p) {
    if (p.IsNull() && params.empty()) {
      // An empty parameters map.
    } else {
      std::vector<std::string> allowed;
      for (const ParamSpec& s : params) allowed.push_back(s.key);
      LOSTPLOT_RETURN_IF_ERROR(yaml::CheckMap(p, pw, allowed));
      LOSTPLOT_RETURN_IF_ERROR(yaml::GetDouble(p, "factor", pw, &f->factor));
      LOSTPLOT_RETURN_IF_ERROR(yaml::GetDouble(p, "scale", pw, &f->scale));
      LOSTPLOT_RETURN_IF_ERROR(yaml::GetDouble(p, "dof", pw, &f->dof));
      LOSTPLOT_RETURN_IF_ERROR(yaml::GetDouble(p, "probability", pw, &f->probability));
      LOSTPLOT_RETURN_IF_ERROR(yaml::GetDouble(p, "half_range", pw, &f->half_range));
      LOSTPLOT_RETURN_IF_ERROR(yaml::GetDouble(p, "magnitude", pw, &f->magnitude));
      LOSTPLOT_RETURN_IF_ERROR(yaml::GetDouble(p, "extra_latency_s", pw, &f->extra_latency_s));
      LOSTPLOT_RETURN_IF_ERROR(yaml::GetDouble(p, "offset_s", pw, &f->offset_s));
      LOSTPLOT_RETURN_IF_ERROR(yaml::GetDouble(p, "loss_fraction", pw, &f->loss_fraction));
      LOSTPLOT_RETURN_IF_ERROR(yaml::GetDouble(p, "burst_s", pw, &f->burst_s));
      LOSTPLOT_RETURN_IF_ERROR(yaml::GetDouble(p, "accel_amplitude", pw, &f->accel_amplitude));
      LOSTPLOT_RETURN_IF_ERROR(yaml::GetDouble(p, "gyro_amplitude", pw, &f->gyro_amplitude));
      LOSTPLOT_RETURN_IF_ERROR(yaml::GetDouble(p, "sigma", pw, &f->sigma));
      for (const char* key :
           {"offset", "rate", "axis", "velocity", "accel_offset"}) {
        LOSTPLOT_RETURN_IF_ERROR(yaml::GetVector3(p, key, pw, &f->vector));
      }
      LOSTPLOT_RETURN_IF_ERROR(yaml::GetVector3(p, "gyro_offset", pw, &f->gyro));
      std::string mode;
      LOSTPLOT_RETURN_IF_ERROR(yaml::GetString(p, "mode", pw, &mode));
      if (!mode.empty()) {
        if (mode != "frozen" && mode != "wrong") {
          return yaml::Error(pw.Child("mode"), p["mode"],
                             "expected frozen or wrong, got '" + mode + "'");
        }
        f->frozen = mode == "frozen";
      }
    }
  }
  // Ranges.
  const std::string prefix = where.path + ".";
  RangeChecker r{where.source, Status::Ok()};
  r.Check(prefix + "start_s", f->start_s, 0.0, 1e5);
  r.Check(prefix + "duration_s", f->duration_s, 0.0, 1e5, true);
  const std::string pp = prefix + "parameters.";
  switch (f->type) {
    case FaultType::kNoiseInflation:
      r.Check(pp + "factor", f->factor, 1.0, 1000.0);
      break;
    case FaultType::kHeavyTailedNoise:
      r.Check(pp + "scale", f->scale, 0.0, 100.0, true);
      r.Check(pp + "dof", f->dof, 0.5, 100.0);
      break;
    case FaultType::kUniformGarbage:
      r.Check(pp + "probability", f->probability, 0.0, 1.0);
      r.Check(pp + "half_range", f->half_range, 0.0, 1000.0, true);
      break;
    case FaultType::kSpikes:
      r.Check(pp + "probability", f->probability, 0.0, 1.0);
      r.Check(pp + "magnitude", f->magnitude, 0.0, 1000.0, true);
      break;
    case FaultType::kScale:
      r.Check(pp + "factor", f->factor, 0.1, 10.0);
      break;
    case FaultType::kDelay:
      r.Check(pp + "extra_latency_s", f->extra_latency_s, 0.0, 2.0);
      break;
    case FaultType::kTimeOffset:
      r.Check(pp + "offset_s", f->offset_s, -0.5, 2.0);
      break;
    case FaultType::kIntermittent:
      r.Check(pp + "loss_fraction", f->loss_fraction, 0.0, 1.0);
      r.Check(pp + "burst_s", f->burst_s, 0.0, 60.0, true);
      break;
    case FaultType::kImuVibration:
      r.Check(pp + "accel_amplitude", f->accel_amplitude, 0.0, 100.0);
      r.Check(pp + "gyro_amplitude", f->gyro_amplitude, 0.0, 10.0);
      break;
    case FaultType::kDegeneracy:
      r.Check(pp + "sigma", f->sigma, 0.0, 100.0);
      if (r.status.ok() && !(f->vector.norm() > 1e-9)) {
        return Status::Config(where.source + ": key '" + pp +
                              "axis': must be a non-zero vector");
      }
      break;
    default:
      for (int i = 0; i < 3; ++i) {
        r.Check(pp + "vector[" + std::to_string(i) + "]", f->vector[i], -1e3,
                1e3);
        r.Check(pp + "gyro_offset[" + std::to_string(i) + "]", f->gyro[i], -10,
                10);
      }
      break;
  }
  if (f->type == FaultType::kDegeneracy) f->vector.normalize();
  return r.status;
}

}  // namespace

const char* FaultTypeName(FaultType type) {
  return kFaultNames[static_cast<int>(type)];
}

std::string ModelsDir() {
  const char* env = std::getenv("LOSTPLOT_MODELS_DIR");
  if (env != nullptr && env[0] != '\0') return env;
  return LOSTPLOT_SIM_MODELS_DIR;
}

Status ScenarioConfig::Validate() const {
  RangeChecker r{source, Status::Ok()};
  r.Check("duration_s", duration_s, 5.0, 7200.0);
  r.Check("output_rate_hz", output_rate_hz, 1.0, 1000.0);
  r.Check("flyaway_distance_m", flyaway_distance_m, 1.0, 1000.0);
  const TrajectoryConfig& t = trajectory;
  r.Check("trajectory.altitude_m", t.altitude_m, 0.5, 100.0);
  r.Check("trajectory.speed_mps", t.speed_mps, 0.0, 20.0);
  r.Check("trajectory.size_m", t.size_m, 0.1, 500.0);
  r.Check("trajectory.spacing_m", t.spacing_m, 0.1, 100.0);
  r.Check("trajectory.lines", t.lines, 1, 100);
  r.Check("trajectory.waypoints", t.waypoints, 2, 1000);
  r.Check("trajectory.takeoff_s", t.takeoff_s, 1.0, 60.0);
  r.Check("trajectory.ramp_s", t.ramp_s, 0.0, 60.0);
  r.Check("trajectory.landing_s", t.landing_s, 1.0, 60.0);
  const ControllerConfig& c = controller;
  r.Check("controller.position_gain", c.position_gain, 0.0, 100.0);
  r.Check("controller.velocity_gain", c.velocity_gain, 0.0, 100.0);
  r.Check("controller.integral_gain", c.integral_gain, 0.0, 100.0);
  r.Check("controller.attitude_gain", c.attitude_gain, 0.0, 10000.0, true);
  r.Check("controller.rate_gain", c.rate_gain, 0.0, 10000.0, true);
  r.Check("controller.max_tilt_rad", c.max_tilt_rad, 0.0, 1.4, true);
  for (int i = 0; i < 3; ++i) {
    r.Check("wind.mean_mps[" + std::to_string(i) + "]", wind.mean_mps[i], -30,
            30);
  }
  r.Check("wind.turbulence_sigma_mps", wind.turbulence_sigma_mps, 0.0, 10.0);
  r.Check("wind.length_scale_m", wind.length_scale_m, 1.0, 2000.0);
  r.Check("imu.rate_hz", imu.rate_hz, 10.0, 1000.0);
  r.Check("imu.latency_s", imu.latency_s, 0.0, 0.1);
  r.Check("imu.accelerometer_noise_density", imu.accelerometer_noise_density, 0,
          1);
  r.Check("imu.gyroscope_noise_density", imu.gyroscope_noise_density, 0, 1);
  r.Check("imu.accelerometer_random_walk", imu.accelerometer_random_walk, 0, 1);
  r.Check("imu.gyroscope_random_walk", imu.gyroscope_random_walk, 0, 1);
  r.Check("imu.accelerometer_turn_on_bias_sigma",
          imu.accelerometer_turn_on_bias_sigma, 0, 2);
  r.Check("imu.gyroscope_turn_on_bias_sigma", imu.gyroscope_turn_on_bias_sigma,
          0, 0.5);
  r.Check("imu.accelerometer_saturation", imu.accelerometer_saturation, 0, 1e4,
          true);
  r.Check("imu.gyroscope_saturation", imu.gyroscope_saturation, 0, 1e4, true);
  r.Check("imu.vibration_accel_amplitude", imu.vibration_accel_amplitude, 0,
          100);
  r.Check("imu.vibration_gyro_amplitude", imu.vibration_gyro_amplitude, 0, 10);
  if (!r.status.ok()) return r.status;
  const double decimation = 1000.0 / imu.rate_hz;
  if (std::fabs(decimation - std::round(decimation)) > 1e-9) {
    return Status::Config(source + ": key 'imu.rate_hz': value " +
                          FormatNumber(imu.rate_hz) +
                          " must divide the 1000 Hz physics rate");
  }
  if (sensors.empty()) {
    return Status::Config(source +
                          ": key 'sensors': at least one "
                          "exteroceptive sensor is needed");
  }
  std::set<std::string> names;
  for (std::size_t i = 0; i < sensors.size(); ++i) {
    const SensorConfig& s = sensors[i];
    const std::string p = "sensors[" + std::to_string(i) + "].";
    if (s.name == "imu" || s.name == "primary" ||
        !names.insert(s.name).second) {
      return Status::Config(
          source + ": key '" + p + "name': '" + s.name +
          "' is taken (names are unique and not imu or primary)");
    }
    r.Check(p + "rate_hz", s.rate_hz, 0.5, 500.0);
    r.Check(p + "latency_s", s.latency_s, 0.0, 0.5);
    r.Check(p + "position_noise_m", s.position_noise_m, 0.0, 10.0, true);
    r.Check(p + "attitude_noise_rad", s.attitude_noise_rad, 0.0, 10.0, true);
    r.Check(p + "velocity_noise_mps", s.velocity_noise_mps, 0.0, 10.0, true);
    r.Check(p + "noise_speed_gain", s.noise_speed_gain, 0.0, 10.0);
  }
  if (sensors.size() > 8) {
    return Status::Config(source + ": key 'sensors': at most 8 sensors");
  }
  r.Check("ekf.gate_probability", ekf.gate_probability, 0.9, 0.99999);
  r.Check("ekf.gate_timeout_s", ekf.gate_timeout_s, 0.1, 60.0);
  r.Check("ekf.initial_position_sigma_m", ekf.initial_position_sigma_m, 0, 10,
          true);
  r.Check("ekf.initial_velocity_sigma_mps", ekf.initial_velocity_sigma_mps, 0,
          10, true);
  r.Check("ekf.initial_attitude_sigma_rad", ekf.initial_attitude_sigma_rad, 0,
          10, true);
  r.Check("ekf.initial_accel_bias_sigma_mps2",
          ekf.initial_accel_bias_sigma_mps2, 0, 10, true);
  r.Check("ekf.initial_gyro_bias_sigma_rps", ekf.initial_gyro_bias_sigma_rps, 0,
          10, true);
  r.Check("ekf.imu_noise_scale", ekf.imu_noise_scale, 0.1, 100.0);
  r.Check("ekf.measurement_noise_scale", ekf.measurement_noise_scale, 0.1,
          100.0);
  if (!r.status.ok()) return r.status;
  if (trajectory.takeoff_s + trajectory.landing_s + 1.0 > duration_s) {
    return Status::Config(source + ": key 'duration_s': value " +
                          FormatNumber(duration_s) +
                          " leaves no time between take-off and landing");
  }
  return Status::Ok();
}

Status ParseScenario(const std::string& text, const std::string& source,
                     const std::string& base_dir, ScenarioConfig* scenario) {
  *scenario = ScenarioConfig();
  scenario->source = source;
  YAML::Node root;
  LOSTPLOT_RETURN_IF_ERROR(yaml::Parse(text, source, &root));
  const Where where{source, ""};
  LOSTPLOT_RETURN_IF_ERROR(yaml::CheckMap(root, where,
                        {"schema_version", "name", "airframe", "duration_s",
                         "output_rate_hz", "flyaway_distance_m", "trajectory",
                         "controller", "wind", "imu", "sensors", "ekf"}));
  LOSTPLOT_RETURN_IF_ERROR(yaml::CheckSchema(root, where));
  LOSTPLOT_RETURN_IF_ERROR(yaml::GetString(root, "name", where, &scenario->name));
  if (scenario->name.empty()) {
    return yaml::Error(where.Child("name"), root, "missing");
  }
  LOSTPLOT_RETURN_IF_ERROR(yaml::GetString(root, "airframe", where, &scenario->airframe));
  LOSTPLOT_RETURN_IF_ERROR(yaml::GetDouble(root, "duration_s", where, &scenario->duration_s));
  LOSTPLOT_RETURN_IF_ERROR(yaml::GetDouble(root, "output_rate_hz", where,
                         &scenario->output_rate_hz));
  LOSTPLOT_RETURN_IF_ERROR(yaml::GetDouble(root, "flyaway_distance_m", where,
                         &scenario->flyaway_distance_m));
  if (root["trajectory"]) {
    LOSTPLOT_RETURN_IF_ERROR(ReadTrajectory(root["trajectory"], where.Child("trajectory"),
                          &scenario->trajectory));
  }
  if (root["controller"]) {
    LOSTPLOT_RETURN_IF_ERROR(ReadController(root["controller"], where.Child("controller"),
                          &scenario->controller));
  }
  if (root["wind"])
    LOSTPLOT_RETURN_IF_ERROR(ReadWind(root["wind"], where.Child("wind"), &scenario->wind));
  if (root["imu"])
    LOSTPLOT_RETURN_IF_ERROR(ReadImu(root["imu"], where.Child("imu"), &scenario->imu));
  if (root["ekf"])
    LOSTPLOT_RETURN_IF_ERROR(ReadEkf(root["ekf"], where.Child("ekf"), &scenario->ekf));
  const YAML::Node sensors = root["sensors"];
  if (sensors) {
    if (!sensors.IsSequence()) {
      return yaml::Error(where.Child("sensors"), sensors, "expected a list");
    }
    for (std::size_t i = 0; i < sensors.size(); ++i) {
      SensorConfig s;
      LOSTPLOT_RETURN_IF_ERROR(ReadSensor(sensors[i], where.Child("sensors").Index(i), &s));
      scenario->sensors.push_back(s);
    }
  }
  scenario->airframe_path = ResolveAirframe(scenario->airframe, base_dir);
  return scenario->Validate();
}

Status LoadScenario(const std::string& path, ScenarioConfig* scenario) {
  std::string text;
  Status status = ReadFile(path, &text);
  if (!status.ok()) return Status::Config(status.message());
  return ParseScenario(text, path, yaml::DirName(path), scenario);
}

Status ParseFaults(const std::string& text, const std::string& source,
                   std::vector<FaultSpec>* faults) {
  YAML::Node root;
  LOSTPLOT_RETURN_IF_ERROR(yaml::Parse(text, source, &root));
  const Where where{source, ""};
  LOSTPLOT_RETURN_IF_ERROR(yaml::CheckMap(root, where, {"schema_version", "faults"}));
  LOSTPLOT_RETURN_IF_ERROR(yaml::CheckSchema(root, where));
  const YAML::Node list = root["faults"];
  if (!list || !list.IsSequence() || list.size() == 0) {
    return yaml::Error(where.Child("faults"), root,
                       "expected a non-empty list of faults");
  }
  for (std::size_t i = 0; i < list.size(); ++i) {
    FaultSpec f;
    LOSTPLOT_RETURN_IF_ERROR(ReadFault(list[i], where.Child("faults").Index(i), &f));
    faults->push_back(f);
  }
  return Status::Ok();
}

Status LoadFaults(const std::string& path, std::vector<FaultSpec>* faults) {
  std::string text;
  Status status = ReadFile(path, &text);
  if (!status.ok()) return Status::Config(status.message());
  return ParseFaults(text, path, faults);
}

std::string ResolveSensorName(const ScenarioConfig& scenario,
                              const std::string& fault_sensor) {
  if (fault_sensor == "primary" && !scenario.sensors.empty()) {
    return scenario.sensors[0].name;
  }
  return fault_sensor;
}

Status CheckFaultsFit(const ScenarioConfig& scenario,
                      const std::vector<FaultSpec>& faults) {
  // A fault list of which no fault starts before the flight ends would make
  // a healthy run marked faulty: refused, naming the first fault.
  bool any_acts = faults.empty();
  for (const FaultSpec& f : faults) any_acts = any_acts || f.start_s < scenario.duration_s;
  if (!any_acts) {
    const FaultSpec& f = faults.front();
    return Status::Config(
        (f.source.empty() ? std::string()
                          : f.source + ": " + (f.line > 0 ? "line " + std::to_string(f.line) + ": "
                                                          : std::string())) +
        "fault '" + f.name + "': start_s " + FormatNumber(f.start_s) +
        " is at or after the end of the flight (duration_s " +
        FormatNumber(scenario.duration_s) + " of " + scenario.source +
        "), as is every other fault given; no fault would act");
  }
  for (const FaultSpec& fault : faults) {
    FaultSpec f = fault;
    f.sensor = ResolveSensorName(scenario, f.sensor);
    const bool imu_only =
        f.type == FaultType::kImuVibration || f.type == FaultType::kImuBiasStep;
    const bool imu_ok =
        imu_only || f.type == FaultType::kNoiseInflation ||
        f.type == FaultType::kHeavyTailedNoise ||
        f.type == FaultType::kSpikes || f.type == FaultType::kBiasStep ||
        f.type == FaultType::kDrift || f.type == FaultType::kScale ||
        f.type == FaultType::kStuck;
    if (f.sensor == "imu") {
      if (!imu_ok) {
        return Status::Config("fault '" + f.name + "': type " +
                              FaultTypeName(f.type) + " cannot act on the imu");
      }
      continue;
    }
    bool found = false;
    for (const SensorConfig& s : scenario.sensors)
      found = found || s.name == f.sensor;
    if (!found) {
      std::string list = "imu";
      for (const SensorConfig& s : scenario.sensors) list += ", " + s.name;
      return Status::Config("fault '" + f.name + "': sensor '" + f.sensor +
                            "' is not in scenario " + scenario.source + " (" +
                            list + ")");
    }
    if (imu_only) {
      return Status::Config("fault '" + f.name + "': type " +
                            FaultTypeName(f.type) + " acts on the imu only");
    }
    if (f.type == FaultType::kTimeOffset) {
      for (const SensorConfig& s : scenario.sensors) {
        if (s.name == f.sensor && f.offset_s < -s.latency_s) {
          return Status::Config("fault '" + f.name + "': offset_s " +
                                FormatNumber(f.offset_s) +
                                " is below minus the sensor's latency " +
                                FormatNumber(s.latency_s));
        }
      }
    }
  }
  return Status::Ok();
}

}  // namespace lostplot::sim
