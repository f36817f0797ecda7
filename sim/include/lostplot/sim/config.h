// Scenario and fault configuration of a simulated flight, read from YAML.
//
// Every field has a default, a unit and a valid range, said beside it; the
// bundled files in configs/sim/ and configs/faults/ comment every key the same
// way. Files carry `schema_version: 1`. Unknown keys are errors that name the
// key and the file, as are values out of range.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "lostplot/base/status.h"

namespace lostplot::sim {

// The IMU, in Kalibr's noise convention (continuous-time densities). The
// defaults are EuRoC's ADIS16448 values.
struct ImuConfig {
  // Output rate, Hz. Valid: the physics rate (1000 Hz) divided by an integer
  // in [1, 100].
  double rate_hz = 200.0;
  // Delay from sampling to the EKF, s. Valid [0, 0.1]; rounded to whole IMU
  // periods.
  double latency_s = 0.0;
  // White noise densities: m/s^2/sqrt(Hz) and rad/s/sqrt(Hz). Valid [0, 1].
  double accelerometer_noise_density = 2.0e-3;
  double gyroscope_noise_density = 1.6968e-4;
  // Bias random walks: m/s^3/sqrt(Hz) and rad/s^2/sqrt(Hz). Valid [0, 1].
  double accelerometer_random_walk = 3.0e-3;
  double gyroscope_random_walk = 1.9393e-5;
  // Standard deviation per axis of the bias at switch-on: m/s^2 and rad/s.
  // Valid [0, 2] and [0, 0.5].
  double accelerometer_turn_on_bias_sigma = 0.05;
  double gyroscope_turn_on_bias_sigma = 0.005;
  // Saturation: m/s^2 (16 g) and rad/s (2000 deg/s). Valid (0, 1e4].
  double accelerometer_saturation = 16.0 * 9.80665;
  double gyroscope_saturation = 2000.0 * 3.14159265358979323846 / 180.0;
  // Motor vibration at the blade-pass frequency, amplitude per axis in hover:
  // m/s^2 and rad/s; each rotor's share scales with its speed squared. It is
  // sampled at the physics rate and decimated to rate_hz without an
  // anti-alias filter, so it aliases. Valid [0, 100] and [0, 10].
  double vibration_accel_amplitude = 0.0;
  double vibration_gyro_amplitude = 0.0;
};

// The IMU noise figures an estimator assumes: the ImuConfig's densities and
// random walks times the estimator's imu_noise_scale.
struct ImuNoise {
  double accel_density, gyro_density;  // m/s^2/sqrt(Hz), rad/s/sqrt(Hz)
  double accel_walk, gyro_walk;        // m/s^3/sqrt(Hz), rad/s^2/sqrt(Hz)
  static ImuNoise Scaled(const ImuConfig& imu, double scale) {
    return {scale * imu.accelerometer_noise_density, scale * imu.gyroscope_noise_density,
            scale * imu.accelerometer_random_walk, scale * imu.gyroscope_random_walk};
  }
};

// What an exteroceptive sensor measures.
enum class SensorKind {
  kPose,          // World position and attitude (visual odometry, LiDAR).
  kBodyVelocity,  // Body-frame velocity (radar Doppler).
  kPosition,      // World position (GNSS).
};

// An exteroceptive sensor. Measurements are taken every 1 / rate_hz and reach
// the EKF latency_s later, stamped with the time they were taken.
struct SensorConfig {
  // Unique name that faults refer to (for example vo, lidar, radar, gnss).
  std::string name;
  SensorKind kind = SensorKind::kPose;
  // Measurement rate, Hz. Valid [0.5, 500].
  double rate_hz = 25.0;
  // Latency, s. Valid [0, 0.5].
  double latency_s = 0.0;
  // White noise per axis (1 sigma): position m, attitude rad, velocity m/s.
  // Valid (0, 10] where the kind uses them.
  double position_noise_m = 0.02;
  double attitude_noise_rad = 0.01;
  double velocity_noise_mps = 0.05;
  // Growth of the noise with the vehicle's speed |v|, 1/(m/s): sigma(v) =
  // sigma (1 + gain |v|), for motion blur, rolling shutter and scan
  // distortion. The EKF uses the same model with its own speed estimate.
  // Valid [0, 10].
  double noise_speed_gain = 0.0;
};

// The error-state EKF's tuning.
struct EkfConfig {
  // Reject updates whose NIS exceeds the chi-square quantile gate_probability.
  bool chi2_gating = false;
  // Valid [0.9, 0.99999].
  double gate_probability = 0.999;
  // After this long of rejected updates from one sensor, the next update is
  // taken ungated (so a gated filter recovers), s. Valid [0.1, 60].
  double gate_timeout_s = 1.0;
  // Initial standard deviations. Valid (0, 10].
  double initial_position_sigma_m = 0.05;
  double initial_velocity_sigma_mps = 0.05;
  double initial_attitude_sigma_rad = 0.02;
  double initial_accel_bias_sigma_mps2 = 0.1;
  double initial_gyro_bias_sigma_rps = 0.01;
  // Factors on the IMU noise the filter assumes relative to the true IMU
  // (1 = the true values). Valid [0.1, 100].
  double imu_noise_scale = 1.0;
  // Factor on the measurement noise the filter assumes. Valid [0.1, 100].
  double measurement_noise_scale = 1.0;
};

enum class TrajectoryType { kHover, kCircle, kFigure8, kLawnmower, kWaypoints };

// The reference the controller tracks: take-off to altitude_m, the pattern
// (speed ramped up over ramp_s and down again), then landing.
struct TrajectoryConfig {
  TrajectoryType type = TrajectoryType::kHover;
  // Flight altitude above the ground, m. Valid [0.5, 100].
  double altitude_m = 2.0;
  // Nominal speed along the pattern, m/s. Valid [0, 20].
  double speed_mps = 1.0;
  // Pattern size: circle radius, figure-8 half-length (x), lawnmower line
  // length, waypoint box half-width; m. Valid [0.1, 500].
  double size_m = 4.0;
  // Lawnmower line spacing and count; figure-8 half-width (y) is size_m /2.
  // Valid spacing [0.1, 100] m, lines [1, 100].
  double spacing_m = 1.0;
  int lines = 4;
  // Random waypoints: how many (seeded). Valid [2, 1000].
  int waypoints = 8;
  // Phase lengths, s. Valid take-off and landing [1, 60], ramp [0, 60].
  double takeoff_s = 3.0;
  double ramp_s = 3.0;
  double landing_s = 3.0;
};

// Wind in the world frame: constant plus Dryden turbulence (MIL-F-8785C).
struct WindConfig {
  // Mean wind, m/s, world frame (x east, y north, z up). Each |c| <= 30.
  Eigen::Vector3d mean_mps = Eigen::Vector3d::Zero();
  // Turbulence intensity (sigma of each component), m/s. Valid [0, 10].
  double turbulence_sigma_mps = 0.0;
  // Turbulence length scale, m. Valid [1, 2000].
  double length_scale_m = 50.0;
};

// The position controller (geometric, Lee, Leok and McClamroch 2010) with a
// position integral. Gains are per unit mass / inertia.
struct ControllerConfig {
  // Fly on the true state instead of the EKF's estimate.
  bool fly_on_truth = false;
  // Position, velocity and integral gains: 1/s^2, 1/s, 1/s^3. Valid [0, 100].
  double position_gain = 6.0;
  double velocity_gain = 4.5;
  double integral_gain = 1.0;
  // Attitude and rate gains: 1/s^2, 1/s. Valid (0, 10000].
  double attitude_gain = 120.0;
  double rate_gain = 18.0;
  // Largest tilt the controller commands, rad. Valid (0, 1.4].
  double max_tilt_rad = 0.6;
};

// A whole scenario: airframe, flight, wind, sensors, estimator and output.
struct ScenarioConfig {
  // Where it was read from (for messages), and its name.
  std::string source;
  std::string name;
  // MJCF airframe: a name under models/ (x500, crazyflie) or a path to an
  // MJCF file (relative paths are against the scenario file's folder).
  std::string airframe = "x500";
  // The MJCF file `airframe` resolved to (set by the loaders).
  std::string airframe_path;
  // Flight length including take-off and landing, s. Valid [5, 7200].
  double duration_s = 60.0;
  // EKF output rate, Hz: 30, 100, 200 like the paper's estimators. Valid
  // [1, 1000].
  double output_rate_hz = 100.0;
  // A run ends as a flyaway when the true position is further than this from
  // the reference, m. Valid [1, 1000].
  double flyaway_distance_m = 15.0;
  TrajectoryConfig trajectory;
  ControllerConfig controller;
  WindConfig wind;
  ImuConfig imu;
  std::vector<SensorConfig> sensors;
  EkfConfig ekf;

  // Returns an error naming the file and the first invalid field.
  Status Validate() const;
};

// Fault types (issue 4, item 5). Each changes one sensor's measurements.
enum class FaultType {
  kNoiseInflation,    // Gaussian noise times `factor`.
  kHeavyTailedNoise,  // Added Student-t noise (`scale`, `dof`).
  kUniformGarbage,    // With `probability`, truth + U(-half_range, half_range).
  kSpikes,            // With `probability`, an outlier of `magnitude`.
  kBiasStep,          // A constant `offset` (3-vector).
  kDrift,             // An offset growing at `rate` (3-vector per s).
  kScale,             // Position displacement (or velocity) times `factor`.
  kStuck,             // The last value before the fault, repeated.
  kDropout,           // No measurements.
  kDelay,             // `extra_latency_s` more latency than the EKF assumes.
  kTimeOffset,        // Content `offset_s` older (or newer) than stamped.
  kIntermittent,      // Lost in bursts: `loss_fraction`, mean `burst_s`.
  kImuVibration,      // Blade-pass vibration of `accel_amplitude`,
                      // `gyro_amplitude`, aliased by decimation.
  kImuBiasStep,       // IMU bias step `accel_offset`, `gyro_offset`.
  kDegeneracy,        // Along `axis` the sensor has no information: it
                      // returns the estimator's own prediction (`frozen`),
                      // or that plus a random walk of `sigma` per sqrt(s)
                      // (`wrong`), and still claims its usual accuracy.
  kMovingReference,   // The sensor tracks a frame moving at `velocity`.
};

// Returns the YAML spelling of `type` (noise_inflation, ...).
const char* FaultTypeName(FaultType type);

// One injected fault.
struct FaultSpec {
  // Name written in the stream's `fault` column while the fault is active
  // (default: the type name).
  std::string name;
  FaultType type = FaultType::kNoiseInflation;
  // The sensor it acts on: a scenario sensor name, `primary` (the scenario's
  // first exteroceptive sensor, so that one fault file fits every scenario),
  // or `imu`.
  std::string sensor;
  // Onset and length, s from the start of the run. Valid start [0, 1e5],
  // duration (0, 1e5].
  double start_s = 0.0;
  double duration_s = 1.0;
  // Parameters; which ones apply depends on the type (see FaultType).
  double factor = 1.0;           // noise_inflation [1, 1000], scale [0.1, 10]
  double scale = 0.0;            // heavy_tailed_noise, meas units (0, 100]
  double dof = 2.0;              // heavy_tailed_noise [0.5, 100]
  double probability = 0.0;      // uniform_garbage, spikes [0, 1]
  double magnitude = 0.0;        // spikes, meas units (0, 1000]
  double half_range = 0.0;       // uniform_garbage, meas units (0, 1000]
  double extra_latency_s = 0.0;  // delay [0, 2]
  double offset_s = 0.0;         // time_offset [-0.5, 2]; >= -sensor latency
  double loss_fraction = 0.5;    // intermittent [0, 1]
  double burst_s = 0.3;          // intermittent (0, 60]
  double sigma = 0.0;  // degeneracy wrong, meas units/sqrt(s) [0, 100]
  bool frozen = true;  // degeneracy: mode frozen (true) or wrong
  Eigen::Vector3d vector = Eigen::Vector3d::Zero();  // offset, rate, axis,
                                                     // velocity, accel_offset
  Eigen::Vector3d gyro = Eigen::Vector3d::Zero();    // gyro_offset (rad/s)
  double accel_amplitude = 0.0;  // imu_vibration m/s^2 [0, 100]
  double gyro_amplitude = 0.0;   // imu_vibration rad/s [0, 10]

  // The fault file and the line of the fault's entry, for messages ("" and
  // 0 when the fault was not read from a file).
  std::string source;
  int line = 0;

  double end_s() const { return start_s + duration_s; }
  bool Active(double t_s) const { return t_s >= start_s && t_s < end_s(); }
};

// Parses a scenario file. Relative airframe paths are resolved against the
// file's folder; names (no '/') refer to models/ of the source tree, found
// through `models_dir`.
Status LoadScenario(const std::string& path, ScenarioConfig* scenario);

// Parses scenario YAML text; `source` names it in messages and `base_dir`
// resolves relative airframe paths.
Status ParseScenario(const std::string& text, const std::string& source,
                     const std::string& base_dir, ScenarioConfig* scenario);

// Parses a fault file (`faults:`, a list of faults) and appends its faults.
Status LoadFaults(const std::string& path, std::vector<FaultSpec>* faults);
Status ParseFaults(const std::string& text, const std::string& source,
                   std::vector<FaultSpec>* faults);

// Checks that every fault names a sensor of `scenario` (or imu) that its type
// can act on, and that at least one of them starts before the flight ends
// (scenario.duration_s): a run of faults that never act would be healthy
// but marked faulty.
Status CheckFaultsFit(const ScenarioConfig& scenario,
                      const std::vector<FaultSpec>& faults);

// The scenario sensor name a fault's `sensor` refers to (`primary` is the
// first sensor's name; other names are returned as they are).
std::string ResolveSensorName(const ScenarioConfig& scenario,
                              const std::string& fault_sensor);

// The folder holding the bundled MJCF models: $LOSTPLOT_MODELS_DIR if set,
// else the source tree's models/ (compiled in).
std::string ModelsDir();

}  // namespace lostplot::sim
