// Internal: the report model, one value per view of the page, and the
// builder of each (report.h's BuildReportJson writes them in order).
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include "lostplot/calib/calibrator.h"
#include "lostplot/calib/comparison.h"
#include "lostplot/detector/detector_config.h"
#include "lostplot/base/status.h"
#include "lostplot/evaluation/evaluation.h"
#include "lostplot/evaluation/evaluation_json.h"
#include "lostplot/evaluation/report.h"

namespace lostplot::evaluation::report {

using Intervals = std::vector<std::pair<double, double>>;

inline constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// Percentile (0..100) of the finite values, NaN when there is none.
double FinitePercentile(const std::vector<double>& values, double p);

// The file name of `path` (after its last '/').
std::string BaseName(const std::string& path);

// log10 of a power, floored at 1e-30.
inline double Log10Floor(double x) { return std::log10(std::max(x, 1e-30)); }

// What one input contributes to the page.
struct InputView {
  std::string path, name, label_source;
  std::int64_t samples = 0, windows = 0, flagged_windows = 0;
  double rate_hz = 0.0, t_start_s = 0.0, t_end_s = 0.0;
  std::vector<double> speed_t, speed_v;
  std::vector<double> score_t, score_v, threshold_t, threshold_v;
  // The IMU channel's residual score on the timeline (issue 16), when the
  // config has the imu block and the input the columns: each window's IMU
  // score / its bin's median / the IMU threshold (> 1: the IMU channel
  // alone flags), decimated; NaN where the channel cannot score.
  bool imu_on = false;
  std::vector<double> imu_t, imu_ratio;
  double score_axis_min = kNaN;
  Intervals flagged, faulty_labels, dropouts;
  std::vector<double> flagged_peak;
  std::vector<std::pair<Intervals::value_type, std::string>> faults;
  // Spectrogram: columns x rows, log10 PSD (NaN: no window in the column).
  std::vector<double> spec_t, spec_freq_hz, spec_log10, spec_cutoff_hz;
};

// Every input analysed: the views of the inputs and, over all of them,
// the window table (PSDs and labels, one detector pass per input) with the
// detector's scores and window-alone flags per table row.
struct AnalysedInputs {
  std::vector<InputView> views;
  calib::WindowTable table;
  std::vector<double> scores;
  std::vector<uint8_t> window_flagged;
  bool any_label_source = false;  // Some input has labels or truth.
  std::int64_t labelled = 0;      // Windows labelled healthy or faulty.
};

// The inputs view: each input's timelines, intervals and spectrogram.
Status AnalyseInputs(const std::vector<ReportInput>& inputs,
                     const DetectorConfig& config,
                     const std::string& config_path,
                     const ReportOptions& options,
                     const ReportProgress& progress, AnalysedInputs* out);

// The PSD maps view: mean PSD per speed bin of the healthy and the faulty
// windows (without any label source, every window counts as healthy).
struct PsdMapView {
  double bin_width_mps = 0.0;
  int speed_bins = 0, freq_bins = 0;
  double freq_bin_width_hz = 0.0;
  bool has_labels = false;
  // speed_bins x freq_bins sums of PSD, and window counts per speed bin.
  std::vector<double> sum_healthy, sum_faulty;
  std::vector<std::int64_t> count_healthy, count_faulty;
  // log10 of every populated cell of both maps (for the colour range).
  std::vector<double> all_cells;
};
PsdMapView BuildPsdMap(const AnalysedInputs& analysed,
                       const DetectorConfig& config);

// One PR curve of the page, with its marked points (the F1-optimal one
// and the one at the fp-rate threshold, as `lostplot evaluate` has them).
struct Curve {
  std::string name;
  std::string rule;         // "config", "fixed", "relative", "absolute".
  double cutoff_hz = kNaN;  // Fixed curves only.
  bool primary = false;
  calib::ScoreEvaluation eval;
  // The config's own flags (primary curve only).
  bool has_operating_point = false;
  double op_precision = kNaN, op_recall = kNaN, op_threshold = kNaN;
};

// The PR curves view: the config's rule, then the cut-off sweep (the
// evaluation's fixed cut-offs when it has a sweep, else options.sweep_hz),
// one curve per row that could be scored; empty without labelled windows.
std::vector<Curve> BuildCurves(const AnalysedInputs& analysed,
                               const DetectorConfig& config,
                               const Evaluation* evaluation,
                               const EvaluationPresence& present,
                               const ReportOptions& options);

// The rows of the Table I summary.
struct TableRow {
  std::string rule;
  double cutoff_hz = kNaN;
  double threshold = kNaN, pr_auc = kNaN, precision = kNaN, recall = kNaN;
  bool label_free = false;
};

// The Table I view: from the evaluation when given, else from the curves.
struct TableView {
  std::string source;
  std::vector<TableRow> rows;
};
TableView BuildTable(const std::vector<Curve>& curves,
                     const Evaluation* evaluation,
                     const std::string& evaluation_path, double fp_rate);

}  // namespace lostplot::evaluation::report
