// The service config (SERVICE.yaml): which estimators `lostplot serve` and
// the ROS node watch, where their detector configs are, how input arrives
// and how health is debounced.
//
// The YAML form has schema version kServiceConfigSchemaVersion;
// configs/service/example.yaml documents every key with unit and range.
// Loading rejects unknown keys, wrong types, out-of-range values and unknown
// schema versions with a message naming the key. Relative paths in the file
// are taken relative to the folder of the file.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "lostplot/base/status.h"
#include "lostplot/detector/detector_config.h"

namespace lostplot::service {

// The schema version this library reads.
inline constexpr int kServiceConfigSchemaVersion = 1;

// Where input lines come from.
enum class InputSource : uint8_t {
  kStdin,  // Lines on standard input.
  kUdp,    // Datagrams on 127.0.0.1:udp_port, one or more lines each.
};

// How input lines are written.
enum class InputFormat : uint8_t {
  kAuto,  // A line starting with '{' is JSON, any other line CSV.
  kCsv,   // name,t,vx,vy,vz   or   !command,arguments...
  kJson,  // {"estimator":"name","t":..,"vx":..,"vy":..,"vz":..} or {"cmd":..}
};

// What happens to a line that arrives while the input queue is full.
enum class OverflowPolicy : uint8_t {
  kDrop,   // The line is dropped and counted (the live, lossy default).
  kBlock,  // The reader waits (only for stdin; lossless replay).
};

struct InputSpec {
  InputSource source = InputSource::kStdin;
  // UDP port on 127.0.0.1, range [0, 65535]; 0 lets the system choose (the
  // start event reports the port).
  int udp_port = 0;
  InputFormat format = InputFormat::kAuto;
  // Lines the queue holds between the reader and the detectors, [1, 1e6].
  int queue_capacity = 4096;
  // Longest accepted line, bytes, [64, 65536]; longer lines are malformed.
  int max_line_bytes = 512;
  OverflowPolicy on_full = OverflowPolicy::kDrop;
  // Largest |vx|, |vy|, |vz| a sample may have, m/s, [1e-3, 1e7]; a sample
  // beyond it gives an "invalid" decision (counted) and restarts the window.
  double max_speed_mps = 1e4;
};

// Hysteresis of the health state (healthy <-> degraded).
struct HysteresisSpec {
  // Consecutive flagged scored decisions that make a healthy estimator
  // degraded, [1, 10000].
  int degrade_after = 3;
  // Consecutive unflagged scored decisions that make a degraded estimator
  // healthy again, [1, 10000].
  int recover_after = 10;
};

// Self-calibration statistics of one estimator.
struct LearnSpec {
  // Whether statistics are allocated (at start) so that the estimator can
  // learn when told it is healthy.
  bool enabled = false;
  // Speed range the statistics cover, m/s, (0, 1000]; it is also the speed
  // up to which the learned table reaches (calibrate's
  // table_max_speed_mps).
  double max_speed_mps = 5.0;
  // Tail-power histogram: log-spaced buckets over [min, max] (m/s)^2 with
  // this many buckets per decade; values outside fall into an under- or an
  // overflow bucket. min in (0, 1), max in (min, 1e12], bins_per_decade in
  // [1, 10000].
  double histogram_min_m2_s2 = 1e-12;
  double histogram_max_m2_s2 = 1e3;
  int bins_per_decade = 100;
  // Flights kept apart for the next-flight threshold, [1, 10000] (each
  // holds its own histograms, about 5 kB at 100 Hz); beyond, the windows
  // count into the last flight.
  int max_flights = 100;
  // The threshold `!commit` learns: calibrate's default, next_flight (over
  // the learned flights; with fewer than two, the windows' quantile, said in
  // the commit line), or flights, or windows (the paper's).
  ThresholdPooling threshold_pooling = ThresholdPooling::kNextFlight;
  // Where commit writes the statistics (mergeable text), or "" for none.
  std::string stats_path;
};

struct EstimatorSpec {
  // Name used to tag input lines, [A-Za-z0-9_.-], 1 to 64 characters.
  std::string name;
  // The detector config (from `lostplot calibrate`).
  std::string config_path;
  // Where commit writes the learned config. When this file exists and is a
  // valid config at start, it is used instead of config_path. "" = none.
  std::string learned_config_path;
  // Wall-clock time without a sample after which the estimator is stale, s,
  // (0, 3600].
  double stale_timeout_s = 1.0;
  HysteresisSpec hysteresis;
  LearnSpec learn;
};

struct ServiceConfig {
  int schema_version = kServiceConfigSchemaVersion;
  InputSpec input;
  // Output a JSON line for every decision (true) or only for state changes,
  // errors and status (false).
  bool emit_decisions = true;
  // Seconds between unrequested status lines, [0, 86400]; 0 = only on
  // request.
  double status_interval_s = 0.0;
  // Error lines at most per second, [1, 1e6]; the rest are counted and
  // reported in the next status.
  int max_errors_per_s = 100;
  std::vector<EstimatorSpec> estimators;

  // Checks every field; the message names the key.
  Status Validate() const;
  // Index of the estimator called `name`, or -1.
  int EstimatorIndex(std::string_view name) const;
};

// Parses YAML text; relative paths are resolved against `base_dir` ("" for
// the working folder). `source_name` prefixes every message.
Status ParseServiceConfig(std::string_view yaml_text,
                          const std::string& source_name,
                          const std::string& base_dir, ServiceConfig* config);

// Reads and parses a service config file.
Status LoadServiceConfig(const std::string& path, ServiceConfig* config);

const char* InputSourceName(InputSource source);
const char* InputFormatName(InputFormat format);

}  // namespace lostplot::service
