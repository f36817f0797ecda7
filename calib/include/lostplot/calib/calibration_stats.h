// Mergeable calibration statistics: what calibration needs from healthy
// windows, in memory fixed at creation and independent of flight length.
//
// For every speed bin b (width bin_width_mps, speed_bins of them) and every
// PSD frequency f_k (k = 0 .. psd_bins - 1) the statistics hold a histogram
// of the tail power T(f_k) = P over [f_k, fs/2] (METHOD.md, "Calibration")
// of the bin's healthy windows; T(f_0) is the total power. The histogram is
// log-spaced and the same for every cell: bins_per_decade buckets per decade
// over [histogram_min_m2_s2, histogram_max_m2_s2), plus one underflow bucket
// (values below the range, including 0) and one overflow bucket. Counts are
// 32-bit integers (4e9 windows per cell, over ten years at 10 windows/s).
//
// Exactly mergeable: two statistics with the same geometry merge by adding
// counts, so the statistics of two flights merged equal those of one pass
// over both, bit for bit (Merge, and Format/Parse round-trip exactly).
//
// Error bound: a quantile read from a histogram is the geometric middle of
// the bucket holding the order statistic, so it lies within a factor
// sqrt(rho), rho = 10^(1 / bins_per_decade), of the exact order statistic:
// relative error at most RelativeErrorBound() = sqrt(rho) - 1 (1.16 % at
// 100 buckets per decade, half the bucket width), as long as the value lies
// inside the histogram range (values outside are counted and reported).
// Medians (numpy's: the mean of the two middle values for an even count)
// and the pooled threshold (the order statistic of calibrator.h's
// ExceedanceThreshold) are read this way, so a config made from statistics
// has every threshold within that bound of `lostplot calibrate`'s on the
// same windows. Cut-offs: the detectable rule reads its tail statistics at
// the calibrator's cutoff_grid in `calibrate` too (LogGrid::Read), so with
// that grid (the default histogram) it reads the same values and chooses
// the same cut-off; the paper's per-bin rules (and another grid) agree
// except where the exact median tail power lies within the bound of the
// cut-off limit (such "marginal" bins are counted in the summary).
//
// Per-flight histograms (schema 2): BeginFlight starts a flight, and every
// later AddWindow also counts its tail powers T(f_k), pooled over speed,
// into that flight's histogram. The open flight is dense (psd_bins x
// Buckets() counts, 4 bytes each: 0.3 MB at 100 Hz, 0.6 MB at 200 Hz, one
// buffer reused); a finished one keeps only its populated bucket range per
// f_k (about 5 kB per flight at 100 Hz, 1 s windows). They carry what the
// next-flight threshold and the detectable cut-off need (the flights' own
// quantiles and medians); flights merge by concatenation and are written in a canonical
// order, so the text does not depend on the order of merging.
//
// Real-time contract: Create and BeginFlight allocate everything; AddWindow
// allocates nothing, takes no lock, throws nothing. Not thread-safe.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "lostplot/calib/calibrator.h"
#include "lostplot/calib/imu_stats.h"
#include "lostplot/detector/detector_config.h"
#include "lostplot/base/status.h"
#include "lostplot/detector/window_analyzer.h"

namespace lostplot::calib {

// The schema version of the statistics text format.
// Version 1 (no per-flight histograms) is still read.
inline constexpr int kCalibrationStatsSchemaVersion = 2;

// The shape of the statistics. Two statistics merge only when their
// geometries are equal.
struct StatsGeometry {
  // The window analysis the windows came from (fs Hz, W s, H s, L samples,
  // minimum window samples, gap periods), with segment_length the Welch L
  // (never 0): see SignalOptions.
  SignalOptions signal;
  // PSD bins per window (floor(L / 2) + 1) and their width fs / L, Hz.
  int psd_bins = 0;
  double psd_bin_width_hz = 0.0;
  // Speed bins: width (m/s, (0, 100]) and count ([1, 100000]); windows at
  // or above speed_bins * bin_width_mps are counted as out of range.
  double bin_width_mps = 0.1;
  int speed_bins = 50;
  // The tail-power histogram, (m/s)^2: 0 < min < max <= 1e12, buckets per
  // decade in [1, 10000].
  double histogram_min_m2_s2 = LogGridSpec{}.min_m2_s2;
  double histogram_max_m2_s2 = LogGridSpec{}.max_m2_s2;
  int bins_per_decade = LogGridSpec{}.bins_per_decade;

  // Checks every field.
  Status Validate() const;
  // The geometry of statistics for windows made with `analyzer` (valid
  // options), `speed_bins` bins of `bin_width_mps`.
  static StatsGeometry For(const AnalyzerOptions& analyzer,
                           double bin_width_mps, int speed_bins);
  // The histogram's grid (the calibrator's cutoff_grid by default).
  LogGridSpec Grid() const {
    return {histogram_min_m2_s2, histogram_max_m2_s2, bins_per_decade};
  }
  // Buckets per cell, under- and overflow included.
  int Buckets() const;
  // The relative error bound of a quantile, sqrt(10^(1/bins_per_decade)) - 1.
  double RelativeErrorBound() const;
  // Bytes the counts take.
  std::size_t CountBytes() const;
  bool operator==(const StatsGeometry& other) const;
};

// What a config made from statistics rests on.
struct StatsConfigSummary {
  std::int64_t windows = 0;
  int populated_bins = 0;
  int highest_healthy_bin = -1;
  // Bins whose cut-off decision lies within the error bound of its limit
  // (the exact calibration could choose a neighbouring f_k there).
  int marginal_cutoff_bins = 0;
  // Order statistics read from the under- or overflow bucket (their value is
  // only known to lie outside the histogram range; the bound does not hold).
  int out_of_range_quantiles = 0;
  // The relative error bound of every quantile and median.
  double relative_error_bound = 0.0;
  // The threshold's: relative_error_bound (calibrate computes the
  // flights-pooling factor from the same spread values, so where it sets the
  // threshold both agree to rounding). Only on a histogram grid other than
  // the options' cutoff_grid, where the pooling factor sets the threshold:
  // 10^(1 / bins_per_decade) - 1 (2.33 % at 100), measured, not proven.
  double threshold_error_bound = 0.0;
  // The detectable cut-off's choice, and the flights its threshold proxy
  // and the next-flight threshold used (0: the quantile of all windows).
  DetectableCutoff detectable;
  int flights = 0;
  // Why the threshold is not meant for the next flight, when it is not.
  std::string pooling_note;
};

class CalibrationStats {
 public:
  // Validates `geometry` and allocates every count.
  static Status Create(const StatsGeometry& geometry,
                       std::unique_ptr<CalibrationStats>* stats);

  // Adds one healthy window: its mean speed (m/s) and its PSD (psd_bins
  // values, (m/s)^2/Hz, the sum of the three axes). `bins` must equal
  // geometry().psd_bins (else the window is counted as rejected). Allocates
  // nothing.
  void AddWindow(double speed_mps, const double* psd, int bins) noexcept;
  // Counts a window left out because its label said faulty.
  void AddExcludedFaulty() noexcept { ++excluded_faulty_windows_; }
  // Starts a new flight: later windows count into its own histograms too.
  // Allocates (psd_bins x Buckets() counts); not for the hot path.
  void BeginFlight();
  // Flights begun (or merged or parsed), and the windows of flight `j`.
  int flights() const { return static_cast<int>(flight_windows_.size()); }
  // Whether AddWindow counts into the last flight (false after Merge).
  bool in_flight() const { return in_flight_; }
  std::int64_t flight_windows(int j) const { return flight_windows_[j]; }
  // Bytes the per-flight histograms take: the finished flights' compact
  // counts and the open flight's dense buffer.
  std::size_t FlightCountBytes() const;
  // Adds learned flight time, s (the time the samples learned from span).
  void AddFlightTime(double seconds) noexcept { flight_time_s_ += seconds; }
  // Records one input for the provenance (allocates; not for the hot path).
  void AddInput(const InputProvenance& input) { inputs_.push_back(input); }

  // Adds `other`'s counts, times and inputs; fails (and changes nothing)
  // when the geometries differ.
  Status Merge(const CalibrationStats& other);
  // Forgets every window, time and input. Allocates nothing.
  void Clear() noexcept;

  // Makes a config by the calibrator's rules (calibrator.h) with `options`'
  // cut-off rule, fp_rate, threshold pooling, min_bin_windows,
  // min_flight_windows, scale_beyond_calibrated_speeds and
  // table_max_speed_mps; the analysis geometry comes from the statistics.
  // Supports the pooled threshold and the nearest-below fallback (per-bin
  // thresholds and the speed model need the windows themselves:
  // kUnavailable). The next-flight threshold needs one cut-off for every
  // bin (detectable or fixed) and two flights; otherwise the windows'
  // quantile, said in summary->pooling_note. The detectable cut-off and the
  // envelope of the flights' quantiles are read from the flights'
  // histograms within the error bound; the flights-pooling factor is
  // computed on the histograms' windows spread over their buckets
  // (AppendSpreadRatios), the values `calibrate` takes for it on its
  // cutoff_grid: so with that grid every threshold is within
  // summary->relative_error_bound of calibrate's (summary->
  // threshold_error_bound says the bound that holds).
  Status ToConfig(const CalibratorOptions& options, DetectorConfig* config,
                  StatsConfigSummary* summary) const;

  // The statistics as text (schema kCalibrationStatsSchemaVersion; sparse:
  // only non-zero counts), which Parse reads back exactly.
  std::string Format() const;
  // Parses text written by Format; `source_name` prefixes messages.
  static Status Parse(std::string_view text, const std::string& source_name,
                      std::unique_ptr<CalibrationStats>* stats);

  const StatsGeometry& geometry() const { return geometry_; }
  // The IMU channel's block (imu_stats.h), or null. Format writes it (its
  // own `imu_` lines before `end`) only once an input was counted in it, so
  // velocity-only statistics read and write as before; Parse reads it back
  // and Merge adds it (a block on one side only is kept).
  const ImuStats* imu() const { return imu_.get(); }
  ImuStats* mutable_imu() { return imu_.get(); }
  void set_imu(std::unique_ptr<ImuStats> imu) { imu_ = std::move(imu); }
  // The counts of the cell of speed bin `bin` and PSD frequency f_k
  // (geometry().Buckets() of them).
  const std::uint32_t* CellCounts(int bin, int k) const { return Cell(bin, k); }
  // Healthy windows added in all, and per speed bin.
  std::int64_t windows() const { return windows_; }
  std::int64_t bin_windows(int bin) const { return bin_windows_[bin]; }
  std::int64_t excluded_faulty_windows() const { return excluded_faulty_windows_; }
  // Windows at or above the covered speed range, and windows refused
  // because their PSD had the wrong size or a non-finite value.
  std::int64_t out_of_range_windows() const { return out_of_range_windows_; }
  std::int64_t rejected_windows() const { return rejected_windows_; }
  double flight_time_s() const { return flight_time_s_; }
  const std::vector<InputProvenance>& inputs() const { return inputs_; }
  // The inputs, for updating an entry in place (a live service updates the
  // entry of its own learning at every commit).
  std::vector<InputProvenance>* mutable_inputs() { return &inputs_; }

  // The estimate of the order statistic of 0-based rank `rank` (ascending)
  // of T(f_k) over the windows of speed bin `bin`; sets *out_of_range when
  // it lies in the under- or overflow bucket.
  double OrderStatistic(int bin, int k, std::int64_t rank,
                        bool* out_of_range) const;
  // The bucket of a value: 0 = underflow, Buckets() - 1 = overflow.
  int BucketOf(double value_m2_s2) const noexcept;
  // The geometric middle of a bucket (the lower range end for the underflow
  // and the upper end for the overflow bucket).
  double BucketValue(int bucket) const;

 private:
  explicit CalibrationStats(const StatsGeometry& geometry);
  std::uint32_t* Cell(int bin, int k) {
    return counts_.data() + (static_cast<std::size_t>(bin) * geometry_.psd_bins + k) * buckets_;
  }
  const std::uint32_t* Cell(int bin, int k) const {
    return counts_.data() + (static_cast<std::size_t>(bin) * geometry_.psd_bins + k) * buckets_;
  }
  // The order statistic of 0-based rank `rank` of a histogram of buckets_
  // counts, as OrderStatistic.
  double HistogramOrderStatistic(const std::int64_t* counts, std::int64_t rank,
                                 bool* out_of_range) const;
  // The one walk behind OrderStatistic and HistogramOrderStatistic, over
  // `buckets_` counts of either width.
  template <typename Count>
  double CountsOrderStatistic(const Count* counts, std::int64_t rank,
                              bool* out_of_range) const;
  // Median (numpy's) of T(f_k) over bin `bin`'s windows.
  double Median(int bin, int k, bool* out_of_range) const;

  StatsGeometry geometry_;
  LogGrid grid_;
  int buckets_ = 0;
  std::vector<std::uint32_t> counts_;
  std::vector<std::int64_t> bin_windows_;
  std::int64_t windows_ = 0;
  std::int64_t excluded_faulty_windows_ = 0;
  std::int64_t out_of_range_windows_ = 0;
  std::int64_t rejected_windows_ = 0;
  double flight_time_s_ = 0.0;
  std::vector<InputProvenance> inputs_;
  // A finished flight's counts of T(f_k), compact: for each k the buckets
  // first[k] .. first[k] + offset[k + 1] - offset[k] - 1, whose counts are
  // counts[offset[k] ..] (the populated range, zeros inside it kept).
  struct FlightCounts {
    std::vector<int> first;
    std::vector<std::uint32_t> offset;
    std::vector<std::uint32_t> counts;
    // A total order (for the canonical order of the text).
    bool operator<(const FlightCounts& o) const {
      if (first != o.first) return first < o.first;
      if (offset != o.offset) return offset < o.offset;
      return counts < o.counts;
    }
  };
  FlightCounts Compact(const std::uint32_t* dense) const;
  // Ends the open flight: compacts it into flight_counts_ and zeroes it.
  void CloseFlight();
  // Flight j's counts of T(f_k) as buckets_ dense counts into `out`.
  void FlightCell(int j, int k, std::int64_t* out) const;
  // Finished flights (compact), then with in_flight_ the open one, dense
  // (psd_bins x buckets_ counts, allocated at the first BeginFlight and
  // reused); the windows of every flight.
  std::vector<FlightCounts> flight_counts_;
  std::vector<std::uint32_t> open_counts_;
  std::vector<std::int64_t> flight_windows_;
  bool in_flight_ = false;  // AddWindow counts into the open flight.
  // Merge's IMU part: checked before any velocity count changes.
  Status MergeImu(const CalibrationStats& other);
  std::unique_ptr<ImuStats> imu_;
};

}  // namespace lostplot::calib
