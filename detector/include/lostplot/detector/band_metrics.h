// Band metrics of a one-sided PSD (METHOD.md, "Band metrics").
//
// A band [f1, f2] holds the bins with f1 <= f_k <= f2 (f_k = k df; the
// comparison allows 1e-9 df of rounding so that a band edge given as an exact
// bin frequency includes that bin).
#pragma once

namespace lostplot {

struct BandMetrics {
  // P = sum S[k] df over the band, (m/s)^2.
  double power = 0.0;
  // sum f_k S[k] / sum S[k], Hz; 0 when the band holds no power.
  double centroid_hz = 0.0;
  // sqrt(sum (f_k - centroid)^2 S[k] / sum S[k]), Hz; 0 when no power.
  double bandwidth_hz = 0.0;
  // -sum p_k log2 p_k, p_k = S[k] / sum S[k], bits (0 log 0 = 0); 0 when no
  // power.
  double entropy_bits = 0.0;
  // Number of bins in the band.
  int bins = 0;
};

// First and last bin index in [f1, f2] for `bins` bins of width `df`;
// returns false (and leaves the outputs alone) when the band holds no bin.
bool BandBinRange(int bins, double df_hz, double f1_hz, double f2_hz,
                  int* first, int* last);

// Power over [f1, f2] only (the score's kernel). Allocates nothing.
double BandPower(const double* psd, int bins, double df_hz, double f1_hz,
                 double f2_hz);

// All metrics over [f1, f2]. Allocates nothing.
BandMetrics ComputeBandMetrics(const double* psd, int bins, double df_hz,
                               double f1_hz, double f2_hz);

}  // namespace lostplot
