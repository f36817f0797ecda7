// The evaluation JSON: what `lostplot evaluate --json` writes and
// `lostplot report --eval` reads, written and read only here.
//
// Schema version 1 (kEvaluationSchemaVersion), one object:
//   config, inputs[]; windows, positives, unknown_windows, true_positives,
//   false_positives; precision, recall, f1, false_positive_rate, pr_auc;
//   best_f1 {threshold, precision, recall, f1}; events {count, detected,
//   median_latency_s, p90_latency_s}; sweep[] {rule, cutoff_hz, fraction
//   (relative) or power_m2_s2 (absolute), th_f1, pr_auc, precision, recall,
//   f1, th_fp_rate, precision_at_fp_rate, recall_at_fp_rate, note (rows not
//   scored)}; with baselines: baselines[] {name, threshold, pr_auc,
//   precision, recall, f1, false_positive_rate, events {count, detected,
//   median_latency_s, p90_latency_s}}, imu_channel {on, reason, calibration (on only)},
//   baselines_skipped[] {name, reason}, by_fault[] {fault, faulty_windows,
//   detectors[] {name, recall, events, detected, median_latency_s}}.
// Non-finite numbers are null. Version 1 is the document evaluate has
// always written, which carries no version key (issue 15 keeps evaluate's
// output byte for byte): a document without `evaluation_schema` is version
// 1; a later version writes `evaluation_schema` first, and the reader
// refuses versions it does not know.
#pragma once

#include <string>

#include "lostplot/base/status.h"
#include "lostplot/evaluation/evaluation.h"

namespace lostplot::evaluation {

// The schema version this library writes and reads.
inline constexpr int kEvaluationSchemaVersion = 1;

// The document of `evaluation`, with a final newline.
std::string EvaluationJson(const Evaluation& evaluation);

// Reads an evaluation JSON (`text`, read from `path`, which names it in
// messages) into `evaluation`. Members missing or null read as NaN (numbers)
// or zero (counts), so that a document a user wrote by hand with fewer
// members still reads; `present` says which of the optional objects were
// there. Fails (Input) when `text` is not a JSON document, is not an
// evaluation (no pr_auc member), or has another schema version.
struct EvaluationPresence {
  bool sweep = false;    // sweep was an array.
  bool best_f1 = false;  // best_f1 was an object.
  bool events = false;   // events was an object.
};
Status ReadEvaluationJson(const std::string& text, const std::string& path,
                          Evaluation* evaluation,
                          EvaluationPresence* present = nullptr);

}  // namespace lostplot::evaluation
