#include "lostplot/calib/labels.h"

#include <algorithm>
#include <cmath>

#include "lostplot/base/number_format.h"

namespace lostplot::calib {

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
          sum += VelocityErrorMps(a[0], a[1], a[2], b[0], b[1], b[2]);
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
    LabelGrid grid;
    grid.origin_s = start;
    grid.window_s = w;
    grid.epsilon_s = LabelTimeEpsilonS(MedianSampleRateHz(s.t_s));
    std::vector<int8_t>& l = (*labels)[i];
    l.assign(s.size(), kLabelUnknown);
    for (std::size_t n = 0; n < s.size(); ++n) {
      const double k = grid.Tile(s.t_s[n]);
      if (k >= 0.0 && k < static_cast<double>(windows)) {
        l[n] = window_label[i][static_cast<std::size_t>(k)];
      }
    }
  }
  *summary = std::move(out);
  return Status::Ok();
}

}  // namespace lostplot::calib
