// The cut-off sweep of `lostplot evaluate` and `lostplot report`: the same
// windows scored with fixed cut-offs and with cut-offs re-learned by the
// label-free rules, each judged against the window labels. Computed here
// only; evaluate writes the rows, the report draws their PR curves.
#pragma once

#include <cmath>
#include <string>
#include <vector>

#include "lostplot/calib/calibrator.h"
#include "lostplot/calib/comparison.h"
#include "lostplot/detector/detector_config.h"

namespace lostplot::evaluation {

// One row of the sweep.
struct SweepRow {
  // "fixed", "relative" or "absolute" (a document read back may hold any
  // other name).
  std::string rule;
  double cutoff_hz = NAN;  // Hz, fixed rows only.
  // The label-free rule's parameter: the tail fraction (relative) or the
  // tail power, (m/s)^2 (absolute); NaN for fixed rows.
  double parameter = NAN;
  // False when the row could not be scored; `note` says why.
  bool ok = true;
  std::string note;
  // The row's scores judged against the labels (calib::EvaluateScores with
  // the config's fp_rate): PR curve, PR-AUC, F1-optimal and fp-rate points.
  calib::ScoreEvaluation score;
};

// Scores every row of `table` (labels in `table.label`) with each fixed
// cut-off of `fixed_cutoffs_hz`, in order, then with the relative and the
// absolute rule re-learned from the rows labelled healthy
// (calib::LearnedCutoffScores). A fixed cut-off outside [0, fs / 2] gives a
// row with ok false and note "above fs/2"; a rule that cannot be learned a
// row with ok false and the learner's message as note. Never fails.
std::vector<SweepRow> CutoffSweep(const calib::WindowTable& table,
                                  const DetectorConfig& config,
                                  const std::vector<double>& fixed_cutoffs_hz);

}  // namespace lostplot::evaluation
