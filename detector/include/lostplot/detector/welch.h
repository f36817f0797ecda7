// Welch power spectral density on FFTW3, matching scipy.signal.welch.
//
// METHOD.md, "PSD (Welch)": segments of L samples overlapping by floor(L/2),
// M = floor((n - overlap) / (L - overlap)) of them (samples left at the end
// are unused); each segment has its mean removed, is multiplied by a periodic
// Hann window w and transformed; the one-sided density is
//   S[k] = c_k |X[k]|^2 / (fs U),  U = sum w^2,
// with c_k = 2 except at k = 0 and, for even L, at k = L/2; averaged over the
// segments. Frequencies f_k = k fs / L, k = 0..floor(L/2).
// This equals scipy.signal.welch(x, fs, window='hann', nperseg=L,
// noverlap=L//2, detrend='constant', scaling='density').
#pragma once

#include <cstddef>
#include <memory>
#include <vector>

#include "lostplot/base/status.h"

namespace lostplot {

struct WelchOptions {
  // Sample rate fs, Hz. Valid range (0, 1e6].
  double sample_rate_hz = 0.0;
  // Segment length L, samples. Valid range [2, 1 << 20].
  int segment_length = 0;

  // Returns an error naming the first invalid field.
  Status Validate() const;
};

// The segment geometry and scaling shared by every Welch computation.
struct WelchGeometry {
  int segment_length = 0;  // L
  int overlap = 0;         // floor(L / 2)
  int step = 0;            // L - overlap
  int bins = 0;            // floor(L / 2) + 1
  double bin_width_hz = 0.0;  // fs / L
  double sample_rate_hz = 0.0;

  explicit WelchGeometry(const WelchOptions& options);
  WelchGeometry() = default;
  // Number of segments that fit in n samples (0 when n < L).
  int SegmentCount(std::size_t n) const;
  double FrequencyHz(int k) const { return k * bin_width_hz; }
};

// The periodic Hann window of length L: w[n] = 0.5 - 0.5 cos(2 pi n / L).
std::vector<double> PeriodicHann(int length);

// Computes Welch PSDs of one signal. All memory (window, FFTW plan and
// buffers) is allocated in Create; Compute allocates nothing. One object must
// not be used from two threads at once; separate objects may.
class WelchPsd {
 public:
  static Status Create(const WelchOptions& options,
                       std::unique_ptr<WelchPsd>* psd);
  ~WelchPsd();
  WelchPsd(const WelchPsd&) = delete;
  WelchPsd& operator=(const WelchPsd&) = delete;

  const WelchGeometry& geometry() const { return geometry_; }

  // Writes the Welch PSD of x[0..n) into psd[0..bins), (unit of x)^2 / Hz.
  // Returns the number of segments averaged; 0 (and psd untouched) when
  // n < L.
  int Compute(const double* x, std::size_t n, double* psd);

  // Adds |X[k]|^2 of one mean-removed, windowed segment x[0..L) to
  // accumulator[0..bins), unscaled. Scale with DensityScale().
  void AccumulateSegment(const double* x, double* accumulator);

  // The factor c_k / (fs U) that turns |X[k]|^2 into a one-sided density.
  double DensityScale(int k) const;

 private:
  WelchPsd(const WelchOptions& options);

  WelchGeometry geometry_;
  std::vector<double> window_;
  double window_power_ = 0.0;  // U = sum w^2
  double* in_ = nullptr;       // fftw_malloc'd, L doubles
  void* out_ = nullptr;        // fftw_complex[bins]
  void* plan_ = nullptr;       // fftw_plan
};

}  // namespace lostplot
