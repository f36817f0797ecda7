// Labels: the labelling rule (lostplot/detector/labels.h: which samples a
// label judges, window and row labels, from truth or a label column) and
// the consensus of several estimators (METHOD.md, "Labels and evaluation").
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "lostplot/base/status.h"
#include "lostplot/detector/labels.h"
#include "lostplot/detector/stream.h"

namespace lostplot::calib {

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
