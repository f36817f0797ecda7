// Calibration statistics from logs, and their merge: the engine-independent
// layer under `calibrate --stats-out` and `lostplot merge`
// (calibration_stats.h holds the statistics themselves).
//
// Each input is analysed exactly as the calibrator does (calibrator.h: the
// same WindowAnalyzer, labels and faulty-window exclusion) and its healthy
// windows are added to a CalibrationStats. Counts add exactly, and every
// input's flight time is counted in units of 2^-20 s (about 1 us), which sums
// exactly in any order; so statistics built over any split of the inputs and
// merged in input order are byte-identical to those of one pass.
//
// Memory: one input at a time, its stream only (windows are analysed one at
// a time by the detector's WindowAnalyzer and not kept), plus the
// statistics' fixed counts.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "lostplot/calib/calibration_stats.h"
#include "lostplot/detector/imu_consistency.h"
#include "lostplot/detector/labels.h"
#include "lostplot/base/status.h"
#include "lostplot/detector/stream.h"
#include "lostplot/detector/window_analyzer.h"

namespace lostplot::calib {

// How statistics are built from logs.
struct StatsBuildOptions {
  // The window geometry (SignalOptions). A sample rate of 0 takes the
  // first input's (NominalRateHz); every input must lie within
  // kSampleRateTolerance (1 %) of it. Segment length 0 is N/2.
  SignalOptions signal;
  // Speed bins: width, m/s, (0, 100], and count, [1, 100000]. Faster
  // windows are counted as out of range.
  double bin_width_mps = 0.1;
  int speed_bins = 50;
  LabelOptions labels;
};

// The geometry of statistics built with `options` from logs of `rate_hz`.
Status StatsGeometryForRate(const StatsBuildOptions& options, double rate_hz,
                            StatsGeometry* geometry);

// A flight time rounded to a multiple of 2^-20 s, so that sums are exact.
double QuantizedFlightTimeS(double seconds);

// Adds the windows of `stream` (read from `path`) to `stats`, labelled by
// `labels` as the calibrator does: healthy and
// unknown windows as counts, label-faulty ones as excluded. Adds neither
// flight time nor the input record: those come back in `provenance` (path,
// samples, windows, healthy and excluded windows; the caller sets sha256)
// and `flight_time_s` (quantized), for the caller to add in input order.
// Fails, naming `path`, when the stream's rate differs from the statistics'
// by more than 1 % or the stream cannot be analysed. When `stats` has an IMU
// block (imu_stats.h) and the stream the IMU columns, each healthy window's
// IMU score goes into the block too and the input is counted in it; some of
// the columns without the others, or broken values, are an input error.
Status AddStreamToStats(const VelocityStream& stream, const std::string& path,
                        const LabelOptions& labels, CalibrationStats* stats,
                        InputProvenance* provenance, double* flight_time_s);

// AddStreamToStats for the velocity-stream CSV file `path`, read in chunks
// of `chunk_rows` samples (issue 17): memory is one chunk, the analyzer and
// one more CalibrationStats, not the log. The statistics are added only
// when the whole input was read and its rate checked, so a failure leaves
// `stats` as it was. With the IMU columns and an IMU block in `stats` at
// latency 0, the file is read twice: once for its median rate (the
// residual's gap limit and the bias baseline need the whole stream's),
// then through the same residual and window score as AddStreamToStats,
// its rows checked as ComputeImuResidual checks them, naming the whole
// stream's row. An input with label or truth columns (whose labels need
// the whole log), one with some of the IMU columns only, one with the IMU
// columns for an IMU block of a latency other than 0 (ShiftImuColumns
// moves each row's IMU by a step of the whole stream) or one with more
// distinct intervals than IntervalMedian counts sets *whole and adds
// nothing: read it whole and call AddStreamToStats. `whole_reason`, when
// not null, gets why for the IMU latency (empty otherwise).
Status AddCsvToStats(const std::string& path, const LabelOptions& labels,
                     std::size_t chunk_rows, CalibrationStats* stats,
                     InputProvenance* provenance, double* flight_time_s,
                     bool* whole, std::string* whole_reason = nullptr);

// The body of AddCsvToStats for chunks from any source (issue 17: the
// binary logs' StreamVelocity too): `Add` every chunk of the input `path`
// in order (no label, truth or IMU columns), then `Finish`, which checks
// the rate and merges into `stats`; a failure, or *whole set when the
// intervals could not be counted, leaves `stats` as it was.
class ChunkedStatsInput {
 public:
  static Status Create(const std::string& path, CalibrationStats* stats,
                       std::unique_ptr<ChunkedStatsInput>* input);
  // Scores every window's IMU residual into the statistics' IMU block too
  // (AddStreamToStats's, at latency 0), the chunks having the ten columns;
  // `median_rate_hz` is the whole input's MedianSampleRateHz. Add then
  // checks each chunk's rows (CheckImuRows, the whole input's row).
  Status EnableImu(double median_rate_hz);
  Status Add(const VelocityStream& chunk);
  // Whether the intervals could not be counted (Finish then sets *whole).
  bool overflowed() const { return median_.overflowed(); }
  Status Finish(InputProvenance* provenance, double* flight_time_s, bool* whole);

 private:
  ChunkedStatsInput() = default;
  std::string path_;
  CalibrationStats* stats_ = nullptr;
  std::unique_ptr<WindowAnalyzer> analyzer_;
  std::unique_ptr<CalibrationStats> part_;
  InputProvenance p_;
  IntervalMedian median_;
  double first_t_s_ = 0.0, last_t_s_ = 0.0;
  // The IMU channel (EnableImu): the residual, and its last rows, from
  // input row residual_first_ on, as many as a window's score reads.
  std::unique_ptr<ImuResidualChunks> imu_;
  std::vector<double> chunk_residual_[3], residual_[3];
  std::int64_t residual_first_ = 0;
  int imu_window_samples_ = 0, imu_baseline_samples_ = 0;
  std::size_t residual_keep_ = 0;
};

// The median rate of the stream CSV file `path` as StreamRateHz gives it
// for the whole stream, read in chunks; 0 with fewer than two samples. Sets
// *whole (and returns 0) when the intervals cannot be counted.
Status CsvStreamRateHz(const std::string& path, std::size_t chunk_rows,
                       double* rate_hz, bool* whole);

// Reads and merges the statistics files `paths` in the given order.
// Errors name the file (and line where Parse gives one).
Status MergeStatsFiles(const std::vector<std::string>& paths,
                       std::unique_ptr<CalibrationStats>* merged);

// Whether `text` starts like a statistics file written by Format.
bool LooksLikeStats(const std::string& text);

}  // namespace lostplot::calib
