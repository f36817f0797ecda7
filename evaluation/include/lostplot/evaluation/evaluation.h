// Evaluation of a detector config on labelled streams: what
// `lostplot evaluate` computes and the Python module's lostplot.evaluate
// returns. One entry point, Evaluate: inputs + config + options -> an
// Evaluation value (the config's own decisions, events, the cut-off sweep
// and, when asked, the baselines), from one detector pass per stream.
// evaluation_json.h writes and reads the value as the evaluation JSON.
#pragma once

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "lostplot/calib/comparison.h"
#include "lostplot/calib/evaluator.h"
#include "lostplot/detector/detector_config.h"
#include "lostplot/base/status.h"
#include "lostplot/detector/stream.h"
#include "lostplot/evaluation/cutoff_sweep.h"

namespace lostplot::evaluation {

// Gives input `index` of a list, called `name`, as a stream that stays valid
// while the caller holds it. The CLI reads the file; Python hands over a
// Stream it already holds. Streams are asked for one at a time, in order;
// the healthy runs of the baselines once each, the evaluated inputs once.
using StreamLoader = std::function<Status(
    std::size_t index, const std::string& name,
    std::shared_ptr<const VelocityStream>* stream)>;

// What to evaluate and how.
struct EvaluationRequest {
  // Recorded as "config" and "inputs" in the JSON.
  std::string config_name;
  // The labelled inputs, by name, loaded with `load_input`.
  std::vector<std::string> inputs;
  StreamLoader load_input;
  // Fixed cut-offs of the sweep, Hz (any values: those outside [0, fs/2]
  // give a row that says so).
  std::vector<double> sweep_hz{4.0, 10.0, 12.0, 25.0, 30.0, 45.0};
  // Also score the baselines, learned on `healthy` (loaded with
  // `load_healthy`); when `healthy` is empty, on the config's calibration
  // inputs by path (they must exist).
  bool baselines = false;
  std::vector<std::string> healthy;
  StreamLoader load_healthy;
};

// The baselines beside the spectral detector on the same windows
// (`evaluate --baselines`).
struct BaselineEvaluation {
  // One summary per detector scored, in order: spectral, the baselines the
  // inputs can feed, spectral_or_nis, then the IMU channel's rows.
  std::vector<calib::DetectorSummary> summaries;
  // Whether the IMU channel's rows (imu, spectral_imu, nis_imu) were scored;
  // when not, why (an input without the IMU columns).
  bool imu_on = false;
  std::string imu_reason;
  // With the channel on: which calibration its rows used, "the config's imu
  // block (...)" or "calibrated on the healthy runs at the defaults (...)".
  std::string imu_calibration;
  // The baselines left out, (name, reason), in calib::kAllBaselines order.
  std::vector<std::pair<std::string, std::string>> skipped;
  // The by-fault table; each row has one entry per summary, in order.
  std::vector<calib::FaultBreakdown> by_fault;
};

// The result of Evaluate.
struct Evaluation {
  std::string config_name;
  std::vector<std::string> inputs;
  // The config's own decisions (after any debouncing) on the labelled
  // windows; unknown windows are left out and counted.
  calib::BinaryMetrics metrics;
  std::int64_t unknown_windows = 0;
  // The config's score judged against the labels: PR-AUC (sklearn's
  // average_precision_score), the F1-optimal point, the PR curve.
  double pr_auc = NAN;
  calib::BestF1 best_f1;
  calib::PrCurve pr_curve;
  // Events per input, pooled (calib::PooledEventMetrics).
  calib::EventMetrics events;
  // The config's fp_rate, the label-free threshold of the sweep's fp-rate
  // columns.
  double fp_rate = NAN;
  // The cut-off sweep (cutoff_sweep.h).
  std::vector<SweepRow> sweep;
  // Set when the request asked for the baselines.
  std::optional<BaselineEvaluation> baselines;
};

// Scores `config` on the labelled inputs of `request`. Fails (Input) when an
// input has neither labels nor truth, when its rate does not fit the config,
// or when no window is labelled; with baselines, when the healthy runs are
// missing or unreadable. Each input is loaded once and analysed in one
// detector pass (decisions and PSDs together).
Status Evaluate(const EvaluationRequest& request, const DetectorConfig& config,
                Evaluation* evaluation);

// The PR curve of the config's score as CSV: threshold,precision,recall
// (the last point, recall 0, has no threshold). What --pr-curve writes.
std::string PrCurveCsv(const calib::PrCurve& curve);

}  // namespace lostplot::evaluation
