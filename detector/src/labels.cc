#include "lostplot/detector/labels.h"

#include <algorithm>

#include "lostplot/base/number_format.h"

namespace lostplot {

Status LabelOptions::Validate() const {
  if (!(window_s > 0.0 && window_s <= 60.0)) {
    return Status::Invalid("label window_s must be in (0, 60] s, got " +
                           FormatNumber(window_s));
  }
  if (!(error_threshold_mps > 0.0 && error_threshold_mps <= 1e3)) {
    return Status::Invalid(
        "label error_threshold_mps must be in (0, 1000] m/s, got " +
        FormatNumber(error_threshold_mps));
  }
  return Status::Ok();
}

const char* LabelSourceName(LabelSource source) {
  switch (source) {
    case LabelSource::kNone: return "none";
    case LabelSource::kColumn: return "label column";
    case LabelSource::kTruth: return "truth columns";
  }
  return "none";
}

int8_t LabelOfColumn(std::int64_t samples, std::int64_t faulty,
                     std::int64_t unknown) {
  if (samples <= 0) return kLabelUnknown;
  if (2 * faulty > samples) return kLabelFaulty;
  if (2 * unknown > samples) return kLabelUnknown;
  return kLabelHealthy;
}

int8_t LabelOfTruth(double error_sum_mps, std::int64_t known,
                    const LabelOptions& options) {
  if (known <= 0) return kLabelUnknown;
  return error_sum_mps / known > options.error_threshold_mps ? kLabelFaulty
                                                             : kLabelHealthy;
}

double LabelTimeEpsilonS(double rate_hz) {
  return rate_hz > 0.0 ? 0.01 / rate_hz : 0.0;
}

Status RowLabels(const VelocityStream& stream, const LabelOptions& options,
                 const LabelGrid& grid, std::vector<int8_t>* labels,
                 LabelCounts* counts) {
  LOSTPLOT_RETURN_IF_ERROR(options.Validate());
  if (!stream.has_truth()) {
    return Status::Input(stream.source +
                         ": no truth columns (vx_true,vy_true,vz_true) to "
                         "label from");
  }
  LabelCounts found;
  const std::size_t n = stream.size();
  labels->assign(n, kLabelUnknown);
  // Walk the samples tile by tile.
  std::size_t begin = 0;
  while (begin < n) {
    const double tile = grid.Tile(stream.t_s[begin]);
    std::size_t end = begin;
    double sum = 0.0;
    std::int64_t known = 0;
    do {
      const double e = VelocityErrorMps(stream, end);
      if (std::isfinite(e)) {
        sum += e;
        ++known;
      }
      ++end;
    } while (end < n && grid.Tile(stream.t_s[end]) == tile);
    const int8_t label = LabelOfTruth(sum, known, options);
    ++found.windows;
    if (label == kLabelFaulty) ++found.faulty;
    std::fill(labels->begin() + begin, labels->begin() + end, label);
    begin = end;
  }
  if (counts != nullptr) *counts = found;
  return Status::Ok();
}

Status TruthLabels(const VelocityStream& stream, const LabelOptions& options,
                   std::vector<int8_t>* labels) {
  LabelGrid grid;
  grid.origin_s = stream.size() > 0 ? stream.t_s[0] : 0.0;
  grid.window_s = options.window_s;
  grid.epsilon_s = LabelTimeEpsilonS(MedianSampleRateHz(stream.t_s));
  return RowLabels(stream, options, grid, labels, nullptr);
}

WindowLabeler::WindowLabeler(const VelocityStream& stream,
                             const LabelOptions& options)
    : stream_(&stream), options_(options) {
  epsilon_s_ = LabelTimeEpsilonS(MedianSampleRateHz(stream.t_s));
  const std::size_t n = stream.size();
  if (stream.has_label()) {
    source_ = LabelSource::kColumn;
    faulty_prefix_.assign(n + 1, 0);
    unknown_prefix_.assign(n + 1, 0);
    for (std::size_t i = 0; i < n; ++i) {
      faulty_prefix_[i + 1] =
          faulty_prefix_[i] + (stream.label[i] == kLabelFaulty ? 1 : 0);
      unknown_prefix_[i + 1] =
          unknown_prefix_[i] + (stream.label[i] == kLabelUnknown ? 1 : 0);
    }
  } else if (stream.has_truth()) {
    source_ = LabelSource::kTruth;
    // Errors that cannot be computed (a NaN truth) count as unknown samples.
    error_prefix_.assign(n + 1, 0.0);
    unknown_prefix_.assign(n + 1, 0);
    for (std::size_t i = 0; i < n; ++i) {
      const double e = VelocityErrorMps(stream, i);
      const bool finite = std::isfinite(e);
      error_prefix_[i + 1] = error_prefix_[i] + (finite ? e : 0.0);
      unknown_prefix_[i + 1] = unknown_prefix_[i] + (finite ? 0 : 1);
    }
  }
}

int8_t WindowLabeler::LabelEnding(double t_end_s) const {
  if (source_ == LabelSource::kNone) return kLabelUnknown;
  const std::vector<double>& t = stream_->t_s;
  const std::size_t lo = static_cast<std::size_t>(
      std::upper_bound(t.begin(), t.end(),
                       t_end_s - options_.window_s + epsilon_s_) -
      t.begin());
  const std::size_t hi = static_cast<std::size_t>(
      std::upper_bound(t.begin(), t.end(), t_end_s + epsilon_s_) - t.begin());
  if (hi <= lo) return kLabelUnknown;
  const std::int64_t count = static_cast<std::int64_t>(hi - lo);
  const std::int64_t unknown = unknown_prefix_[hi] - unknown_prefix_[lo];
  if (source_ == LabelSource::kColumn) {
    return LabelOfColumn(count, faulty_prefix_[hi] - faulty_prefix_[lo],
                         unknown);
  }
  return LabelOfTruth(error_prefix_[hi] - error_prefix_[lo], count - unknown,
                      options_);
}

LiveWindowLabeler::LiveWindowLabeler(const LabelOptions& options,
                                     LabelSource source, double rate_hz)
    : options_(options),
      source_(source),
      epsilon_s_(LabelTimeEpsilonS(rate_hz)) {}

void LiveWindowLabeler::Add(double t_s, int8_t label, double error_mps) {
  rows_.push_back({t_s, label, error_mps});
  while (rows_.size() > 1 &&
         rows_.front().t_s < t_s - 4.0 * options_.window_s) {
    rows_.pop_front();
  }
}

int8_t LiveWindowLabeler::LabelEnding(double t_end_s) const {
  if (source_ == LabelSource::kNone) return kLabelUnknown;
  const double lo_s = t_end_s - options_.window_s + epsilon_s_;
  const double hi_s = t_end_s + epsilon_s_;
  std::int64_t count = 0, faulty = 0, unknown = 0;
  double sum = 0.0;
  for (const Row& row : rows_) {
    if (!(row.t_s > lo_s && row.t_s <= hi_s)) continue;
    ++count;
    if (source_ == LabelSource::kColumn) {
      if (row.label == kLabelFaulty) ++faulty;
      if (row.label == kLabelUnknown) ++unknown;
    } else if (std::isfinite(row.error_mps)) {
      sum += row.error_mps;
    } else {
      ++unknown;
    }
  }
  if (source_ == LabelSource::kColumn) {
    return LabelOfColumn(count, faulty, unknown);
  }
  return LabelOfTruth(sum, count - unknown, options_);
}

}  // namespace lostplot
