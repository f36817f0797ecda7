#include "lostplot/calib/comparison.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <memory>

#include "lostplot/detector/detector.h"

namespace lostplot::calib {
namespace {

// [begin, end) of each input's windows (windows are grouped by input).
std::vector<std::pair<std::size_t, std::size_t>> InputRanges(
    const ComparisonWindows& windows) {
  std::vector<std::pair<std::size_t, std::size_t>> ranges;
  std::size_t begin = 0;
  for (std::size_t w = 1; w <= windows.size(); ++w) {
    if (w == windows.size() || windows.input[w] != windows.input[begin]) {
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

Status AppendComparisonWindows(const VelocityStream& stream,
                               const DetectorConfig& config,
                               const LabelOptions& label_options, int input,
                               ComparisonWindows* windows) {
  std::unique_ptr<Detector> detector;
  Status status = Detector::Create(config, &detector);
  if (!status.ok()) return status;
  const WindowLabeler labeler(stream, label_options);
  for (std::size_t n = 0; n < stream.size(); ++n) {
    if (detector->Push(stream.t_s[n], stream.vx_mps[n], stream.vy_mps[n],
                       stream.vz_mps[n]) != Detector::PushResult::kDecision) {
      continue;
    }
    const Decision& d = detector->decision();
    if (!d.scored()) continue;
    windows->input.push_back(input);
    windows->t_end_s.push_back(d.t_end_s);
    windows->label.push_back(labeler.LabelEnding(d.t_end_s));
    windows->fault.push_back(stream.has_fault() ? stream.fault[n] : "");
    windows->spectral_score.push_back(d.score_m2_s2);
    windows->spectral_threshold.push_back(d.threshold_m2_s2);
    windows->spectral_flagged.push_back(d.flagged ? 1 : 0);
  }
  return Status::Ok();
}

std::vector<DetectorSummary> SummarizeDetectors(
    const ComparisonWindows& windows, const std::vector<DetectorScores>& detectors,
    const EventOptions& event_options) {
  std::vector<DetectorSummary> summaries;
  const auto ranges = InputRanges(windows);
  for (const DetectorScores& d : detectors) {
    DetectorSummary s;
    s.name = d.name;
    s.threshold = d.threshold;
    s.pr_auc = AveragePrecision(d.score, windows.label);
    s.metrics = ComputeBinaryMetrics(windows.label, d.flagged);
    std::vector<double> latencies;
    for (const auto& [begin, end] : ranges) {
      const EventMetrics e = ComputeEventMetrics(
          Slice(windows.t_end_s, begin, end), Slice(windows.label, begin, end),
          Slice(d.flagged, begin, end), event_options);
      s.events.count += e.count;
      s.events.detected += e.detected;
      for (const Event& event : e.events) {
        s.events.events.push_back(event);
        if (event.detected) latencies.push_back(event.latency_s);
      }
    }
    s.events.median_latency_s = Percentile(latencies, 50.0);
    s.events.p90_latency_s = Percentile(latencies, 90.0);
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
  const auto ranges = InputRanges(windows);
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
