#include "lostplot/evaluation/cutoff_sweep.h"

#include <cstddef>

namespace lostplot::evaluation {

std::vector<SweepRow> CutoffSweep(const calib::WindowTable& table,
                                  const DetectorConfig& config,
                                  const std::vector<double>& fixed_cutoffs_hz) {
  const std::vector<int8_t>& labels = table.label;
  const double nyquist_hz = config.signal.sample_rate_hz / 2.0;
  std::vector<SweepRow> rows;
  // Fixed cut-offs, one for every speed.
  for (double f : fixed_cutoffs_hz) {
    SweepRow row;
    row.rule = "fixed";
    row.cutoff_hz = f;
    if (!(f >= 0.0 && f <= nyquist_hz)) {
      row.ok = false;
      row.note = "above fs/2";
    } else {
      row.score = calib::EvaluateScores(
          calib::FixedCutoffScores(table, f, nyquist_hz), labels,
          config.fp_rate);
    }
    rows.push_back(std::move(row));
  }
  // The two label-free rules, re-learned from the healthy rows.
  const std::vector<std::size_t> healthy = calib::HealthyRows(labels);
  for (CutoffRule rule : {CutoffRule::kRelative, CutoffRule::kAbsolute}) {
    SweepRow row;
    row.rule = CutoffRuleName(rule);
    std::vector<double> scores;
    const Status status = calib::LearnedCutoffScores(
        table, healthy, config, rule, &row.parameter, &scores);
    if (!status.ok()) {
      row.ok = false;
      row.note = status.message();
    } else {
      row.score = calib::EvaluateScores(scores, labels, config.fp_rate);
    }
    rows.push_back(std::move(row));
  }
  return rows;
}

}  // namespace lostplot::evaluation
