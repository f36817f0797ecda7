#include "lostplot/calib/evaluator.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

#include "lostplot/detector/stream.h"

namespace lostplot::calib {
namespace {

constexpr double kNan = std::numeric_limits<double>::quiet_NaN();

double Ratio(double a, double b) { return b > 0.0 ? a / b : 0.0; }

}  // namespace

BinaryMetrics ComputeBinaryMetrics(const std::vector<int8_t>& labels,
                                   const std::vector<uint8_t>& flagged) {
  BinaryMetrics m;
  const std::size_t n = std::min(labels.size(), flagged.size());
  for (std::size_t i = 0; i < n; ++i) {
    if (labels[i] == kLabelFaulty) {
      ++m.positives;
      if (flagged[i]) ++m.true_positives; else ++m.false_negatives;
    } else if (labels[i] == kLabelHealthy) {
      if (flagged[i]) ++m.false_positives; else ++m.true_negatives;
    } else {
      continue;
    }
    ++m.windows;
  }
  const double tp = static_cast<double>(m.true_positives);
  m.precision = Ratio(tp, tp + m.false_positives);
  m.recall = Ratio(tp, static_cast<double>(m.positives));
  m.f1 = Ratio(2.0 * m.precision * m.recall, m.precision + m.recall);
  m.false_positive_rate = Ratio(static_cast<double>(m.false_positives),
                                static_cast<double>(m.false_positives +
                                                    m.true_negatives));
  return m;
}

PrCurve PrecisionRecallCurve(const std::vector<double>& scores,
                             const std::vector<int8_t>& labels) {
  // The labelled windows, by decreasing score.
  std::vector<std::pair<double, int>> items;
  const std::size_t n = std::min(scores.size(), labels.size());
  for (std::size_t i = 0; i < n; ++i) {
    if (std::isnan(scores[i])) continue;
    if (labels[i] == kLabelFaulty) items.push_back({scores[i], 1});
    else if (labels[i] == kLabelHealthy) items.push_back({scores[i], 0});
  }
  std::stable_sort(items.begin(), items.end(),
                   [](const auto& a, const auto& b) { return a.first > b.first; });
  // One point per distinct score: windows with score >= it are flagged.
  std::vector<double> thresholds, tps, fps;
  double tp = 0.0;
  for (std::size_t i = 0; i < items.size(); ++i) {
    tp += items[i].second;
    if (i + 1 == items.size() || items[i + 1].first != items[i].first) {
      thresholds.push_back(items[i].first);
      tps.push_back(tp);
      fps.push_back(static_cast<double>(i + 1) - tp);
    }
  }
  PrCurve curve;
  const std::size_t k = thresholds.size();
  const double positives = k ? tps.back() : 0.0;
  curve.threshold.resize(k);
  curve.precision.resize(k + 1);
  curve.recall.resize(k + 1);
  // Reverse so that the threshold increases and the recall decreases.
  for (std::size_t j = 0; j < k; ++j) {
    const std::size_t i = k - 1 - j;
    curve.threshold[j] = thresholds[i];
    curve.precision[j] = Ratio(tps[i], tps[i] + fps[i]);
    curve.recall[j] = positives > 0.0 ? tps[i] / positives : 1.0;
  }
  curve.precision[k] = 1.0;
  curve.recall[k] = 0.0;
  return curve;
}

double AveragePrecision(const PrCurve& curve) {
  if (curve.threshold.empty()) return kNan;
  // -sum(diff(recall) * precision[:-1]) in sklearn's order.
  double sum = 0.0;
  for (std::size_t i = 0; i + 1 < curve.recall.size(); ++i) {
    sum += (curve.recall[i] - curve.recall[i + 1]) * curve.precision[i];
  }
  // With no positive every recall is 1 and the sum is precision at the
  // lowest threshold, 0; return +0 where sklearn returns -0.0.
  return sum == 0.0 ? 0.0 : sum;
}

double AveragePrecision(const std::vector<double>& scores,
                        const std::vector<int8_t>& labels) {
  return AveragePrecision(PrecisionRecallCurve(scores, labels));
}

BestF1 BestF1Point(const PrCurve& curve) {
  BestF1 best;
  best.threshold = kNan;
  for (std::size_t i = 0; i < curve.threshold.size(); ++i) {
    const double p = curve.precision[i], r = curve.recall[i];
    const double f1 = Ratio(2.0 * p * r, p + r);
    // ">=" so that ties go to the highest threshold (the curve increases).
    if (f1 > 0.0 && f1 >= best.f1) {
      best.threshold = curve.threshold[i];
      best.precision = p;
      best.recall = r;
      best.f1 = f1;
    }
  }
  return best;
}

double Percentile(std::vector<double> values, double p) {
  if (values.empty()) return kNan;
  std::sort(values.begin(), values.end());
  const double position = p / 100.0 * (values.size() - 1);
  const std::size_t below = static_cast<std::size_t>(std::floor(position));
  const std::size_t above = std::min(below + 1, values.size() - 1);
  const double w = position - below;
  return values[below] + w * (values[above] - values[below]);
}

EventMetrics ComputeEventMetrics(const std::vector<double>& t_end_s,
                                 const std::vector<int8_t>& labels,
                                 const std::vector<uint8_t>& flagged,
                                 const EventOptions& options) {
  EventMetrics out;
  const std::size_t n = std::min({t_end_s.size(), labels.size(), flagged.size()});
  const double max_step = options.max_step_factor * options.label_window_s;
  // Runs of consecutive faulty windows.
  std::size_t i = 0;
  while (i < n) {
    if (labels[i] != kLabelFaulty) {
      ++i;
      continue;
    }
    std::size_t j = i;
    while (j + 1 < n && labels[j + 1] == kLabelFaulty &&
           t_end_s[j + 1] - t_end_s[j] <= max_step) {
      ++j;
    }
    Event event;
    event.onset_s = t_end_s[i] - options.label_window_s;
    event.end_s = t_end_s[j];
    out.events.push_back(event);
    i = j + 1;
  }
  // The first flag in (onset, end + grace]; windows are in time order. The
  // window ending exactly at the onset judged the healthy label window
  // before it, so it does not count.
  std::vector<double> latencies;
  std::size_t cursor = 0;
  const double epsilon = 1e-6 * options.label_window_s;
  for (Event& event : out.events) {
    while (cursor < n && t_end_s[cursor] <= event.onset_s + epsilon) ++cursor;
    for (std::size_t k = cursor;
         k < n && t_end_s[k] <= event.end_s + options.grace_s; ++k) {
      if (flagged[k]) {
        event.detected = true;
        event.latency_s = t_end_s[k] - event.onset_s;
        latencies.push_back(event.latency_s);
        break;
      }
    }
  }
  out.count = static_cast<int>(out.events.size());
  out.detected = static_cast<int>(latencies.size());
  out.median_latency_s = Percentile(latencies, 50.0);
  out.p90_latency_s = Percentile(latencies, 90.0);
  return out;
}

}  // namespace lostplot::calib
