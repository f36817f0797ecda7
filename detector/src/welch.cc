#include "lostplot/detector/welch.h"

#include <fftw3.h>

#include <cmath>
#include <cstring>

#include "fftw_lock.h"

namespace lostplot {

std::mutex& FftwPlannerMutex() {
  static std::mutex mutex;
  return mutex;
}

Status WelchOptions::Validate() const {
  if (!(sample_rate_hz > 0.0 && sample_rate_hz <= 1e6)) {
    return Status::Invalid("sample_rate_hz must be in (0, 1e6], got " +
                           std::to_string(sample_rate_hz));
  }
  if (segment_length < 2 || segment_length > (1 << 20)) {
    return Status::Invalid("segment_length must be in [2, 1048576], got " +
                           std::to_string(segment_length));
  }
  return Status::Ok();
}

WelchGeometry::WelchGeometry(const WelchOptions& options)
    : segment_length(options.segment_length),
      overlap(options.segment_length / 2),
      step(options.segment_length - options.segment_length / 2),
      bins(options.segment_length / 2 + 1),
      bin_width_hz(options.sample_rate_hz / options.segment_length),
      sample_rate_hz(options.sample_rate_hz) {}

int WelchGeometry::SegmentCount(std::size_t n) const {
  if (n < static_cast<std::size_t>(segment_length)) return 0;
  return static_cast<int>((n - overlap) / step);
}

std::vector<double> PeriodicHann(int length) {
  std::vector<double> window(length);
  const double pi = 3.14159265358979323846;
  for (int n = 0; n < length; ++n) {
    window[n] = 0.5 - 0.5 * std::cos(2.0 * pi * n / length);
  }
  return window;
}

Status WelchPsd::Create(const WelchOptions& options,
                        std::unique_ptr<WelchPsd>* psd) {
  Status status = options.Validate();
  if (!status.ok()) return status;
  psd->reset(new WelchPsd(options));
  return Status::Ok();
}

WelchPsd::WelchPsd(const WelchOptions& options)
    : geometry_(options), window_(PeriodicHann(options.segment_length)) {
  for (double w : window_) window_power_ += w * w;
  const int length = geometry_.segment_length;
  in_ = fftw_alloc_real(length);
  out_ = fftw_alloc_complex(geometry_.bins);
  std::lock_guard<std::mutex> lock(FftwPlannerMutex());
  plan_ = fftw_plan_dft_r2c_1d(length, in_,
                               static_cast<fftw_complex*>(out_), FFTW_ESTIMATE);
}

WelchPsd::~WelchPsd() {
  {
    std::lock_guard<std::mutex> lock(FftwPlannerMutex());
    fftw_destroy_plan(static_cast<fftw_plan>(plan_));
  }
  fftw_free(in_);
  fftw_free(out_);
}

double WelchPsd::DensityScale(int k) const {
  const int length = geometry_.segment_length;
  const bool single = k == 0 || (length % 2 == 0 && k == length / 2);
  return (single ? 1.0 : 2.0) / (geometry_.sample_rate_hz * window_power_);
}

void WelchPsd::AccumulateSegment(const double* x, double* accumulator) {
  const int length = geometry_.segment_length;
  // Remove the segment mean (scipy's detrend='constant'), then window.
  double mean = 0.0;
  for (int n = 0; n < length; ++n) mean += x[n];
  mean /= length;
  for (int n = 0; n < length; ++n) in_[n] = (x[n] - mean) * window_[n];
  fftw_execute(static_cast<fftw_plan>(plan_));
  const fftw_complex* out = static_cast<const fftw_complex*>(out_);
  for (int k = 0; k < geometry_.bins; ++k) {
    accumulator[k] += out[k][0] * out[k][0] + out[k][1] * out[k][1];
  }
}

int WelchPsd::Compute(const double* x, std::size_t n, double* psd) {
  const int segments = geometry_.SegmentCount(n);
  if (segments == 0) return 0;
  std::memset(psd, 0, sizeof(double) * geometry_.bins);
  for (int s = 0; s < segments; ++s) {
    AccumulateSegment(x + static_cast<std::size_t>(s) * geometry_.step, psd);
  }
  for (int k = 0; k < geometry_.bins; ++k) {
    psd[k] *= DensityScale(k) / segments;
  }
  return segments;
}

}  // namespace lostplot
