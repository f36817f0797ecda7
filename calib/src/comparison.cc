#include "lostplot/calib/comparison.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <memory>

#include "lostplot/detector/band_metrics.h"
#include "lostplot/detector/detector.h"

namespace lostplot::calib {
namespace {

// [begin, end) of each input's windows (windows are grouped by input).
std::vector<std::pair<std::size_t, std::size_t>> InputRanges(
    const std::vector<int>& input) {
  std::vector<std::pair<std::size_t, std::size_t>> ranges;
  std::size_t begin = 0;
  for (std::size_t w = 1; w <= input.size(); ++w) {
    if (w == input.size() || input[w] != input[begin]) {
      ranges.emplace_back(begin, w);
      begin = w;
    }
  }
  return ranges;
}

template <typename T>
std::vector<T> Slice(const std::vector<T>& v, std::size_t begin,
                     std::size_t end) {
  return std::vector<T>(v.begin() + begin, v.begin() + end);
}

}  // namespace

Status AppendComparisonWindows(
    const VelocityStream& stream, const DetectorConfig& config,
    const LabelOptions& label_options, int input, ComparisonWindows* windows,
    std::vector<std::pair<double, double>>* dropouts_s,
    const std::function<void(double fraction)>& progress, WindowTable* table) {
  std::unique_ptr<Detector> detector;
  Status status = Detector::Create(config, &detector);
  if (!status.ok()) return status;
  const WelchGeometry& geometry = detector->analyzer().geometry();
  if (table && table->bins == 0) {
    table->sample_rate_hz = config.signal.sample_rate_hz;
    table->bins = geometry.bins;
    table->bin_width_hz = geometry.bin_width_hz;
  } else if (table && (table->bins != geometry.bins ||
                       table->bin_width_hz != geometry.bin_width_hz)) {
    return Status::Invalid(stream.source +
                           ": analysed with a different PSD geometry");
  }
  const WindowLabeler labeler(stream, label_options);
  const std::size_t n_samples = stream.size();
  for (std::size_t n = 0; n < n_samples; ++n) {
    if (progress && (n & 0xffff) == 0) {
      progress(static_cast<double>(n) / n_samples);
    }
    if (detector->Push(stream.t_s[n], stream.vx_mps[n], stream.vy_mps[n],
                       stream.vz_mps[n]) != Detector::PushResult::kDecision) {
      continue;
    }
    const Decision& d = detector->decision();
    // The gap a dropout decision reports: the samples on either side.
    if (dropouts_s && d.status == DecisionStatus::kDropout && n > 0) {
      dropouts_s->push_back({stream.t_s[n - 1], stream.t_s[n]});
    }
    if (!d.scored()) continue;
    windows->input.push_back(input);
    windows->t_end_s.push_back(d.t_end_s);
    windows->speed_mps.push_back(d.speed_mps);
    windows->label.push_back(labeler.LabelEnding(d.t_end_s));
    windows->fault.push_back(stream.has_fault() ? stream.fault[n] : "");
    windows->spectral_score.push_back(d.score_m2_s2);
    windows->spectral_threshold.push_back(d.threshold_m2_s2);
    windows->spectral_cutoff_hz.push_back(d.cutoff_hz);
    windows->spectral_flagged.push_back(d.flagged ? 1 : 0);
    windows->spectral_window_flagged.push_back(d.window_flagged ? 1 : 0);
    if (!table) continue;
    // The PSD row of the same window (the analyzer's, valid until the next
    // Push).
    const WindowResult& r = detector->analyzer().result();
    table->t_end_s.push_back(r.t_end_s);
    table->speed_mps.push_back(r.speed_mps);
    table->total_power_m2_s2.push_back(r.total_power);
    table->label.push_back(windows->label.back());
    table->input.push_back(input);
    table->psd.insert(table->psd.end(), r.psd, r.psd + r.bins);
  }
  return Status::Ok();
}

EventMetrics PooledEventMetrics(const std::vector<int>& input,
                                const std::vector<double>& t_end_s,
                                const std::vector<int8_t>& labels,
                                const std::vector<uint8_t>& flagged,
                                const EventOptions& options) {
  EventMetrics pooled;
  std::vector<double> latencies;
  for (const auto& [begin, end] : InputRanges(input)) {
    const EventMetrics e = ComputeEventMetrics(
        Slice(t_end_s, begin, end), Slice(labels, begin, end),
        Slice(flagged, begin, end), options);
    pooled.count += e.count;
    pooled.detected += e.detected;
    for (const Event& event : e.events) {
      pooled.events.push_back(event);
      if (event.detected) latencies.push_back(event.latency_s);
    }
  }
  pooled.median_latency_s = Percentile(latencies, 50.0);
  pooled.p90_latency_s = Percentile(latencies, 90.0);
  return pooled;
}

ScoreEvaluation EvaluateScores(const std::vector<double>& scores,
                               const std::vector<int8_t>& labels,
                               double fp_rate) {
  ScoreEvaluation e;
  e.curve = PrecisionRecallCurve(scores, labels);
  e.pr_auc = AveragePrecision(e.curve);
  e.best = BestF1Point(e.curve);
  // The label-free point: fp_rate of the healthy windows exceed it.
  std::vector<double> healthy;
  for (std::size_t i = 0; i < scores.size(); ++i) {
    if (labels[i] == kLabelHealthy) healthy.push_back(scores[i]);
  }
  if (healthy.empty()) return e;
  e.fp_threshold = ExceedanceThreshold(healthy, fp_rate);
  std::vector<uint8_t> flagged(scores.size());
  for (std::size_t i = 0; i < scores.size(); ++i) {
    flagged[i] = scores[i] > e.fp_threshold ? 1 : 0;
  }
  const BinaryMetrics m = ComputeBinaryMetrics(labels, flagged);
  e.fp_precision = m.precision;
  e.fp_recall = m.recall;
  e.fp_false_positive_rate = m.false_positive_rate;
  return e;
}

std::vector<std::size_t> HealthyRows(const std::vector<int8_t>& labels) {
  std::vector<std::size_t> rows;
  for (std::size_t w = 0; w < labels.size(); ++w) {
    if (labels[w] == kLabelHealthy) rows.push_back(w);
  }
  return rows;
}

std::vector<double> FixedCutoffScores(const WindowTable& table,
                                      double cutoff_hz, double high_hz) {
  std::vector<double> scores(table.size());
  for (std::size_t w = 0; w < table.size(); ++w) {
    scores[w] = BandPower(table.Psd(w), table.bins, table.bin_width_hz,
                          cutoff_hz, high_hz);
  }
  return scores;
}

Status LearnedCutoffScores(const WindowTable& table,
                           const std::vector<std::size_t>& healthy,
                           const DetectorConfig& config, CutoffRule rule,
                           double* parameter, std::vector<double>* scores) {
  CalibratorOptions options;
  options.bin_width_mps = config.bin_width_mps;
  options.min_bin_windows = config.min_bin_windows;
  options.cutoff.rule = rule;
  if (config.cutoff.rule == rule) options.cutoff = config.cutoff;
  *parameter = rule == CutoffRule::kRelative ? options.cutoff.fraction
                                             : options.cutoff.power_m2_s2;
  DetectorConfig learned = config;
  CalibrationSummary unused;
  const Status status =
      LearnCutoffs(table, healthy, options, &learned, &unused);
  if (!status.ok()) return status;
  ScoreWindows(table, learned, scores, nullptr);
  return Status::Ok();
}

std::vector<DetectorSummary> SummarizeDetectors(
    const ComparisonWindows& windows, const std::vector<DetectorScores>& detectors,
    const EventOptions& event_options) {
  std::vector<DetectorSummary> summaries;
  for (const DetectorScores& d : detectors) {
    DetectorSummary s;
    s.name = d.name;
    s.threshold = d.threshold;
    s.pr_auc = AveragePrecision(d.score, windows.label);
    s.metrics = ComputeBinaryMetrics(windows.label, d.flagged);
    s.events = PooledEventMetrics(windows.input, windows.t_end_s, windows.label,
                                  d.flagged, event_options);
    summaries.push_back(std::move(s));
  }
  return summaries;
}

std::vector<FaultBreakdown> BreakDownByFault(
    const ComparisonWindows& windows, const std::vector<DetectorScores>& detectors,
    const EventOptions& event_options) {
  const std::size_t n_detectors = detectors.size();
  std::map<std::string, FaultBreakdown> rows;
  auto row_of = [&](const std::string& fault) -> FaultBreakdown& {
    FaultBreakdown& row = rows[fault];
    if (row.recall.empty()) {
      row.fault = fault;
      row.recall.assign(n_detectors, 0.0);
      row.events.assign(n_detectors, 0);
      row.detected.assign(n_detectors, 0);
      row.median_latency_s.assign(n_detectors, NAN);
    }
    return row;
  };
  // Window recall: flagged faulty windows of each fault.
  std::map<std::string, std::vector<std::int64_t>> hits;
  for (std::size_t w = 0; w < windows.size(); ++w) {
    if (windows.label[w] != kLabelFaulty || windows.fault[w].empty()) continue;
    FaultBreakdown& row = row_of(windows.fault[w]);
    ++row.faulty_windows;
    auto& h = hits[row.fault];
    h.resize(n_detectors, 0);
    for (std::size_t d = 0; d < n_detectors; ++d) h[d] += detectors[d].flagged[w];
  }
  for (auto& [fault, row] : rows) {
    for (std::size_t d = 0; d < n_detectors; ++d) {
      row.recall[d] = row.faulty_windows > 0
                          ? static_cast<double>(hits[fault][d]) / row.faulty_windows
                          : 0.0;
    }
  }
  // Events: each event takes the fault of its first faulty window.
  const auto ranges = InputRanges(windows.input);
  std::map<std::string, std::vector<std::vector<double>>> latencies;
  for (std::size_t d = 0; d < n_detectors; ++d) {
    for (const auto& [begin, end] : ranges) {
      const EventMetrics e = ComputeEventMetrics(
          Slice(windows.t_end_s, begin, end), Slice(windows.label, begin, end),
          Slice(detectors[d].flagged, begin, end), event_options);
      for (const Event& event : e.events) {
        // The first faulty window ends one label window after the onset.
        const double first_t_end = event.onset_s + event_options.label_window_s;
        std::string fault;
        for (std::size_t w = begin; w < end; ++w) {
          if (std::fabs(windows.t_end_s[w] - first_t_end) < 1e-6) {
            fault = windows.fault[w];
            break;
          }
        }
        if (fault.empty()) continue;
        FaultBreakdown& row = row_of(fault);
        ++row.events[d];
        auto& l = latencies[fault];
        l.resize(n_detectors);
        if (event.detected) {
          ++row.detected[d];
          l[d].push_back(event.latency_s);
        }
      }
    }
  }
  std::vector<FaultBreakdown> out;
  for (auto& [fault, row] : rows) {
    auto it = latencies.find(fault);
    for (std::size_t d = 0; d < n_detectors && it != latencies.end(); ++d) {
      if (d < it->second.size()) {
        row.median_latency_s[d] = Percentile(it->second[d], 50.0);
      }
    }
    out.push_back(std::move(row));
  }
  return out;
}

}  // namespace lostplot::calib
