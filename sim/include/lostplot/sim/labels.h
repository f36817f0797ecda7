// Ground-truth labels of a simulated stream (METHOD.md, "Labels"), by the
// labelling rule of lostplot/detector/labels.h.
//
// Label windows are 0.1 s long and tile the simulation clock from t = 0
// without slack: window w holds the samples with floor(t / 0.1) = w (a
// LabelGrid with origin 0 and epsilon 0). A window is faulty when the mean
// over its samples of |v_est - v_true| (body frame) exceeds 0.2 m/s; every
// sample gets its window's label, so that the per-sample rule of METHOD.md
// gives back the same window labels.
#pragma once

#include "lostplot/detector/labels.h"
#include "lostplot/detector/stream.h"

namespace lostplot::sim {

// Fills stream->label from its estimate and truth columns (which must be
// present). Returns the window counts.
LabelCounts LabelStream(VelocityStream* stream,
                        const LabelOptions& options = LabelOptions());

// Root mean square of |v_est - v_true| over all samples, m/s (0 when empty).
double VelocityRmse(const VelocityStream& stream);

}  // namespace lostplot::sim
