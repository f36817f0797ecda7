// The spectral detector beside the baselines (baselines.h) on the same
// windows: window metrics, events and a by-fault breakdown (issue 7); and
// the scores `lostplot evaluate` and `lostplot report` set beside the
// config's on the same windows (fixed and re-learned cut-offs), judged the
// same way.
#pragma once

#include <cmath>
#include <cstddef>
#include <functional>
#include <string>
#include <utility>
#include <vector>

#include "lostplot/calib/baselines.h"
#include "lostplot/calib/calibrator.h"
#include "lostplot/calib/evaluator.h"
#include "lostplot/detector/labels.h"
#include "lostplot/detector/detector_config.h"
#include "lostplot/base/status.h"
#include "lostplot/detector/stream.h"

namespace lostplot::calib {

// The scored windows of several streams, as the online detector sees them.
struct ComparisonWindows {
  std::vector<int> input;           // Index of the stream.
  std::vector<double> t_end_s;
  std::vector<double> speed_mps;    // Mean |v| over the window.
  std::vector<int8_t> label;        // Of the label window ending at t_end.
  std::vector<std::string> fault;   // Active injected fault at t_end, or "".
  std::vector<double> spectral_score;      // (m/s)^2
  std::vector<double> spectral_threshold;  // (m/s)^2, of the window's bin
  std::vector<double> spectral_cutoff_hz;  // Hz, of the window's bin
  std::vector<uint8_t> spectral_flagged;   // The detector's own decision.
  // The window alone (score > threshold), before any debouncing.
  std::vector<uint8_t> spectral_window_flagged;
  std::size_t size() const { return t_end_s.size(); }
};

// Runs the detector of `config` over `stream` and appends its scored
// windows, labelled by `label_options` (unknown when the stream has no
// labels or truth). When `dropouts_s` is not null, also appends the gap
// [t of the sample before, t of the sample], s, of every dropout decision.
// When `progress` is set, it is called with the fraction of the samples
// pushed so far, in [0, 1), before every 65,536th sample from the first.
// When `table` is not null, also appends every scored window's PSD, speed,
// total power and label to it, from the same pass (the rows AppendWindows
// gives for the config's analyzer options; the first call sets the table's
// geometry, later calls must have the same).
// Fails only when no detector can be created from `config`, or when
// `table` holds another geometry.
Status AppendComparisonWindows(
    const VelocityStream& stream, const DetectorConfig& config,
    const LabelOptions& label_options, int input, ComparisonWindows* windows,
    std::vector<std::pair<double, double>>* dropouts_s = nullptr,
    const std::function<void(double fraction)>& progress = {},
    WindowTable* table = nullptr);

// The events of `flagged` over windows grouped by input: the parallel
// vectors hold each input's windows together and in time order. Events are
// found per input (ComputeEventMetrics), then pooled: counts and events
// summed, latency percentiles over every detected event (METHOD.md).
EventMetrics PooledEventMetrics(const std::vector<int>& input,
                                const std::vector<double>& t_end_s,
                                const std::vector<int8_t>& labels,
                                const std::vector<uint8_t>& flagged,
                                const EventOptions& options);

// One window score judged against the window labels: its PR curve (unknown
// labels and NaN scores left out), the F1-optimal point, and the metrics at
// the label-free threshold that `fp_rate` of the healthy-labelled windows
// exceed (the fp-rate columns of `lostplot evaluate`).
struct ScoreEvaluation {
  PrCurve curve;
  double pr_auc = NAN;  // Average precision of the curve.
  BestF1 best;
  // All NaN when no window is labelled healthy. The threshold is in the
  // score's unit; a window is flagged when its score exceeds it.
  double fp_threshold = NAN;
  double fp_precision = NAN, fp_recall = NAN, fp_false_positive_rate = NAN;
};

// Judges `scores` against `labels` (parallel). `fp_rate` in (0, 0.5].
ScoreEvaluation EvaluateScores(const std::vector<double>& scores,
                               const std::vector<int8_t>& labels,
                               double fp_rate);

// The indices of the windows labelled healthy, in order.
std::vector<std::size_t> HealthyRows(const std::vector<int8_t>& labels);

// The score of every row of `table` with one fixed cut-off for all speeds:
// the band power over [cutoff_hz, high_hz], (m/s)^2. 0 <= cutoff_hz <=
// high_hz <= fs / 2.
std::vector<double> FixedCutoffScores(const WindowTable& table,
                                      double cutoff_hz, double high_hz);

// The score of every row of `table`, (m/s)^2, under `config` with its
// per-bin cut-offs re-learned by the label-free `rule` (relative or
// absolute) from the `healthy` rows of `table` (LearnCutoffs with the
// config's bin width and min_bin_windows, other calibrator options at their
// defaults); the rule's parameter is the config's when the config uses
// `rule`, else the rule's default. `*parameter` is set to it, also on
// failure: the tail fraction (relative) or the tail power, (m/s)^2
// (absolute). Fails as LearnCutoffs does (`*scores` then unchanged).
Status LearnedCutoffScores(const WindowTable& table,
                           const std::vector<std::size_t>& healthy,
                           const DetectorConfig& config, CutoffRule rule,
                           double* parameter, std::vector<double>* scores);

// One detector's per-window scores and decisions.
struct DetectorScores {
  std::string name;
  double threshold = 0.0;             // Label-free, from healthy windows.
  std::vector<double> score;          // NaN where not scorable.
  std::vector<uint8_t> flagged;       // score > threshold.
};

// Metrics of one detector on the labelled windows.
struct DetectorSummary {
  std::string name;
  double threshold = 0.0;
  double pr_auc = 0.0;
  BinaryMetrics metrics;
  EventMetrics events;
};

// Per injected fault type: each detector's recall on the faulty windows of
// that fault and its event detection and median latency.
struct FaultBreakdown {
  std::string fault;
  std::int64_t faulty_windows = 0;
  std::vector<double> recall;             // One per detector, in order.
  std::vector<int> events, detected;      // One per detector.
  std::vector<double> median_latency_s;   // NaN where none was detected.
};

// Metrics of each detector over `windows` (events per input, METHOD.md).
std::vector<DetectorSummary> SummarizeDetectors(
    const ComparisonWindows& windows, const std::vector<DetectorScores>& detectors,
    const EventOptions& event_options);

// The by-fault table: one row per distinct non-empty fault name among the
// faulty windows, sorted by name.
std::vector<FaultBreakdown> BreakDownByFault(
    const ComparisonWindows& windows, const std::vector<DetectorScores>& detectors,
    const EventOptions& event_options);

}  // namespace lostplot::calib
