// The IMU consistency channel: how much of the estimator's own body-frame
// acceleration the IMU does not explain (issue 16). The definition, frames,
// interpolation, rates and latency are fixed in detector/IMU_CONSISTENCY.md;
// this header follows it.
//
// Per interval (t_{i-1}, t_i] of the estimator's samples, body frame, m/s^2:
//   r_i = (v_i - v_{i-1}) / dt_i + w_i x (v_i + v_{i-1}) / 2
//         - f_i - R_mid^T g_world,
// with v the estimator's body-frame velocity, R_mid the half-way slerp of
// its attitudes (world from body) at t_{i-1} and t_i, g_world = (0, 0, -g)
// (world z up), and f_i, w_i the IMU's specific force and angular rate
// averaged over the interval (each IMU sample held over the period ending at
// its stamp, as the estimator integrates it). A window's score is the
// squared distance of its mean residual from the IMU bias, the per-axis
// median of the window-length block means over the preceding
// bias_horizon_s (scored only with all of it), (m/s^2)^2. ImuWindowFloor
// estimates, from the window's own IMU (second differences), the part of
// that power a consistent estimator shows because logged IMU samples do
// not represent the motion between them; measured, not applied (see
// IMU_CONSISTENCY.md, "The sampling floor").
//
// Streams carry the channel in optional columns: qw,qx,qy,qz (world from
// body, unit quaternion) and ax,ay,az (m/s^2), wx,wy,wz (rad/s), body frame,
// each row's IMU value being the interval mean over (t_{i-1}, t_i].
// An IMU at its own rate becomes such columns with ResampleImuToStamps.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "lostplot/base/status.h"
#include "lostplot/detector/stream.h"

namespace lostplot {

// Column names of the channel in the stream CSV, in this order: attitude
// (4), specific force (3), angular rate (3).
inline constexpr const char* kAttitudeColumns[4] = {"qw", "qx", "qy", "qz"};
inline constexpr const char* kImuColumns[6] = {"ax", "ay", "az",
                                               "wx", "wy", "wz"};

// Parameters of the residual.
struct ImuResidualOptions {
  // g, m/s^2 (world z up: g_world = (0, 0, -g)). Valid range [9, 10.5].
  double gravity_mps2 = 9.80665;
  // The IMU bias is taken as the mean residual over up to this long before
  // each window, s. Valid range [1, 600].
  double bias_horizon_s = 10.0;

  // Returns an error naming the first invalid field.
  Status Validate() const;
};

// An IMU at its own rate: stamps (s, strictly increasing, on the
// estimator's clock after subtracting any latency) and body-frame specific
// force (m/s^2) and angular rate (rad/s).
struct ImuSeries {
  std::string source;
  std::vector<double> t_s;
  std::vector<double> ax_mps2, ay_mps2, az_mps2;
  std::vector<double> wx_rps, wy_rps, wz_rps;
  std::size_t size() const { return t_s.size(); }
};

// One interval's inputs: the estimator's samples at both ends and the IMU
// mean over the interval.
struct ImuResidualInput {
  double t0_s, t1_s;
  double v0_body_mps[3], v1_body_mps[3];
  // world_q_body at both ends, (w, x, y, z); need not be normalised.
  double q0[4], q1[4];
  double f_body_mps2[3];
  double w_body_rps[3];
};

// The residual of one interval (the formula above), body frame, m/s^2.
// Allocates nothing; t1 must be after t0.
void ImuResidual(const ImuResidualInput& in, double gravity_mps2,
                 double r_body_mps2[3]) noexcept;

// True when `stream` has all ten channel columns. Otherwise false, and
// `missing` (when not null) lists the absent ones, comma-separated; when
// none of them is there `missing` is empty and the channel is off.
bool HasImuColumns(const VelocityStream& stream, std::string* missing);

// The sampling power of interval i (detector/IMU_CONSISTENCY.md, "The
// sampling floor"), (m/s^2)^2: the expected squared sampling error of r_i
// from the second differences of the IMU's interval means,
//   n_i = (|f_i - 2 f_{i-1} + f_{i-2}|^2
//          + |(w_i - 2 w_{i-1} + w_{i-2}) x v_mid_i|^2) / 6,
// row 0 of f and w being interval i - 2, row 2 interval i; v_mid_i =
// (v_{i-1} + v_i) / 2, body frame. Allocates nothing.
double ImuSamplingPower(const double f_body_mps2[3][3],
                        const double w_body_rps[3][3],
                        const double v_mid_body_mps[3]) noexcept;

// The residual of every sample of `stream` (row 0 and the first sample
// after a gap longer than max_gap_periods / fs have NaN: no interval), as
// three columns. Fails, naming the file, the row (0-based, with its t) and
// the column, when a column is missing (only some of the ten present), or a
// value is not finite, or a quaternion's norm is not within [0.5, 2].
// When `sampling_power_m2_s4` is not null it gets each sample's
// ImuSamplingPower, NaN unless the sample and the two before it have an
// interval each.
Status ComputeImuResidual(const VelocityStream& stream,
                          const ImuResidualOptions& options,
                          double max_gap_periods,
                          std::vector<double> residual_body_mps2[3],
                          std::vector<double>* sampling_power_m2_s4 = nullptr);

// ComputeImuResidual's residual of a stream read in chunks (issue 17), the
// same values: each chunk's rows in turn, the first row's interval from the
// previous chunk's last row. max_gap_periods and sample_rate_hz are
// ComputeImuResidual's max_gap_periods and the whole stream's
// MedianSampleRateHz (so a pass over the stream comes first). The rows must
// have passed CheckImuRows. Memory: one row.
class ImuResidualChunks {
 public:
  ImuResidualChunks(const ImuResidualOptions& options, double max_gap_periods,
                    double sample_rate_hz);
  // Sets residual_body_mps2[k] to the residual of each row of `chunk` (all
  // ten columns there), NaN where there is no interval.
  void Add(const VelocityStream& chunk, std::vector<double> residual_body_mps2[3]);

 private:
  double gravity_mps2_, max_gap_s_;
  bool has_last_ = false;
  // The previous row as the start of the next interval.
  ImuResidualInput last_{};
};

// ComputeImuResidual's checks of the values of every row of `stream` (all
// ten columns there): finite, quaternions of norm in [0.5, 2], the IMU
// values of every row but the stream's first. For a chunk of a stream read
// in chunks (issue 17), `first_row` is the index in the whole stream of
// the chunk's first row, so that errors name the row ComputeImuResidual
// names.
Status CheckImuRows(const VelocityStream& stream, std::size_t first_row);

// Checks `imu` (strictly increasing stamps, finite values, no gap longer
// than max_gap_periods IMU periods inside the estimator's span, a median
// rate at least that of `t_s`) and writes into `stream`'s ax..wz extra
// columns (added or replaced) each row's interval mean over (t_{i-1}, t_i]
// of the IMU held over the period ending at each stamp. Row 0 takes the IMU
// sample at or after its stamp. Rows before the first IMU sample or after
// the last are an error. Errors name the IMU's source, the sample index and
// the value.
Status ResampleImuToStamps(const ImuSeries& imu, double max_gap_periods,
                           VelocityStream* stream);

// Applies an IMU-to-estimator latency to `stream`'s IMU columns (ax..wz,
// each row's mean over (t_{i-1}, t_i] as stamped): the IMU's row values are
// taken as measured latency_s before their stamps, and every row gets the
// mean over its interval of that shifted, held signal. Rows whose interval
// the shifted IMU does not cover whole (the last latency_s of the stream for
// a positive latency, the first for a negative one) hold the nearest covered
// row's value. latency_s in [-1, 1] s; 0 changes nothing. Fails when the
// stream lacks IMU columns or no row is covered. The attitude columns are not moved
// (the estimator's own output, on its own clock).
Status ShiftImuColumns(double latency_s, VelocityStream* stream);

// The window score (detector/IMU_CONSISTENCY.md): the window's mean
// residual against the IMU bias of the time before it,
//   score = |mean of r over the window's N - 1 intervals - b|^2,
// (m/s^2)^2, with N = window_samples; b is the per-axis median of the means
// of the K = max(1, floor(B / (N - 1))) blocks of N - 1 intervals before the
// window (B = baseline_samples): a fault or transient in less than half of
// them does not move it. The window and all K blocks must lie since the
// last restart (NaN residual), else the window is not scored (NaN).

// K, the baseline's blocks, for window_samples and baseline_samples.
int ImuBaselineBlocks(int window_samples, int baseline_samples);

// Streaming form of the score for the online detector: takes each sample's
// residual (NaN at restarts). The constructor allocates the ring; Push and
// Score allocate nothing and throw nothing.
class ImuWindowScorer {
 public:
  // window_samples >= 3, baseline_samples >= window_samples - 1.
  ImuWindowScorer(int window_samples, int baseline_samples);
  // Takes the residual of the newest sample (NaN: no interval, which
  // restarts the window and the baseline).
  void Push(const double r_body_mps2[3]) noexcept;
  // The score of the window ending at the newest sample, (m/s^2)^2, or NaN.
  double Score() const noexcept;
  void Reset() noexcept;

 private:
  // Sum of the `count` intervals ending `back` intervals before the newest.
  void Sum(int back, int count, double sum[3]) const noexcept;

  int intervals_;   // N - 1
  int blocks_;      // K
  int capacity_;    // (N - 1) (1 + K)
  std::vector<double> ring_;  // 3 per interval
  // Scratch of Score: K block means per axis.
  mutable std::vector<double> block_means_;
  int next_ = 0;
  int filled_ = 0;
};

// The same score of the window of samples (end - window_samples, end] from
// residual columns (ComputeImuResidual).
double ImuWindowScore(const std::vector<double> residual_body_mps2[3],
                      std::int64_t end_index, int window_samples,
                      int baseline_samples);

// The sampling floor of the same window (IMU_CONSISTENCY.md), (m/s^2)^2:
//   F = (1 + pi / (2 K)) (mean of n_i over the window's N - 1 intervals) / (N - 1),
// the expected score of a consistent estimator whose logged IMU interval
// means carry white sampling errors of the power n_i (ImuSamplingPower,
// the sampling_power_m2_s4 column of ComputeImuResidual). NaN when the
// window and its K blocks do not fit after row 0, or a window interval has
// no n_i.
double ImuWindowFloor(const std::vector<double>& sampling_power_m2_s4,
                      std::int64_t end_index, int window_samples,
                      int baseline_samples);

// B for a stream at sample_rate_hz: round(options.bias_horizon_s fs), at
// least window_samples - 1.
int ImuBaselineSamples(const ImuResidualOptions& options,
                       double sample_rate_hz, int window_samples);

}  // namespace lostplot
