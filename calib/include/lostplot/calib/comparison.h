// The spectral detector beside the baselines (baselines.h) on the same
// windows: window metrics, events and a by-fault breakdown (issue 7).
#pragma once

#include <string>
#include <vector>

#include "lostplot/calib/baselines.h"
#include "lostplot/calib/evaluator.h"
#include "lostplot/calib/labels.h"
#include "lostplot/detector/detector_config.h"
#include "lostplot/detector/status.h"
#include "lostplot/detector/stream.h"

namespace lostplot::calib {

// The scored windows of several streams, as the online detector sees them.
struct ComparisonWindows {
  std::vector<int> input;           // Index of the stream.
  std::vector<double> t_end_s;
  std::vector<int8_t> label;        // Of the label window ending at t_end.
  std::vector<std::string> fault;   // Active injected fault at t_end, or "".
  std::vector<double> spectral_score;      // (m/s)^2
  std::vector<double> spectral_threshold;  // (m/s)^2, of the window's bin
  std::vector<uint8_t> spectral_flagged;   // The detector's own decision.
  std::size_t size() const { return t_end_s.size(); }
};

// Runs the detector of `config` over `stream` and appends its scored
// windows, labelled by `label_options` (unknown when the stream has no
// labels or truth).
Status AppendComparisonWindows(const VelocityStream& stream,
                               const DetectorConfig& config,
                               const LabelOptions& label_options, int input,
                               ComparisonWindows* windows);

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
