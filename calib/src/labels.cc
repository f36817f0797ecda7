#include "lostplot/calib/labels.h"

#include <algorithm>
#include <cmath>

#include "lostplot/base/number_format.h"

namespace lostplot::calib {
namespace {

double ErrorNorm(const VelocityStream& s, std::size_t i) {
  const double dx = s.vx_mps[i] - s.vx_true_mps[i];
  const double dy = s.vy_mps[i] - s.vy_true_mps[i];
  const double dz = s.vz_mps[i] - s.vz_true_mps[i];
  return std::sqrt(dx * dx + dy * dy + dz * dz);
}

// 1 % of the stream's median sample period (0 without two samples).
double TimeEpsilon(const std::vector<double>& t_s) {
  const double rate_hz = MedianSampleRateHz(t_s);
  return rate_hz > 0.0 ? 0.01 / rate_hz : 0.0;
}

}  // namespace

Status LabelOptions::Validate() const {
  if (!(window_s > 0.0 && window_s <= 60.0)) {
    return Status::Invalid("label window must be in (0, 60] s, got " +
                           FormatNumber(window_s));
  }
  if (!(error_threshold_mps > 0.0 && error_threshold_mps <= 1e3)) {
    return Status::Invalid("label error threshold must be in (0, 1000] m/s, got " +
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

WindowLabeler::WindowLabeler(const VelocityStream& stream,
                             const LabelOptions& options)
    : stream_(&stream), options_(options) {
  epsilon_s_ = TimeEpsilon(stream.t_s);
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
      const double e = ErrorNorm(stream, i);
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
    const std::int64_t faulty = faulty_prefix_[hi] - faulty_prefix_[lo];
    if (2 * faulty > count) return kLabelFaulty;
    if (2 * unknown > count) return kLabelUnknown;
    return kLabelHealthy;
  }
  const std::int64_t known = count - unknown;
  if (known <= 0) return kLabelUnknown;
  const double mean = (error_prefix_[hi] - error_prefix_[lo]) / known;
  return mean > options_.error_threshold_mps ? kLabelFaulty : kLabelHealthy;
}

Status TruthLabels(const VelocityStream& stream, const LabelOptions& options,
                   std::vector<int8_t>* labels) {
  Status status = options.Validate();
  if (!status.ok()) return status;
  if (!stream.has_truth()) {
    return Status::Input(stream.source +
                         ": no truth columns (vx_true,vy_true,vz_true) to "
                         "label from");
  }
  const std::size_t n = stream.size();
  labels->assign(n, kLabelUnknown);
  if (n == 0) return Status::Ok();
  const double t0 = stream.t_s[0];
  const double epsilon = TimeEpsilon(stream.t_s);
  // Walk the samples window by window on the grid t0 + k W.
  std::size_t begin = 0;
  while (begin < n) {
    const double k = std::floor((stream.t_s[begin] - t0 + epsilon) /
                                options.window_s);
    const double window_end = t0 + (k + 1) * options.window_s - epsilon;
    std::size_t end = begin;
    double sum = 0.0;
    std::int64_t known = 0;
    while (end < n && stream.t_s[end] < window_end) {
      const double e = ErrorNorm(stream, end);
      if (std::isfinite(e)) {
        sum += e;
        ++known;
      }
      ++end;
    }
    if (end == begin) end = begin + 1;  // Never stall on rounding.
    const int8_t label =
        known == 0 ? kLabelUnknown
                   : (sum / known > options.error_threshold_mps ? kLabelFaulty
                                                                : kLabelHealthy);
    std::fill(labels->begin() + begin, labels->begin() + end, label);
    begin = end;
  }
  return Status::Ok();
}

namespace {

// Linear interpolation of one stream at increasing times, with a cursor.
class Interpolator {
 public:
  explicit Interpolator(const VelocityStream& s) : s_(s) {
    const double rate_hz = MedianSampleRateHz(s.t_s);
    max_gap_s_ = rate_hz > 0.0 ? 2.5 / rate_hz : 0.0;
  }
  // False when `t` is outside the stream or inside a gap.
  bool At(double t, double v[3]) {
    const std::vector<double>& ts = s_.t_s;
    if (ts.size() < 2 || t < ts.front() || t > ts.back()) return false;
    while (cursor_ + 1 < ts.size() && ts[cursor_ + 1] < t) ++cursor_;
    const std::size_t a = cursor_, b = std::min(cursor_ + 1, ts.size() - 1);
    const double span = ts[b] - ts[a];
    if (span > max_gap_s_) return false;
    const double w = span > 0.0 ? (t - ts[a]) / span : 0.0;
    v[0] = s_.vx_mps[a] + w * (s_.vx_mps[b] - s_.vx_mps[a]);
    v[1] = s_.vy_mps[a] + w * (s_.vy_mps[b] - s_.vy_mps[a]);
    v[2] = s_.vz_mps[a] + w * (s_.vz_mps[b] - s_.vz_mps[a]);
    return true;
  }

 private:
  const VelocityStream& s_;
  std::size_t cursor_ = 0;
  double max_gap_s_ = 0.0;
};

}  // namespace

Status ConsensusLabels(const std::vector<const VelocityStream*>& streams,
                       const LabelOptions& options,
                       std::vector<std::vector<int8_t>>* labels,
                       ConsensusSummary* summary) {
  Status status = options.Validate();
  if (!status.ok()) return status;
  const std::size_t m = streams.size();
  if (m < 3) {
    return Status::Invalid("consensus labelling needs three or more "
                           "estimators, got " + std::to_string(m));
  }
  double start = -INFINITY, end = INFINITY, rate_hz = 0.0;
  for (const VelocityStream* s : streams) {
    if (s->size() < 2) {
      return Status::Input(s->source + ": fewer than two samples");
    }
    start = std::max(start, s->t_s.front());
    end = std::min(end, s->t_s.back());
    rate_hz = std::max(rate_hz, MedianSampleRateHz(s->t_s));
  }
  if (!(end - start >= options.window_s)) {
    return Status::Input(
        "the estimators share less than one label window of time (common "
        "span " + FormatNumber(std::max(0.0, end - start)) +
        " s); are they of the same flight and clock?");
  }
  const double w = options.window_s;
  const std::int64_t windows =
      static_cast<std::int64_t>(std::floor((end - start) / w + 1e-9));
  const int points = std::max(1, static_cast<int>(std::lround(w * rate_hz)));
  ConsensusSummary out;
  out.windows = windows;
  out.start_s = start;
  out.end_s = start + windows * w;
  out.healthy.assign(m, 0);
  out.faulty.assign(m, 0);
  out.unknown.assign(m, 0);
  // Per window and stream: the consensus label.
  std::vector<std::vector<int8_t>> window_label(
      m, std::vector<int8_t>(static_cast<std::size_t>(windows), kLabelUnknown));
  std::vector<Interpolator> interp;
  interp.reserve(m);
  for (const VelocityStream* s : streams) interp.emplace_back(*s);
  std::vector<double> v(m * 3 * points);
  std::vector<uint8_t> covered(m);
  std::vector<double> d(m * m);
  for (std::int64_t k = 0; k < windows; ++k) {
    // Sample every stream at the common times of this window.
    for (std::size_t i = 0; i < m; ++i) {
      covered[i] = 1;
      for (int j = 0; j < points; ++j) {
        const double t = start + k * w + (j + 0.5) * w / points;
        if (!interp[i].At(t, &v[(i * points + j) * 3])) covered[i] = 0;
      }
    }
    // Mean |v_i - v_j| of every covered pair.
    bool some_pair_agrees = false;
    for (std::size_t i = 0; i < m; ++i) {
      for (std::size_t j = i + 1; j < m; ++j) {
        if (!covered[i] || !covered[j]) continue;
        double sum = 0.0;
        for (int p = 0; p < points; ++p) {
          const double* a = &v[(i * points + p) * 3];
          const double* b = &v[(j * points + p) * 3];
          sum += std::sqrt((a[0] - b[0]) * (a[0] - b[0]) +
                           (a[1] - b[1]) * (a[1] - b[1]) +
                           (a[2] - b[2]) * (a[2] - b[2]));
        }
        d[i * m + j] = d[j * m + i] = sum / points;
        if (d[i * m + j] <= options.error_threshold_mps) some_pair_agrees = true;
      }
    }
    if (!some_pair_agrees) {
      ++out.unknown_windows;
      continue;
    }
    for (std::size_t i = 0; i < m; ++i) {
      if (!covered[i]) continue;
      bool agrees = false;
      for (std::size_t j = 0; j < m; ++j) {
        if (j != i && covered[j] && d[i * m + j] <= options.error_threshold_mps) {
          agrees = true;
        }
      }
      window_label[i][k] = agrees ? kLabelHealthy : kLabelFaulty;
    }
  }
  for (std::size_t i = 0; i < m; ++i) {
    for (int8_t l : window_label[i]) {
      if (l == kLabelHealthy) ++out.healthy[i];
      else if (l == kLabelFaulty) ++out.faulty[i];
      else ++out.unknown[i];
    }
  }
  // Every sample takes its window's label.
  labels->assign(m, {});
  for (std::size_t i = 0; i < m; ++i) {
    const VelocityStream& s = *streams[i];
    const double epsilon = TimeEpsilon(s.t_s);
    std::vector<int8_t>& l = (*labels)[i];
    l.assign(s.size(), kLabelUnknown);
    for (std::size_t n = 0; n < s.size(); ++n) {
      const double k = std::floor((s.t_s[n] - start + epsilon) / w);
      if (k >= 0.0 && k < static_cast<double>(windows)) {
        l[n] = window_label[i][static_cast<std::size_t>(k)];
      }
    }
  }
  *summary = std::move(out);
  return Status::Ok();
}

}  // namespace lostplot::calib
