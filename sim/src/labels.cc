#include "lostplot/sim/labels.h"

#include <cmath>

namespace lostplot::sim {
namespace {

double ErrorNorm(const VelocityStream& s, std::size_t i) {
  const double dx = s.vx_mps[i] - s.vx_true_mps[i];
  const double dy = s.vy_mps[i] - s.vy_true_mps[i];
  const double dz = s.vz_mps[i] - s.vz_true_mps[i];
  return std::sqrt(dx * dx + dy * dy + dz * dz);
}

}  // namespace

LabelCounts LabelStream(VelocityStream* stream, const LabelOptions& options) {
  LabelCounts counts;
  const std::size_t n = stream->size();
  stream->label.assign(n, kLabelHealthy);
  std::size_t begin = 0;
  while (begin < n) {
    // The samples of one window: same floor(t / window_s).
    const long long window = static_cast<long long>(
        std::floor(stream->t_s[begin] / options.window_s));
    std::size_t end = begin;
    double sum = 0.0;
    while (end < n && static_cast<long long>(std::floor(
                          stream->t_s[end] / options.window_s)) == window) {
      sum += ErrorNorm(*stream, end);
      ++end;
    }
    const bool faulty = sum / (end - begin) > options.threshold_mps;
    ++counts.windows;
    if (faulty) {
      ++counts.faulty;
      for (std::size_t i = begin; i < end; ++i) stream->label[i] = kLabelFaulty;
    }
    begin = end;
  }
  return counts;
}

double VelocityRmse(const VelocityStream& stream) {
  if (stream.size() == 0) return 0.0;
  double sum = 0.0;
  for (std::size_t i = 0; i < stream.size(); ++i) {
    const double e = ErrorNorm(stream, i);
    sum += e * e;
  }
  return std::sqrt(sum / stream.size());
}

}  // namespace lostplot::sim
