// The data behind `lostplot report`: everything the HTML page draws, built
// from the input streams, the detector config and an optional evaluation
// JSON (`lostplot evaluate --json`), and the page itself.
//
// The page (apps/report/template.html + report.js + Apache ECharts, embedded
// at build time, see apps/report/report_assets.h) reads one JSON document,
// schema 1, with these members:
//   title, tool_version, created_utc, command;
//   config: path, estimator, signal and rule parameters, provenance;
//   calibration: per config bin speed_min_mps, speed_max_mps, cutoff_hz,
//     threshold_m2_s2, healthy_windows, extrapolated, source;
//   psd_map: freq_hz, speed_min_mps, and per class (healthy, faulty) the
//     log10 of the mean window PSD per speed bin (null rows: no window);
//   inputs[]: name, path, summary counts, speed {t, v} and windows
//     {t, score} and threshold {t, v} (min/max decimated), flagged,
//     faulty_labels, faults and dropouts as [t0, t1(, name or peak)]
//     intervals, spectrogram {t, freq_hz, log10_psd (columns x rows),
//     cutoff_hz};
//   pr: available, fp_rate, curves[] {name, recall, precision, pr_auc,
//     best_f1, fp_point, operating_point};
//   table: the Table I rows; evaluation: the headline metrics of the
//     evaluation JSON, or null.
// Every '<' in the JSON is written as \u003c, so the document can sit
// inside a <script> element.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "lostplot/detector/detector_config.h"
#include "lostplot/base/status.h"
#include "lostplot/detector/stream.h"
#include "progress.h"

namespace lostplot::cli {

struct ReportOptions {
  // Title of the page; "" gives "lostplot report: <estimator or config>".
  std::string title;
  // Display columns of the timelines: series with more points than twice
  // this are reduced to the minimum and maximum of each column (peaks
  // kept). Range [10, 1e6].
  int timeline_columns = 3000;
  // Time columns of each spectrogram (maximum PSD per column). [10, 1e5].
  int spectrogram_columns = 600;
  // Frequency rows of each spectrogram at most (maximum over merged bins).
  // Range [8, 4096].
  int spectrogram_rows = 128;
  // Fixed cut-offs of the PR curves when no evaluation JSON gives them, Hz.
  std::vector<double> sweep_hz{4.0, 10.0, 12.0, 25.0, 30.0, 45.0};
  // Tool version and creation time written in the header.
  std::string tool_version;
  std::string created_utc;
  // The command line, for the provenance.
  std::string command;

  Status Validate() const;
};

// One input of the report: a stream (not owned; must outlive the call) and
// the path it was read from.
struct ReportInput {
  const VelocityStream* stream = nullptr;
  std::string path;
};

// Builds the page's JSON from `inputs` scored with `config` (read from
// `config_path`). `evaluation_json` is the text of an evaluation JSON or ""
// (then the Table I rows are computed here), `evaluation_path` its name.
// `progress` (may be null) is advanced by one unit per input.
Status BuildReportJson(const std::vector<ReportInput>& inputs,
                       const DetectorConfig& config,
                       const std::string& config_path,
                       const std::string& evaluation_json,
                       const std::string& evaluation_path,
                       const ReportOptions& options, Progress* progress,
                       std::string* json);

// Whether the charting library was embedded at build time (node_modules
// present when the executable was built).
bool ReportFrontEndAvailable();

// The self-contained page: the template with `json`, the charting library
// and the report script inlined. Unavailable when the library was not
// embedded; the message says how to install it.
Status RenderReportHtml(const std::string& json, std::string* html);

// Reduces the series (t[i], y[i]) (t increasing) to at most two points per
// column of `columns` equal columns over [t.front(), t.back()]: the minimum
// and the maximum of each column, in time order, so that every peak stays
// visible. Series of at most 2 * columns points are copied unchanged.
// Non-finite y values are skipped.
void MinMaxDecimate(const std::vector<double>& t, const std::vector<double>& y,
                    int columns, std::vector<double>* t_out,
                    std::vector<double>* y_out);

// Merges the indices i with mask[i] into intervals [t[i] - width_s, t[i]]
// (t increasing), joining intervals that touch or overlap.
std::vector<std::pair<double, double>> MaskIntervals(
    const std::vector<double>& t, const std::vector<uint8_t>& mask,
    double width_s);

}  // namespace lostplot::cli
