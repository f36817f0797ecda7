// Window- and event-level metrics against labels (METHOD.md, "Labels and
// evaluation"). Faulty is the positive class; windows labelled unknown are
// left out of every metric by the caller or skipped here.
#pragma once

#include <cstdint>
#include <vector>

#include "lostplot/base/status.h"

namespace lostplot::calib {

// Confusion counts and rates at one operating point. Rates with a zero
// denominator are 0 (precision with no flagged window, recall with no
// positive, FPR with no negative).
struct BinaryMetrics {
  std::int64_t windows = 0;  // Healthy + faulty windows (unknown left out).
  std::int64_t positives = 0;
  std::int64_t true_positives = 0, false_positives = 0;
  std::int64_t false_negatives = 0, true_negatives = 0;
  double precision = 0.0, recall = 0.0, f1 = 0.0, false_positive_rate = 0.0;
};

// Metrics of `flagged` against `labels` (kLabelHealthy / kLabelFaulty /
// kLabelUnknown, unknown skipped). The vectors have one entry per window.
BinaryMetrics ComputeBinaryMetrics(const std::vector<int8_t>& labels,
                                   const std::vector<uint8_t>& flagged);

// The precision-recall curve over the threshold, exactly as
// sklearn.metrics.precision_recall_curve: one point per distinct score,
// ordered by increasing threshold, a window counted as flagged when
// score >= threshold; then the final point (precision 1, recall 0) without a
// threshold. With no positive, recall is 1 at every threshold (as sklearn).
struct PrCurve {
  std::vector<double> threshold;  // Increasing distinct scores.
  std::vector<double> precision;  // threshold.size() + 1 values.
  std::vector<double> recall;     // threshold.size() + 1 values.
};

// `scores` and `labels` have one entry per window; unknown labels and NaN
// scores are skipped.
PrCurve PrecisionRecallCurve(const std::vector<double>& scores,
                             const std::vector<int8_t>& labels);

// Average precision, sum_n (R_n - R_{n+1}) P_n over the curve: the same value
// as sklearn.metrics.average_precision_score, ties included. 0 with no
// positive (sklearn returns -0.0 and warns); 1 when every window is
// positive. NaN when no window is labelled.
double AveragePrecision(const PrCurve& curve);
double AveragePrecision(const std::vector<double>& scores,
                        const std::vector<int8_t>& labels);

// The operating point of the curve that maximises F1 (a flagged window has
// score >= threshold). Ties go to the highest threshold. All zero (threshold
// NaN) when the curve has no point with a positive F1.
struct BestF1 {
  double threshold = 0.0, precision = 0.0, recall = 0.0, f1 = 0.0;
};
BestF1 BestF1Point(const PrCurve& curve);

// One event: a maximal run of faulty label windows.
struct Event {
  double onset_s = 0.0;   // Start of the first faulty label window, s.
  double end_s = 0.0;     // End (t_end) of the last faulty label window, s.
  bool detected = false;  // A window was flagged in (onset, end + grace].
  double latency_s = 0.0; // First flag time - onset (detected events only).
};

struct EventMetrics {
  int count = 0;
  int detected = 0;
  double median_latency_s = 0.0;  // NaN when no event was detected.
  double p90_latency_s = 0.0;     // 90th percentile, linear interpolation.
  std::vector<Event> events;
};

struct EventOptions {
  // Label window length, s: a window ending at t_end labels (t_end - H, t_end].
  double label_window_s = 0.1;
  // An event counts as detected by a flag up to this long after its end, s.
  double grace_s = 1.0;
  // Consecutive windows further apart than this factor times
  // label_window_s split runs (dropouts).
  double max_step_factor = 1.5;
};

// Events of the window sequence (t_end_s increasing): runs of consecutive
// faulty windows, broken by healthy or unknown windows and by time gaps.
// An event is detected when a window with t_end in (onset, end + grace] is
// flagged (the window ending at the onset judged the label window before
// it); latency = t_end of the first such window - onset, so at least one
// label window (0.1 s) when the first faulty window is flagged.
EventMetrics ComputeEventMetrics(const std::vector<double>& t_end_s,
                                 const std::vector<int8_t>& labels,
                                 const std::vector<uint8_t>& flagged,
                                 const EventOptions& options);

// Percentile p in [0, 100] of `values` with linear interpolation between
// order statistics (numpy's default); NaN when empty.
double Percentile(std::vector<double> values, double p);

}  // namespace lostplot::calib
