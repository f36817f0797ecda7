#include "lostplot/detector/band_metrics.h"

#include <algorithm>
#include <cmath>

#include "lostplot/base/number_format.h"

namespace lostplot {

bool BandBinRange(int bins, double df_hz, double f1_hz, double f2_hz,
                  int* first, int* last) {
  const double slack = 1e-9;
  // Clamped before the conversion, so any band edge is safe.
  const int lo = SaturatingInt(std::ceil(f1_hz / df_hz - slack), 0, bins);
  const int hi = SaturatingInt(std::floor(f2_hz / df_hz + slack), -1, bins - 1);
  if (lo > hi) return false;
  *first = lo;
  *last = hi;
  return true;
}

double BandPower(const double* psd, int bins, double df_hz, double f1_hz,
                 double f2_hz) {
  int first, last;
  if (!BandBinRange(bins, df_hz, f1_hz, f2_hz, &first, &last)) return 0.0;
  double sum = 0.0;
  for (int k = first; k <= last; ++k) sum += psd[k];
  return sum * df_hz;
}

BandMetrics ComputeBandMetrics(const double* psd, int bins, double df_hz,
                               double f1_hz, double f2_hz) {
  BandMetrics metrics;
  int first, last;
  if (!BandBinRange(bins, df_hz, f1_hz, f2_hz, &first, &last)) return metrics;
  metrics.bins = last - first + 1;
  // Sums for power and centroid.
  double sum = 0.0, weighted = 0.0;
  for (int k = first; k <= last; ++k) {
    sum += psd[k];
    weighted += k * df_hz * psd[k];
  }
  metrics.power = sum * df_hz;
  if (!(sum > 0.0)) return metrics;
  metrics.centroid_hz = weighted / sum;
  // Spread about the centroid and entropy of the normalised spectrum.
  double spread = 0.0, entropy = 0.0;
  for (int k = first; k <= last; ++k) {
    const double d = k * df_hz - metrics.centroid_hz;
    spread += d * d * psd[k];
    const double p = psd[k] / sum;
    if (p > 0.0) entropy -= p * std::log2(p);
  }
  metrics.bandwidth_hz = std::sqrt(spread / sum);
  metrics.entropy_bits = entropy;
  return metrics;
}

}  // namespace lostplot
