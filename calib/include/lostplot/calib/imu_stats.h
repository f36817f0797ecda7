// The IMU channel's part of the mergeable calibration statistics (issue
// 16): what CalibrateImuSpec needs from healthy windows, in memory fixed at
// creation, merged by adding counts (calibration_stats.h holds the velocity
// part and carries this block in its own section of the text).
//
// Per speed bin b (the velocity statistics' bins) a log-spaced histogram of
// the IMU window score s (ImuWindowScore, (m/s^2)^2) of the healthy windows
// the IMU channel scored: bins_per_decade buckets per decade over
// [histogram_min_m2_s4, histogram_max_m2_s4) plus an under- and an overflow
// bucket. From these and the velocity statistics' cells, ImuSpecFromStats
// makes the config's `imu:` block:
// - per bin the median healthy score m_b (numpy's median), read as the
//   geometric middle of its bucket: within a factor sqrt(rho), rho =
//   10^(1 / bins_per_decade), of the exact median; bins with fewer than
//   min_bin_windows windows take the nearest populated bin below, as
//   CalibrateImuChannel does;
// - the IMU threshold tau, the order statistic of s / m_b that fp_rate of
//   the windows exceed (ExceedanceThreshold's), each s read at its bucket's
//   middle: within a factor rho of the exact one (each ratio is within
//   sqrt(rho) sqrt(rho) of its exact value, and an order statistic of values
//   each within a factor c of the exact ones is within c of the exact order
//   statistic);
// - the joint threshold J. The exact one (CalibrateImuSpec) is the order
//   statistic of max(velocity ratio, IMU ratio) per window, which needs the
//   two scores of each window together; the statistics keep them apart
//   (a joint histogram would be psd_bins times larger). So J is the union
//   threshold: the value that round(fp_rate n) of the 2n ratios (every
//   window's velocity ratio T(f_k of its bin) / its bin's threshold, every
//   scored window's IMU ratio s / m_b / tau) exceed. Then at most fp_rate of
//   the healthy windows have either ratio above J (the joint false-positive
//   rate is at most the promise; it is below it by the windows over J on
//   both channels), and J is at least the exact joint threshold up to the
//   factor rho of the bucket error. Measured in tests/calib/imu_stats_test.cc
//   on simulated flights.
//
// Real-time contract: Create allocates everything; AddWindow allocates
// nothing, takes no lock, throws nothing. Not thread-safe.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "lostplot/base/status.h"
#include "lostplot/calib/calibrator.h"
#include "lostplot/detector/detector_config.h"
#include "lostplot/detector/imu_consistency.h"

namespace lostplot::calib {

class CalibrationStats;

// The shape of an IMU block; two blocks merge only when equal.
struct ImuStatsGeometry {
  // Speed bins, as the velocity statistics': width (m/s, (0, 100]) and
  // count ([1, 100000]); faster windows are counted as out of range.
  double bin_width_mps = 0.1;
  int speed_bins = 50;
  // The score histogram, (m/s^2)^2: 0 < min < max <= 1e12, buckets per
  // decade in [1, 10000].
  double histogram_min_m2_s4 = 1e-12;
  double histogram_max_m2_s4 = 1e6;
  int bins_per_decade = 100;
  // What the scores were made with (carried into the spec).
  ImuResidualOptions residual;
  double latency_s = 0.0;

  // Checks every field.
  Status Validate() const;
  // Buckets per bin, under- and overflow included.
  int Buckets() const;
  bool operator==(const ImuStatsGeometry& other) const;
};

class ImuStats {
 public:
  // Validates `geometry` and allocates every count.
  static Status Create(const ImuStatsGeometry& geometry,
                       std::unique_ptr<ImuStats>* stats);

  // Adds one healthy window's IMU score at its mean speed; a NaN score (the
  // channel could not score the window) is counted as unscored. Allocates
  // nothing.
  void AddWindow(double speed_mps, double score_m2_s4) noexcept;
  // Counts one input whose IMU columns were scored (the config gets an
  // `imu:` block only when every input of the statistics was).
  void AddInput() noexcept { ++inputs_; }

  // Adds `other`'s counts; fails (and changes nothing) when the geometries
  // differ.
  Status Merge(const ImuStats& other);
  // Forgets every window. Allocates nothing.
  void Clear() noexcept;

  // Appends the block's lines (keys beginning with "imu_") to `out`;
  // nothing while no input was counted (AddInput).
  void Format(std::string* out) const;
  // Parses the block's lines, each with its line number, as Format writes
  // them; errors name `source_name` and the line.
  static Status Parse(const std::vector<std::pair<int, std::string>>& lines,
                      const std::string& source_name,
                      std::unique_ptr<ImuStats>* stats);

  const ImuStatsGeometry& geometry() const { return geometry_; }
  // Scored windows in all and per speed bin, unscored and out-of-range
  // ones, and the inputs counted.
  std::int64_t windows() const { return windows_; }
  std::int64_t bin_windows(int bin) const { return bin_windows_[bin]; }
  std::int64_t unscored_windows() const { return unscored_windows_; }
  std::int64_t out_of_range_windows() const { return out_of_range_windows_; }
  std::int64_t inputs() const { return inputs_; }
  // The counts of bin `bin` (Buckets() of them).
  const std::uint32_t* Counts(int bin) const {
    return counts_.data() + static_cast<std::size_t>(bin) * grid_.buckets();
  }
  // The bucket of a score and the geometric middle of a bucket (the range
  // ends for the under- and overflow buckets).
  int BucketOf(double score_m2_s4) const noexcept;
  double BucketValue(int bucket) const;

 private:
  explicit ImuStats(const ImuStatsGeometry& geometry);

  ImuStatsGeometry geometry_;
  // The velocity statistics' log grid over the score's range.
  LogGrid grid_;
  std::vector<std::uint32_t> counts_;
  std::vector<std::int64_t> bin_windows_;
  std::int64_t windows_ = 0;
  std::int64_t unscored_windows_ = 0;
  std::int64_t out_of_range_windows_ = 0;
  std::int64_t inputs_ = 0;
};

// What an imu block made from statistics rests on.
struct ImuStatsSummary {
  std::int64_t windows = 0;  // Scored healthy windows.
  // The relative error bound of the medians (sqrt(rho) - 1) and of the
  // IMU threshold and the joint threshold (rho - 1).
  double median_error_bound = 0.0;
  double threshold_error_bound = 0.0;
  // Order statistics read from an under- or overflow bucket.
  int out_of_range_quantiles = 0;
};

// The config's imu block from `stats` (with an IMU block) and the velocity
// config made from the same statistics (its cut-offs and bin thresholds
// give each window's velocity ratio): medians, the IMU threshold and the
// union joint threshold as described above, with the config's bin width,
// fp_rate and min_bin_windows. Fails when the statistics have no IMU block,
// when an input was not scored by the IMU channel (some inputs lack the
// columns), or when no bin has min_bin_windows scored windows.
Status ImuSpecFromStats(const CalibrationStats& stats,
                        const DetectorConfig& velocity_config,
                        ImuChannelSpec* spec, ImuStatsSummary* summary);

}  // namespace lostplot::calib
