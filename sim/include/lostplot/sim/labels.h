// Ground-truth labels of a simulated stream (METHOD.md, "Labels").
//
// Label windows are 0.1 s long and aligned to multiples of 0.1 s on the
// stream clock: window w holds the samples with floor(t / 0.1) = w. A window
// is faulty when the mean over its samples of |v_est - v_true| (body frame)
// exceeds 0.2 m/s; every sample gets its window's label, so that the
// per-sample rule of METHOD.md gives back the same window labels.
#pragma once

#include <cstddef>

#include "lostplot/detector/stream.h"

namespace lostplot::sim {

struct LabelOptions {
  // Label window, s. Valid (0, 10].
  double window_s = 0.1;
  // Mean error above which a window is faulty, m/s. Valid (0, 100].
  double threshold_mps = 0.2;
};

struct LabelCounts {
  std::size_t windows = 0;
  std::size_t faulty = 0;
  double faulty_fraction() const {
    return windows == 0 ? 0.0 : static_cast<double>(faulty) / windows;
  }
};

// Fills stream->label from its estimate and truth columns (which must be
// present). Returns the window counts.
LabelCounts LabelStream(VelocityStream* stream,
                        const LabelOptions& options = LabelOptions());

// Root mean square of |v_est - v_true| over all samples, m/s (0 when empty).
double VelocityRmse(const VelocityStream& stream);

}  // namespace lostplot::sim
