// The service: several named estimators watched at once, each with its own
// online Detector, health hysteresis, staleness watch and (optionally)
// self-calibration statistics. `lostplot serve` and the ROS node both drive
// this class; neither holds logic of its own.
//
// Input is either text lines (HandleLine: samples and control commands, see
// input_line.h) or samples and commands by call (PushSample, SetHealthy,
// Commit, Reload). Everything that happens is told to a ServiceListener.
//
// Health: each estimator starts healthy; degrade_after consecutive flagged
// scored decisions make it degraded, recover_after consecutive unflagged
// scored decisions make it healthy again (warm-up and dropout decisions
// neither count nor reset the runs). No sample for stale_timeout_s of wall
// time makes it stale (also when it never sent one); its next sample puts
// it back in the health it had.
//
// Self-calibration: while an estimator is told it is healthy (SetHealthy,
// the `healthy` command, or ServiceOptions::learn_all), every scored window
// is added to its CalibrationStats (memory fixed at creation). Commit makes
// a config by the calibrator's rules from the statistics, writes it (and the
// statistics) atomically, and switches the estimator to it. A switch (commit
// or reload) loses no sample: the new detector is fed the last samples of
// the current window (kept in a ring of N + H samples) so that its windows
// continue at the same hop phase; its decisions from the next sample on
// are what a detector with the new config would have given all along. The
// debounce history (if any) restarts at a switch.
//
// Real-time contract: Create allocates everything the sample path uses.
// A sample (HandleLine or PushSample) allocates nothing unless it causes an
// error message; commands may allocate (a switch creates a new detector).
// Not thread-safe: call from one thread.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "lostplot/calib/calibration_stats.h"
#include "lostplot/detector/detector.h"
#include "lostplot/detector/detector_config.h"
#include "lostplot/base/status.h"
#include "lostplot/service/input_line.h"
#include "lostplot/service/service_config.h"

namespace lostplot {
struct BlackBoxDecision;
}  // namespace lostplot

namespace lostplot::service {

// kWrongRate: the estimator's median sample rate does not match its config's
// (by more than kSampleRateTolerance, as file mode refuses), so its windows
// are not what was calibrated and its decisions do not count for health.
enum class Health : uint8_t { kHealthy = 0, kDegraded, kStale, kWrongRate };

// "healthy", "degraded", "stale", "wrong_rate".
const char* HealthName(Health health);

// The hysteresis state machine of one estimator (see the file comment).
class HealthTracker {
 public:
  explicit HealthTracker(const HysteresisSpec& spec) : spec_(spec) {}
  // Takes one decision; returns true when the health changed.
  bool OnDecision(bool scored, bool flagged) noexcept;
  // Marks the estimator stale or not; returns true when the health changed.
  bool SetStale(bool stale) noexcept;
  // Marks the estimator's rate wrong or not; returns true when the health
  // changed. While it is wrong, decisions do not count.
  bool SetWrongRate(bool wrong) noexcept;
  bool wrong_rate() const { return wrong_rate_; }
  Health health() const {
    return stale_ ? Health::kStale : wrong_rate_ ? Health::kWrongRate : base_;
  }
  // The health before the last change.
  Health previous() const { return previous_; }

 private:
  HysteresisSpec spec_;
  Health base_ = Health::kHealthy;
  Health previous_ = Health::kHealthy;
  bool stale_ = false;
  bool wrong_rate_ = false;
  int flagged_run_ = 0;
  int clear_run_ = 0;
};

// Kinds of reported problems.
enum class ErrorKind : uint8_t {
  kMalformed,         // A line that does not parse.
  kUnknownEstimator,  // A sample or command for a name not in the config.
  kOutOfOrder,        // A sample not after the estimator's previous one.
  kCommand,           // A command that cannot be carried out.
  kReload,            // A config that does not load or validate.
  kCommit,            // Learned statistics that do not make a config.
  kInput,             // The input source failed.
  kRate,              // The sample rate does not match the config's.
  kInvalid,           // A velocity NaN, infinite or beyond
                      // input.max_speed_mps in a component.
  kImu,               // The IMU channel's input: an IMU gap, a missing
                      // attitude, IMU lines without the config's imu block.
};
const char* ErrorKindName(ErrorKind kind);

struct ServiceError {
  ErrorKind kind = ErrorKind::kMalformed;
  int estimator = -1;            // Index, or -1.
  std::int64_t line_number = 0;  // Input line, or 0.
  std::string message;
};

// One estimator's state for the status summary.
struct EstimatorStatus {
  std::string name;
  Health health = Health::kHealthy;
  std::string config_path;
  std::int64_t samples = 0;
  std::int64_t rejected = 0;   // Samples dropped: out of order (or a
                               // non-finite time, by PushSample).
  std::int64_t invalid = 0;    // Decisions "invalid" (a velocity NaN,
                               // infinite or beyond input.max_speed_mps
                               // in a component).
  std::int64_t wrong_rate = 0; // Decisions "wrong_rate" (not scored: the
                               // median rate did not match the config's).
  double rate_hz = 0.0;        // Median rate of the last samples (0 while
                               // unknown).
  std::int64_t decisions = 0;
  std::int64_t scored = 0;
  std::int64_t flagged = 0;
  double last_t_s = 0.0;       // NaN before the first sample.
  double silent_s = 0.0;       // Wall time since the last sample.
  bool learning = false;
  std::int64_t learned_windows = 0;
  int learned_flights = 0;     // Flights begun in the statistics.
  double learned_s = 0.0;      // Learned flight time, s.
  std::int64_t switches = 0;   // Config switches (commit or reload).
  Decision last_decision;
};

struct ServiceStatus {
  double uptime_s = 0.0;
  std::int64_t lines = 0;           // Lines handled.
  std::int64_t received = 0;        // Lines the input produced (queue).
  std::int64_t dropped = 0;         // Lines dropped by a full queue.
  std::int64_t malformed = 0;       // Malformed or unknown-estimator lines.
  std::int64_t suppressed_errors = 0;  // Errors not reported (rate limit).
  std::vector<EstimatorStatus> estimators;
};

// What the ROS nodes publish for one estimator (one rule for both nodes):
// the diagnostic_msgs/DiagnosticStatus level and message.
struct DiagnosticState {
  // 0 OK (healthy), 1 WARN (healthy, but the decision was flagged or
  // invalid), 2 ERROR (degraded, or wrong_rate), 3 STALE.
  std::uint8_t level = 0;
  // "healthy", "flagged window", "invalid sample (velocity not finite or
  // beyond input.max_speed_mps)", "degraded", "stale", or "wrong_rate:
  // sample rate 10 Hz, config's 100 Hz"; NUL-terminated.
  char message[112] = {};
};

// Receives what the service does. Calls come on the service's thread.
class ServiceListener {
 public:
  virtual ~ServiceListener() = default;
  // A decision of estimator `estimator` and its health after it.
  virtual void OnDecision(int estimator, const Decision& decision,
                          Health health) = 0;
  // With the estimator's IMU channel on, called just before each
  // OnDecision: the black box's decision of the same window (both
  // channels' scores and ratios, the combined score, the joint flag that
  // OnDecision's decision carries, and in `joint.velocity` the velocity
  // channel's own decision and flag). Ignored unless overridden.
  virtual void OnBlackBoxDecision(int /*estimator*/, const BlackBoxDecision& /*joint*/) {}
  // A health change; t_s is the estimator's last sample time (NaN if none).
  virtual void OnHealthChange(int estimator, double t_s, Health from,
                              Health to) = 0;
  virtual void OnError(const ServiceError& error) = 0;
  // The estimator now uses the config at `path` (reason "start", "commit"
  // or "reload"), from the sample after t_s on.
  virtual void OnConfig(int estimator, const std::string& path,
                        const std::string& reason, double t_s) = 0;
  // Learning was switched on or off.
  virtual void OnLearning(int estimator, bool learning,
                          std::int64_t windows) = 0;
  // A commit wrote `config_path` (and `stats_path` unless empty).
  virtual void OnCommit(int estimator, const std::string& config_path,
                        const std::string& stats_path,
                        const calib::StatsConfigSummary& summary,
                        const DetectorConfig& config) = 0;
  virtual void OnStatus(const ServiceStatus& status) = 0;
};

struct ServiceOptions {
  // Learn on every estimator from the start (`--learn`), and commit when
  // Finish is called.
  bool learn_all = false;
  // Tool version and a clock for provenance ("" = now, UTC).
  std::string tool_version;
  std::string created_utc;
  // Estimators (by name) whose IMU channel stays off even when their config
  // has the imu block: the ROS nodes' estimators without an IMU topic, so
  // that they get the velocity channel's decisions.
  std::vector<std::string> imu_off;
};

// Counters of the input source, read for the status (may be null).
class InputCounters {
 public:
  virtual ~InputCounters() = default;
  virtual std::int64_t received() const = 0;
  virtual std::int64_t dropped() const = 0;
};

class Service {
 public:
  // Loads every estimator's config (the learned one when present and
  // valid), creates detectors and statistics. `listener` is not owned and
  // must outlive the service. `now_s` is the monotonic wall time, s.
  static Status Create(const ServiceConfig& config,
                       const ServiceOptions& options,
                       ServiceListener* listener, double now_s,
                       std::unique_ptr<Service>* service);
  ~Service();
  Service(const Service&) = delete;
  Service& operator=(const Service&) = delete;

  // Announces the config of every estimator (OnConfig "start"); call once
  // after Create, when the listener is ready.
  void Start();

  // Handles one input line (without newline); `line_number` is used in
  // messages.
  void HandleLine(std::string_view line, std::int64_t line_number,
                  double now_s);
  // Reports an input line longer than the configured maximum.
  void HandleOverlongLine(std::int64_t line_number);
  // Takes one sample of estimator `estimator` (0-based). Returns false when
  // it was rejected (out of order, or a non-finite time), after reporting
  // it. A velocity NaN, infinite or beyond input.max_speed_mps is taken: an
  // "invalid" decision (reported, counted). While the median rate does not
  // match the config's, decisions are "wrong_rate" (not scored).
  // Takes one IMU sample of `estimator` (stamp t_s on the estimator's clock
  // before the config's imu.latency_s is subtracted; specific force m/s^2
  // and angular rate rad/s, body frame) or one attitude (world from body,
  // w, x, y, z), for the IMU channel when its config has the imu block.
  // Errors are reported to the listener (at `line_number`, 0 for a call);
  // returns false when the sample was dropped. Allocates nothing unless it
  // reports an error.
  bool PushImu(int estimator, double t_s, const double f_body_mps2[3],
               const double w_body_rps[3], std::int64_t line_number = 0);
  bool PushAttitude(int estimator, double t_s, const double world_q_body[4],
                    std::int64_t line_number = 0);
  bool PushSample(int estimator, double t_s, const double v_body_mps[3],
                  double now_s);

  // Commands; `estimator` -1 means every estimator. Failures are reported
  // to the listener as well as returned.
  Status SetHealthy(int estimator, bool healthy);
  Status Commit(int estimator);
  Status Reload(int estimator, const std::string& path);
  Status ResetStats(int estimator);
  // Starts a new learned flight for estimators that are learning (see
  // StartFlight); a no-op for one that is not (its next `!healthy,on`
  // starts one).
  Status NewFlight(int estimator);

  // Checks staleness and writes the periodic status.
  void Tick(double now_s);
  // Writes a status summary now.
  void ReportStatus(double now_s);
  // Ends the run: with learn_all, commits every estimator.
  Status Finish(double now_s);

  ServiceStatus GetStatus(double now_s) const;
  void set_input_counters(const InputCounters* counters) { counters_ = counters; }
  const ServiceConfig& config() const { return config_; }
  int estimators() const { return static_cast<int>(monitors_.size()); }
  const DetectorConfig& detector_config(int estimator) const;
  bool learning(int estimator) const;
  // Whether the estimator's IMU channel is on (its config has the imu block
  // and ServiceOptions::imu_off does not name it).
  bool imu_on(int estimator) const;
  Health health(int estimator) const;
  // The diagnostic of estimator `estimator` as it is now; `decision` is the
  // decision just made (nullptr at a health change). Allocates nothing.
  DiagnosticState Diagnose(int estimator, const Decision* decision) const noexcept;

 private:
  struct Monitor;
  Service(const ServiceConfig& config, const ServiceOptions& options,
          ServiceListener* listener, double now_s);
  void Report(ErrorKind kind, int estimator, std::int64_t line_number,
              std::string message);
  void HandleCommand(const InputLine& line, std::int64_t line_number, double now_s);
  // The IMU channel's part of a velocity sample: its attitude and IMU mean
  // (errors reported), then the tracker.
  void PushImuChannel(int estimator, double t_s, const double v[3], bool restart);
  // Says once that the estimator's config has no imu block; returns false.
  bool ImuOff(int estimator, std::int64_t line_number);
  Status Switch(int estimator, DetectorConfig config, const std::string& path,
                const std::string& reason);
  Status CommitOne(int estimator);
  Status CreateStats(Monitor* m);
  // A flight for the next-flight rule: learning switched on (`!healthy,on`,
  // `--learn` at start) or `!flight` starts one, so that N flights learned
  // give `calibrate`'s config on N inputs. An empty current flight is kept
  // rather than a new one begun; at learn.max_flights the windows go on
  // into the last flight (reported once), which keeps memory bounded.
  void StartFlight(int estimator);

  ServiceConfig config_;
  ServiceOptions options_;
  ServiceListener* listener_;
  const InputCounters* counters_ = nullptr;
  std::vector<std::unique_ptr<Monitor>> monitors_;
  double start_s_ = 0.0;
  double last_status_s_ = 0.0;
  std::int64_t lines_ = 0;
  std::int64_t malformed_ = 0;
  std::int64_t suppressed_ = 0;
  double error_second_ = -1.0;
  // The input line being handled (0 outside HandleLine), for messages of
  // the commands and samples it causes.
  std::int64_t current_line_ = 0;
  int errors_this_second_ = 0;
};

}  // namespace lostplot::service
