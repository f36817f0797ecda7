// The labelling rule (METHOD.md, "Labels and evaluation"): one module that
// says which samples a label judges, used by the simulator, calibrate,
// evaluate, label and live detection alike.
//
// A label judges the samples of one label window, W = 0.1 s of the stream
// clock. From truth, it is faulty when the mean of |v_est - v_true| over the
// window's samples exceeds 0.2 m/s (a sample whose error is not finite is
// unknown; no known sample gives unknown). From a label column, it is faulty
// when more than half of the samples are faulty, unknown when more than half
// are unknown or there is no sample, else healthy. Time comparisons allow a
// slack of 1 % of a sample period (LabelTimeEpsilonS), so that windows on a
// sample grid do not lose a sample to rounding.
//
// Which samples form a window is said by one of two functions of that rule:
// - A window label (WindowLabeler, LiveWindowLabeler): the label of an
//   analysis window is that of the W ending at its last sample t_end, the
//   samples with t_end - W < t <= t_end (the score looks back 1 s; the label
//   judges the last 0.1 s).
// - A row label (RowLabels): labels written into a stream tile its clock
//   with a LabelGrid, windows [origin + k W, origin + (k + 1) W); every
//   sample takes its tile's label. The simulator tiles from t = 0 without
//   slack (tiles on multiples of 0.1 s of the simulation clock), `label` from
//   the first sample with the 1 % slack.
#pragma once

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <deque>
#include <vector>

#include "lostplot/base/status.h"
#include "lostplot/detector/stream.h"

namespace lostplot {

struct LabelOptions {
  // Length W of a label window, s. Range (0, 60].
  double window_s = 0.1;
  // A window is faulty when the mean velocity error over it exceeds this,
  // m/s. Range (0, 1e3].
  double error_threshold_mps = 0.2;

  // Returns an error naming the invalid field.
  Status Validate() const;
};

// Where window labels come from.
enum class LabelSource : uint8_t {
  kNone,    // The stream has neither labels nor truth: every window unknown.
  kColumn,  // The stream's per-sample `label` column (majority rule).
  kTruth,   // Mean |v_est - v_true| over the window against the threshold.
};

const char* LabelSourceName(LabelSource source);

// |v_est - v_true|, m/s: the norm of the body-frame velocity error.
inline double VelocityErrorMps(double vx_mps, double vy_mps, double vz_mps,
                               double vx_true_mps, double vy_true_mps,
                               double vz_true_mps) {
  const double dx = vx_mps - vx_true_mps;
  const double dy = vy_mps - vy_true_mps;
  const double dz = vz_mps - vz_true_mps;
  return std::sqrt(dx * dx + dy * dy + dz * dz);
}

// The velocity error of sample `i` of `stream` (which must have truth), m/s.
inline double VelocityErrorMps(const VelocityStream& stream, std::size_t i) {
  return VelocityErrorMps(stream.vx_mps[i], stream.vy_mps[i], stream.vz_mps[i],
                          stream.vx_true_mps[i], stream.vy_true_mps[i],
                          stream.vz_true_mps[i]);
}

// The label of a window of `samples` samples of a label column, `faulty` of
// them faulty and `unknown` unknown (the majority rule).
int8_t LabelOfColumn(std::int64_t samples, std::int64_t faulty,
                     std::int64_t unknown);

// The label of a window whose `known` samples with a finite error have
// errors summing to `error_sum_mps` (the mean-error rule).
int8_t LabelOfTruth(double error_sum_mps, std::int64_t known,
                    const LabelOptions& options);

// The slack of label-window time comparisons: 1 % of a sample period at
// `rate_hz`, s (0 when the rate is not positive).
double LabelTimeEpsilonS(double rate_hz);

// A tiling of the stream clock into label windows: tile k holds the times
// with floor((t - origin_s + epsilon_s) / window_s) = k.
struct LabelGrid {
  double origin_s = 0.0;   // Start of tile 0, s.
  double window_s = 0.1;   // Tile length W, s; > 0.
  double epsilon_s = 0.0;  // Slack, s; >= 0.

  // The tile of time `t_s` (a whole number, as a double).
  double Tile(double t_s) const {
    return std::floor((t_s - origin_s + epsilon_s) / window_s);
  }
};

// What RowLabels found.
struct LabelCounts {
  std::size_t windows = 0;  // Tiles holding at least one sample.
  std::size_t faulty = 0;   // Of those, faulty ones.
  double faulty_fraction() const {
    return windows == 0 ? 0.0 : static_cast<double>(faulty) / windows;
  }
};

// Row labels from the truth columns: every sample gets the label of its
// tile of `grid`. Fails when the stream has no truth or the options are
// invalid. `counts` may be null.
Status RowLabels(const VelocityStream& stream, const LabelOptions& options,
                 const LabelGrid& grid, std::vector<int8_t>* labels,
                 LabelCounts* counts);

// Per-sample labels as `lostplot label` writes them: RowLabels on tiles of
// options.window_s starting at the first sample, with the 1 % slack of the
// stream's median period.
Status TruthLabels(const VelocityStream& stream, const LabelOptions& options,
                   std::vector<int8_t>* labels);

// Answers "what is the label of the label window ending at t?" for one
// stream in O(log n). Keeps a pointer to `stream`, which must outlive it.
class WindowLabeler {
 public:
  // Uses the label column when present, else the truth columns, else none.
  WindowLabeler(const VelocityStream& stream, const LabelOptions& options);

  // kLabelHealthy, kLabelFaulty or kLabelUnknown for the samples with
  // t_end_s - window_s < t <= t_end_s (with the slack of 1 % of the
  // stream's median period), by LabelOfColumn or LabelOfTruth.
  int8_t LabelEnding(double t_end_s) const;

  LabelSource source() const { return source_; }

 private:
  const VelocityStream* stream_;
  LabelOptions options_;
  LabelSource source_ = LabelSource::kNone;
  double epsilon_s_ = 0.0;
  // Prefix sums: faulty and unknown counts, or velocity errors.
  std::vector<std::int64_t> faulty_prefix_, unknown_prefix_;
  std::vector<double> error_prefix_;
};

// WindowLabeler for a stream seen one row at a time (live detection): keeps
// the last few label windows of rows and labels the window ending at a time
// by the same rule, with the slack of 1 % of the nominal period.
class LiveWindowLabeler {
 public:
  // `rate_hz` is the stream's nominal rate (the detector config's), > 0.
  LiveWindowLabeler(const LabelOptions& options, LabelSource source,
                    double rate_hz);

  // Takes one row: its time, its label-column value (kColumn) and its
  // velocity error (kTruth; VelocityErrorMps). Rows older than four label
  // windows are forgotten. Allocates only while the history grows.
  void Add(double t_s, int8_t label, double error_mps);

  // The label of the samples with t_end_s - window_s < t <= t_end_s among
  // the rows added.
  int8_t LabelEnding(double t_end_s) const;

 private:
  struct Row {
    double t_s;
    int8_t label;
    double error_mps;
  };
  LabelOptions options_;
  LabelSource source_;
  double epsilon_s_;
  std::deque<Row> rows_;
};

}  // namespace lostplot
