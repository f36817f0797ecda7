// Labels: per-sample labels from ground truth or from the consensus of
// several estimators, and the label of an analysis window (METHOD.md,
// "Labels and evaluation").
//
// Label windows are 0.1 s long. The label of an analysis window is that of
// the 0.1 s label window ending at its t_end, that is of the samples with
// t_end - 0.1 s < t <= t_end (the score looks back 1 s; the label judges
// the last 0.1 s). Time comparisons allow 1 % of a sample period, so that
// windows on a sample grid do not lose a sample to rounding.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "lostplot/base/status.h"
#include "lostplot/detector/stream.h"

namespace lostplot::calib {

struct LabelOptions {
  // Length of a label window, s. Range (0, 60].
  double window_s = 0.1;
  // A window is faulty when the mean velocity error over it exceeds this,
  // m/s. Range (0, 1e3].
  double error_threshold_mps = 0.2;

  Status Validate() const;
};

// Where window labels come from.
enum class LabelSource : uint8_t {
  kNone,    // The stream has neither labels nor truth: every window unknown.
  kColumn,  // The stream's per-sample `label` column (majority rule).
  kTruth,   // Mean |v_est - v_true| over the window against the threshold.
};

const char* LabelSourceName(LabelSource source);

// Answers "what is the label of the label window ending at t?" for one
// stream in O(log n). Keeps a pointer to `stream`, which must outlive it.
class WindowLabeler {
 public:
  // Uses the label column when present, else the truth columns, else none.
  WindowLabeler(const VelocityStream& stream, const LabelOptions& options);

  // kLabelHealthy, kLabelFaulty or kLabelUnknown for the samples with
  // t_end_s - window_s < t <= t_end_s. From a label column: faulty when more
  // than half of the samples are faulty, unknown when more than half are
  // unknown or there is no sample, else healthy. From truth: faulty when the
  // mean of |v_est - v_true| exceeds the threshold, unknown without samples.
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

// Per-sample labels from the truth columns: label windows of
// options.window_s on a grid starting at the first sample, each faulty when
// its mean |v_est - v_true| exceeds options.error_threshold_mps; every
// sample gets its window's label. Fails when the stream has no truth.
Status TruthLabels(const VelocityStream& stream, const LabelOptions& options,
                   std::vector<int8_t>* labels);

// What the consensus labelling found.
struct ConsensusSummary {
  std::int64_t windows = 0;          // Label windows in the common span.
  std::int64_t unknown_windows = 0;  // Windows where no two estimators agree.
  // Per estimator: windows labelled healthy, faulty, unknown.
  std::vector<std::int64_t> healthy, faulty, unknown;
  double start_s = 0.0, end_s = 0.0;  // The common time span.
};

// The paper's consensus labels for three or more estimators of one flight
// (METHOD.md): on a grid of options.window_s windows over the span every
// stream covers, each stream is linearly interpolated at a common set of
// times (the fastest stream's rate); per window, d_ij = mean |v_i - v_j|
// for every pair. An estimator that agrees with at least one other within
// the threshold is healthy; one that exceeds it against all others is
// faulty, provided some pair agrees; when no two agree, or a stream has no
// sample near the window (a gap over 2.5 of its periods), it is unknown.
// Samples outside the common span are unknown. `labels` gets one vector per
// stream, one label per sample. The streams share one clock (their own `t`);
// they may have different rates and sample times.
Status ConsensusLabels(const std::vector<const VelocityStream*>& streams,
                       const LabelOptions& options,
                       std::vector<std::vector<int8_t>>* labels,
                       ConsensusSummary* summary);

}  // namespace lostplot::calib
