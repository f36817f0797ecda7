// The detector config: the contract between calibration and detection.
//
// A config says how windows are made (sample rate, window, hop, Welch
// segment length), how window speeds are binned, which cut-off rule and
// threshold rule calibration used, and the learned per-bin table (cut-off
// frequency, optional per-bin threshold, how many healthy windows the bin
// had, whether its values were extrapolated). It also records where it came
// from (input files with SHA-256, window counts, tool version, date).
//
// The YAML form (schema version kDetectorConfigSchemaVersion) is read and
// written by LoadDetectorConfig / FormatDetectorConfig; configs/detector/
// example.yaml documents every key. Loading rejects unknown keys, wrong
// types, out-of-range values and unknown schema versions with a message that
// names the key.
#pragma once

#include <cstdint>
#include <limits>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "lostplot/base/status.h"
#include "lostplot/detector/imu_consistency.h"
#include "lostplot/detector/window_analyzer.h"

namespace lostplot {

// The schema version this library reads and writes.
inline constexpr int kDetectorConfigSchemaVersion = 1;

// How a bin's cut-off frequency f_co was chosen (METHOD.md, "Calibration").
enum class CutoffRule : uint8_t {
  kRelative,  // Lowest f_k whose median tail power <= fraction * median total.
  kAbsolute,  // Lowest f_k whose median tail power <= power_m2_s2.
  kFixed,     // One f_co for every bin.
  // One f_co for every bin: the f_k at which an added disturbance (white
  // velocity noise, velocity jumps) is most detectable under the threshold
  // meant for the next flight (calib/DETECTABLE.md). The default.
  kDetectable,
};

// How the threshold was chosen.
enum class ThresholdRule : uint8_t {
  kPooled,  // One threshold: the (1 - fp_rate) quantile of all healthy scores.
  kPerBin,  // Per-bin quantiles where a bin has enough windows, else pooled.
};

// What the threshold's quantile is taken over.
enum class ThresholdPooling : uint8_t {
  // Windows: the paper's rule. fp_rate of all healthy calibration windows
  // exceed it, so it holds exactly on the calibration data.
  kWindows,
  // Flights: the inputs are taken as samples of a population of flights, and
  // the threshold is the one that a new flight from that population is
  // expected to exceed in fp_rate of its windows (calibrate
  // --threshold-pooling flights; see calibrator.h).
  kFlights,
  // Next flight: the larger of the flights pooling threshold and the
  // largest of the flights' own (1 - fp_rate) quantiles, so that every
  // calibration flight respects it (calib/DETECTABLE.md). The default.
  kNextFlight,
};

// What a bin with too few healthy windows takes (METHOD.md fallback).
enum class FallbackMethod : uint8_t {
  kNearestBelow,  // The nearest populated bin below (else the lowest one).
  kSpeedModel,    // The fitted monotone speed model (calib --speed-model).
};

// Where a bin's values came from.
enum class BinSource : uint8_t {
  kMeasured,      // From the bin's own healthy windows.
  kNearestBelow,  // Copied from the nearest populated bin below.
  kNearestAbove,  // No populated bin below: copied from the lowest one.
  kSpeedModel,    // Evaluated from the fitted speed model.
};

const char* CutoffRuleName(CutoffRule rule);
const char* ThresholdRuleName(ThresholdRule rule);
const char* ThresholdPoolingName(ThresholdPooling pooling);
const char* FallbackMethodName(FallbackMethod method);
const char* BinSourceName(BinSource source);

// The cut-off rule and its parameters.
struct CutoffSpec {
  CutoffRule rule = CutoffRule::kRelative;
  // Relative rule: tail fraction of the median total power. Range (0, 1).
  double fraction = 0.005;
  // Absolute rule: median tail power limit, (m/s)^2. Range (0, 1e6].
  double power_m2_s2 = 1e-5;
  // Fixed rule: the cut-off, Hz. Range [0, fs / 2].
  double fixed_hz = 0.0;
  // Detectable rule: choose with the envelope rule (the previous default,
  // `--cutoff detectable-envelope`) instead of the per-flight minimax
  // regret. Calibration only: not written to the config (its cut-off is).
  bool detectable_envelope = false;
};

// One speed bin b, covering window speeds [speed_min_mps, speed_max_mps).
struct SpeedBin {
  double speed_min_mps = 0.0;
  double speed_max_mps = 0.0;
  // Healthy calibration windows whose speed fell in the bin. >= 0.
  std::int64_t healthy_windows = 0;
  // Cut-off frequency f_co, Hz. Range [0, fs / 2].
  double cutoff_hz = 0.0;
  // Per-bin threshold, (m/s)^2; NaN when the bin uses the global threshold.
  // Finite with the per-bin rule, or in an extrapolated bin beyond the
  // calibrated speeds (its threshold scaled with speed squared).
  double threshold_m2_s2 = 0.0;
  // True when the bin's cut-off or threshold did not come from enough of its
  // own healthy windows (fallback or speed model).
  bool extrapolated = false;
  BinSource cutoff_source = BinSource::kMeasured;
};

// A smooth monotone curve of speed:
//   y(s) = offset + direction sum_j increments[j] sigmoid((s - knots_mps[j]) / width_mps)
// with increments >= 0: non-decreasing for direction +1, non-increasing for
// direction -1. Used for the cut-off (Hz) and for log10 of the threshold.
struct MonotoneCurve {
  double offset = 0.0;
  int direction = 1;  // +1 or -1.
  double width_mps = 0.0;
  std::vector<double> knots_mps;
  std::vector<double> increments;

  // Evaluates the curve at `speed_mps`. Allocates nothing.
  double Evaluate(double speed_mps) const;
};

// The fitted speed model (present only when calibration used --speed-model).
struct SpeedModel {
  bool present = false;
  MonotoneCurve cutoff_hz;
  MonotoneCurve log10_threshold;
  // Bins the fit used (populated bins), and its weighted RMS residuals.
  int fitted_bins = 0;
  double cutoff_rms_hz = 0.0;
  double log10_threshold_rms = 0.0;
};

// Optional k-of-n debouncing: a decision is flagged when at least k of the
// last n scored windows exceeded their threshold. k = n = 1 (the default) is
// off and reproduces the paper.
struct DebounceSpec {
  int k = 1;  // Range [1, n].
  int n = 1;  // Range [1, 1000].
};

// Where one calibration input came from.
struct InputProvenance {
  std::string path;
  std::string sha256;  // 64 lower-case hex digits, or "" when unknown.
  std::int64_t samples = 0;
  std::int64_t windows = 0;
  std::int64_t healthy_windows = 0;
  std::int64_t excluded_faulty_windows = 0;
  // Fraction of this input's healthy windows that a calibration on the other
  // inputs alone flags (the leave-one-input-out check); NaN when not
  // measured (one input, or the others could not be calibrated). [0, 1].
  double held_out_flagged_fraction = std::numeric_limits<double>::quiet_NaN();
};

// The current time in UTC as Provenance::created_utc and the other outputs'
// creation stamps take it: ISO 8601 to the second, 2026-01-31T12:00:00Z.
std::string UtcNowText();

struct Provenance {
  std::string tool_version;
  std::string created_utc;  // ISO 8601, for example 2026-01-31T12:00:00Z.
  std::vector<InputProvenance> inputs;
  std::int64_t windows = 0;
  std::int64_t healthy_windows = 0;
  std::int64_t excluded_faulty_windows = 0;
  // Fraction of the healthy calibration windows the config flags. [0, 1].
  double calibration_flagged_fraction = 0.0;
};

// One channel's healthy tail (detector/IMU_CONSISTENCY.md, "Combining
// channels"): entry k is log10 of the ratio (score over that channel's own
// calibrated threshold) that a fraction 10^(-k step_decades) of the healthy
// calibration windows reach or exceed, k = 0 .. K with 10^(-K step) n >= 1
// (n healthy windows); entry 0 is the smallest healthy ratio. Entries are
// non-decreasing.
struct TailTable {
  double step_decades = 0.125;
  std::vector<double> log10_ratio;

  // log10 of the calibrated healthy exceedance probability of `ratio`
  // (<= 0): the exponent interpolated linearly in log10 ratio between the
  // entries; 0 at or below entry 0; past entry K the last decade of the
  // table's slope continues (a power-law tail; 1 decade per decade when
  // that decade is flat). NaN for a NaN ratio or an empty table.
  double Log10Exceedance(double ratio) const noexcept;
  // The table of the ratios with the given counts (values need not be
  // sorted; non-finite ones and zero counts are left out). Allocates.
  static TailTable FromWeighted(std::vector<std::pair<double, std::uint64_t>> ratios,
                                double step_decades = 0.125);
  // Returns an error naming `name` and the first bad entry.
  Status Validate(const std::string& name) const;
};

// The black box's combined score of one window from the two channels'
// tail tables: with p_v, p_i the calibrated healthy exceedance
// probabilities of the velocity and IMU ratios (NaN ratios left out), the
// joint probability p = 1 - (1 - min p)^k over the k finite channels
// (Sidak: the smaller probability on one scale for k = 1 and 2); returns
// -log10 p (decades, >= 0; NaN when no channel scores). Allocates nothing.
double BlackBoxCombined(const TailTable& velocity_tail, const TailTable& imu_tail,
                        double velocity_ratio, double imu_ratio) noexcept;

// The IMU channel's calibration (calib/imu_channel.h makes it).
//
// In the config it is the optional `imu:` block (configs/detector/
// example.yaml); DetectorConfig::has_imu() says whether the channel is on.
struct ImuChannelSpec {
  ImuResidualOptions residual;
  // IMU-to-estimator latency, s, range [-1, 1]: subtracted from the IMU's
  // stamps before the IMU is averaged over the estimator's intervals
  // (positive: the IMU was stamped this long after it measured, relative to
  // the estimator's clock). 0 takes the stamps as they are.
  double latency_s = 0.0;
  // Per speed bin of bin_width_mps (m/s): the median healthy IMU score,
  // (m/s^2)^2, > 0. Speeds past the table take the last bin.
  double bin_width_mps = 0.1;
  std::vector<double> bin_median_m2_s4;
  // Per bin: true when the median was taken from another bin (too few own
  // healthy windows). Empty, or as long as bin_median_m2_s4.
  std::vector<uint8_t> bin_extrapolated;
  // Healthy calibration windows the IMU channel scored, >= 0
  // (informational).
  std::int64_t healthy_windows = 0;
  // The IMU channel alone flags when score / median > threshold (> 0).
  double threshold = 1.0;
  // The healthy tails of the velocity ratio (velocity score / its bin's
  // threshold) and of the IMU ratio (Ratio below), pooled over the speed
  // bins: each ratio is already relative to its own bin.
  TailTable velocity_tail;
  TailTable imu_tail;
  // The black box flags when BlackBoxCombined > this (decades of joint
  // healthy exceedance probability, > 0).
  double joint_threshold = 1.0;

  // Returns an error naming the first invalid field.
  Status Validate() const;
  // score / median of the speed's bin / threshold; NaN for a NaN score.
  double Ratio(double score_m2_s4, double speed_mps) const;
  // BlackBoxCombined with this spec's tables.
  double Combined(double velocity_ratio, double imu_ratio) const noexcept {
    return BlackBoxCombined(velocity_tail, imu_tail, velocity_ratio, imu_ratio);
  }
};

// score / medians[bin of speed] / threshold with bins of bin_width_mps
// (speeds past the table take the last bin); NaN for a NaN score or no bin.
double ImuBinRatio(const std::vector<double>& bin_median_m2_s4,
                   double bin_width_mps, double threshold, double score_m2_s4,
                   double speed_mps);

struct DetectorConfig {
  int schema_version = kDetectorConfigSchemaVersion;
  // The estimator the config was learned for (free text, may be empty).
  std::string estimator;

  // Signal (METHOD.md, "Signal"): the geometry as analysed, with window_s
  // the window actually used (N / fs) and segment_length the Welch L
  // (SignalOptions::Resolved); the YAML keeps these under `signal:`.
  SignalOptions signal;

  // Speed bins of this width, m/s, range (0, 100].
  double bin_width_mps = 0.1;
  CutoffSpec cutoff;
  ThresholdRule threshold_rule = ThresholdRule::kPooled;
  // Nominal healthy false-positive fraction, range (0, 0.5].
  double fp_rate = 0.015;
  // The global threshold on the score, (m/s)^2, range [0, 1e12].
  double threshold_m2_s2 = 0.0;
  // What the quantile was taken over. With kFlights or kNextFlight: the
  // flights (inputs)
  // whose own quantile entered the flight effect, range [0, 1e9]; the
  // predictive spread of the flight effect, natural-log units, range
  // [0, 100]; and the factor the windows-pooled threshold(s) were scaled
  // by, range (0, 1e12].
  ThresholdPooling threshold_pooling = ThresholdPooling::kWindows;
  std::int64_t pooling_flights = 0;
  double flight_spread_log = 0.0;
  double flight_factor = 1.0;
  // A per-bin threshold is used only where a bin has at least this many
  // healthy windows, range [1, 1e9].
  std::int64_t min_threshold_windows = 200;
  // Bins with fewer healthy windows than this take the fallback, range
  // [1, 1e9].
  std::int64_t min_bin_windows = 20;
  FallbackMethod fallback = FallbackMethod::kNearestBelow;
  // The table: bin b covers [b w, (b + 1) w); window speeds beyond the last
  // bin use the last bin and are reported as extrapolated. At least one bin.
  std::vector<SpeedBin> bins;
  SpeedModel speed_model;
  DebounceSpec debounce;
  // The IMU consistency channel (the `imu:` block); off (no bins) when the
  // config has no such block.
  ImuChannelSpec imu;
  Provenance provenance;

  // True when the config carries the IMU channel's calibration.
  bool has_imu() const { return !imu.bin_median_m2_s4.empty(); }

  // Checks every field and the table (contiguous bins from 0 of width
  // bin_width_mps, cut-offs within [0, fs / 2]); the message names the key.
  Status Validate() const;
  // The window analyzer options this config describes.
  AnalyzerOptions ToAnalyzerOptions() const;
  // Index of the bin for a window speed, clamped to [0, bins.size() - 1].
  int BinIndex(double speed_mps) const;
  // True when `speed_mps` lies beyond the table or in an extrapolated bin.
  bool IsExtrapolated(double speed_mps) const;
  // The threshold of bin `bin`: its own where finite, else the global one,
  // (m/s)^2.
  double BinThreshold(int bin) const;
};

// Relative tolerance of the sample-rate check: 1 %.
inline constexpr double kSampleRateTolerance = 0.01;

// Refuses an input whose sample rate differs from the config's by more than
// kSampleRateTolerance; the message gives both rates.
Status CheckSampleRate(const DetectorConfig& config, double input_rate_hz,
                       const std::string& input_name);

// Parses a config from YAML text; `source_name` (a file name) prefixes every
// message, which also names the offending key and its line.
Status ParseDetectorConfig(std::string_view yaml_text,
                           const std::string& source_name,
                           DetectorConfig* config);

// Reads and parses a config file.
Status LoadDetectorConfig(const std::string& path, DetectorConfig* config);

// Formats `config` as commented YAML that ParseDetectorConfig reads back to
// the same values (numbers in shortest round-trip form).
std::string FormatDetectorConfig(const DetectorConfig& config);

// Validates `config` and writes it to `path` atomically.
Status SaveDetectorConfig(const std::string& path,
                          const DetectorConfig& config);

}  // namespace lostplot
