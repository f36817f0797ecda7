#include "lostplot/detector/window_analyzer.h"

#include <fftw3.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <numeric>
#include <string>

#include "fftw_lock.h"
#include "lostplot/base/number_format.h"

// The hot kernels are built twice, for the x86-64 baseline and for AVX2,
// and the loader picks the one the processor runs (GCC function
// multiversioning). Floating-point contraction stays off (ISO C++ mode), so
// both clones give the same numbers.
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__) && \
    !defined(LOSTPLOT_NO_CLONES)
#define LOSTPLOT_VECTOR_CLONES __attribute__((target_clones("avx2", "default")))
#else
#define LOSTPLOT_VECTOR_CLONES
#endif

namespace lostplot {
namespace {

// Sum with four independent accumulators: not bound by the latency of one
// chain of additions (the order of additions is fixed, so results are
// reproducible).
double Sum(const double* x, int n) {
  double s0 = 0.0, s1 = 0.0, s2 = 0.0, s3 = 0.0;
  int i = 0;
  for (; i + 4 <= n; i += 4) {
    s0 += x[i];
    s1 += x[i + 1];
    s2 += x[i + 2];
    s3 += x[i + 3];
  }
  for (; i < n; ++i) s0 += x[i];
  return (s0 + s1) + (s2 + s3);
}

// Sum of x, y and z (n values each) in one loop: each exactly as Sum adds
// it (the same four chains in the same order), three times the chains in
// flight. Inlined into ComputeWindow, so that it is built for AVX2 with it.
#if defined(__GNUC__)
__attribute__((always_inline))
#endif
inline void Sum3(const double* x, const double* y, const double* z, int n,
          double sums[3]) {
  double x0 = 0.0, x1 = 0.0, x2 = 0.0, x3 = 0.0;
  double y0 = 0.0, y1 = 0.0, y2 = 0.0, y3 = 0.0;
  double z0 = 0.0, z1 = 0.0, z2 = 0.0, z3 = 0.0;
  int i = 0;
  for (; i + 4 <= n; i += 4) {
    x0 += x[i];
    x1 += x[i + 1];
    x2 += x[i + 2];
    x3 += x[i + 3];
    y0 += y[i];
    y1 += y[i + 1];
    y2 += y[i + 2];
    y3 += y[i + 3];
    z0 += z[i];
    z1 += z[i + 1];
    z2 += z[i + 2];
    z3 += z[i + 3];
  }
  for (; i < n; ++i) {
    x0 += x[i];
    y0 += y[i];
    z0 += z[i];
  }
  sums[0] = (x0 + x1) + (x2 + x3);
  sums[1] = (y0 + y1) + (y2 + y3);
  sums[2] = (z0 + z1) + (z2 + z3);
}

}  // namespace

Status AnalyzerOptions::Validate() const {
  LOSTPLOT_RETURN_IF_ERROR(signal.Validate());
  if (!(band_low_hz >= 0.0) ||
      (band_high_hz >= 0.0 && band_high_hz < band_low_hz)) {
    return Status::Invalid("band must satisfy 0 <= band_low_hz <= band_high_hz");
  }
  return Status::Ok();
}

Status WindowAnalyzer::Create(const AnalyzerOptions& options,
                              std::unique_ptr<WindowAnalyzer>* analyzer) {
  Status status = options.Validate();
  if (!status.ok()) return status;
  analyzer->reset(new WindowAnalyzer(options));
  return Status::Ok();
}

WindowAnalyzer::WindowAnalyzer(const AnalyzerOptions& options)
    : options_(options),
      geometry_(WelchOptions{options.signal.sample_rate_hz, options.SegmentLength()}),
      window_samples_(options.WindowSamples()),
      hop_samples_(options.HopSamples()) {
  const int length = geometry_.segment_length;
  segments_ = geometry_.SegmentCount(window_samples_);
  // Segment starts are multiples of g = gcd(H, step) since the reset. With
  // H = g h and step = g s (h, s coprime), segment j of window w is segment
  // j + h of window w - s, so windows share segments exactly when h < M, and
  // every window after the first transforms min(h, M) new ones.
  position_step_ = std::gcd(hop_samples_, geometry_.step);
  const int h = hop_samples_ / position_step_;
  // Live segment starts lie within N samples of each other, so N/g + 1
  // slots never collide.
  const std::int64_t cache_slots = window_samples_ / position_step_ + 1;
  reuse_ = h < segments_ &&
           cache_slots * geometry_.bins * sizeof(double) <= kMaxCacheBytes;
  new_segments_ = reuse_ ? h : segments_;
  if (reuse_) {
    slots_ = static_cast<int>(cache_slots);
    hop_slots_ = h;
    step_slots_ = geometry_.step / position_step_;
  } else {
    // The fallback: every window transforms its own M segments (slot j is
    // segment j), as a from-scratch Welch does.
    slots_ = segments_;
    hop_slots_ = 0;
    step_slots_ = 1;
  }
  band_high_hz_ = options.band_high_hz < 0.0 ? options.signal.sample_rate_hz / 2.0
                                             : options.band_high_hz;
  max_gap_s_ = options.signal.max_gap_periods / options.signal.sample_rate_hz;
  until_window_ = window_samples_;

  const std::size_t ring = 2 * static_cast<std::size_t>(window_samples_);
  for (auto* r : {&ring_x_, &ring_y_, &ring_z_, &ring_speed_}) {
    r->assign(ring, 0.0);
  }
  ring_t_.assign(window_samples_, 0.0);  // read only at a window's start
  slot_tag_.assign(slots_, -1);
  segment_slot_.assign(segments_, 0);
  slot_psd_.assign(static_cast<std::size_t>(slots_) * geometry_.bins, 0.0);
  missing_.assign(segments_, 0);
  means_.assign(3 * static_cast<std::size_t>(segments_), 0.0);
  power_.assign(static_cast<std::size_t>(length) + 1, 0.0);
  reversed_.assign(2 * static_cast<std::size_t>(geometry_.bins), 0.0);
  psd_.assign(geometry_.bins, 0.0);

  // Window and density scaling (METHOD.md: c_k / (fs U)).
  window_ = PeriodicHann(length);
  double window_power = 0.0;
  for (double w : window_) window_power += w * w;
  scale_.resize(geometry_.bins);
  for (int k = 0; k < geometry_.bins; ++k) {
    const bool single = k == 0 || (length % 2 == 0 && k == length / 2);
    scale_[k] = (single ? 1.0 : 2.0) /
                (options.signal.sample_rate_hz * window_power);
  }

  fft_in_ = fftw_alloc_complex(length);
  fft_out_ = fftw_alloc_complex(length);
  std::lock_guard<std::mutex> lock(FftwPlannerMutex());
  plan_ = fftw_plan_dft_1d(length, static_cast<fftw_complex*>(fft_in_),
                           static_cast<fftw_complex*>(fft_out_), FFTW_FORWARD,
                           FFTW_ESTIMATE);
}

WindowAnalyzer::~WindowAnalyzer() {
  {
    std::lock_guard<std::mutex> lock(FftwPlannerMutex());
    fftw_destroy_plan(static_cast<fftw_plan>(plan_));
  }
  fftw_free(fft_in_);
  fftw_free(fft_out_);
}

int WindowAnalyzer::fill() const {
  return static_cast<int>(std::min<std::int64_t>(count_, window_samples_));
}

void WindowAnalyzer::Reset() noexcept {
  count_ = 0;
  ring_at_ = 0;
  until_window_ = window_samples_;
  has_last_ = false;
  std::fill(slot_tag_.begin(), slot_tag_.end(), -1);
}

PushEvent WindowAnalyzer::Push(double t_s, double vx_mps, double vy_mps,
                               double vz_mps) noexcept {
  if (!std::isfinite(t_s) || !std::isfinite(vx_mps) ||
      !std::isfinite(vy_mps) || !std::isfinite(vz_mps) ||
      (has_last_ && !(t_s > last_t_s_))) {
    return PushEvent::kRejected;
  }
  PushEvent event = PushEvent::kNone;
  // A gap resets the window (METHOD.md: a dropout, not a failure).
  if (has_last_ && t_s - last_t_s_ > max_gap_s_) {
    count_ = 0;
    ring_at_ = 0;
    until_window_ = window_samples_;
    window_slot_ = 0;
    std::fill(slot_tag_.begin(), slot_tag_.end(), -1);
    event = PushEvent::kDropout;
  }
  has_last_ = true;
  last_t_s_ = t_s;
  // Store the sample twice so that any N consecutive samples are contiguous
  // (the time once: only a window's first is read).
  const std::size_t n = static_cast<std::size_t>(window_samples_);
  const std::size_t at = static_cast<std::size_t>(ring_at_);
  const double speed = std::sqrt(vx_mps * vx_mps + vy_mps * vy_mps +
                                 vz_mps * vz_mps);
  ring_t_[at] = t_s;
  ring_x_[at] = ring_x_[at + n] = vx_mps;
  ring_y_[at] = ring_y_[at + n] = vy_mps;
  ring_z_[at] = ring_z_[at + n] = vz_mps;
  ring_speed_[at] = ring_speed_[at + n] = speed;
  ++count_;
  ++accepted_;
  if (++ring_at_ == window_samples_) ring_at_ = 0;
  // A window completes at N samples and every H samples after that.
  if (--until_window_ == 0) {
    until_window_ = hop_samples_;
    ComputeWindow();
    return PushEvent::kWindow;
  }
  return event;
}

LOSTPLOT_VECTOR_CLONES void WindowAnalyzer::ComputeWindow() noexcept {
  const int length = geometry_.segment_length;
  const int bins = geometry_.bins;
  const std::int64_t start = count_ - window_samples_;
  // The window starts where the ring will write next (count_ % N).
  const std::size_t base = static_cast<std::size_t>(ring_at_);
  auto* in = static_cast<fftw_complex*>(fft_in_);
  auto* out = static_cast<fftw_complex*>(fft_out_);
  const double* __restrict out_flat = &out[0][0];
  const fftw_plan plan = static_cast<fftw_plan>(plan_);
  const double* __restrict window = window_.data();
  const double* __restrict scale = scale_.data();
  double* __restrict power = power_.data();
  double* __restrict reversed = reversed_.data();

  // Slots of this window's segments (slot = (position / g) % slots, kept
  // incrementally), and the segments whose periodograms are not cached.
  int missing = 0;
  for (int j = 0; j < segments_; ++j) {
    int slot = window_slot_ + j * step_slots_;
    if (slot >= slots_) slot -= slots_;
    segment_slot_[j] = slot;
    const std::int64_t position = start + static_cast<std::int64_t>(j) *
                                              geometry_.step;
    if (!reuse_ || slot_tag_[slot] != position) missing_[missing++] = j;
  }
  window_slot_ += hop_slots_;
  if (window_slot_ >= slots_) window_slot_ -= slots_;
  auto slot_of = [&](int j) { return segment_slot_[j]; };
  auto segment_offset = [&](int m) {
    return base + static_cast<std::size_t>(missing_[m]) * geometry_.step;
  };
  // The means of the missing segments' x, y and z (as Sum(x, L) / L).
  double* __restrict means = means_.data();
  for (int m = 0; m < missing; ++m) {
    const std::size_t offset = segment_offset(m);
    double sums[3];
    Sum3(ring_x_.data() + offset, ring_y_.data() + offset,
         ring_z_.data() + offset, length, sums);
    for (int a = 0; a < 3; ++a) means[3 * m + a] = sums[a] / length;
  }
  // x and y of each missing segment in one complex FFT:
  // |X_k|^2 + |Y_k|^2 = (|Z_k|^2 + |Z_{L-k}|^2) / 2 for Z = FFT(x + i y).
  // Every loop below runs over contiguous arrays (the reversed index L - k
  // only on a real array), so that it vectorizes.
  for (int m = 0; m < missing; ++m) {
    const std::size_t offset = segment_offset(m);
    const double* __restrict x = ring_x_.data() + offset;
    const double* __restrict y = ring_y_.data() + offset;
    const double mean_x = means[3 * m], mean_y = means[3 * m + 1];
    double* __restrict in_flat = &in[0][0];
    for (int i = 0; i < length; ++i) {
      in_flat[2 * i] = (x[i] - mean_x) * window[i];
      in_flat[2 * i + 1] = (y[i] - mean_y) * window[i];
    }
    fftw_execute_dft(plan, in, out);
    for (int k = 0; k < length; ++k) {
      power[k] = out_flat[2 * k] * out_flat[2 * k] +
                 out_flat[2 * k + 1] * out_flat[2 * k + 1];
    }
    power[length] = power[0];
    double* __restrict slot = SlotPsd(slot_of(missing_[m]));
    for (int k = 0; k < bins; ++k) {
      slot[k] = 0.5 * (power[k] + power[length - k]);
    }
  }
  // z of two missing segments a and b in one complex FFT:
  // A_k = (Z_k + conj Z_{L-k}) / 2, B_k = (Z_k - conj Z_{L-k}) / 2i.
  for (int m = 0; m < missing; m += 2) {
    const bool pair = m + 1 < missing;
    const double* __restrict a = ring_z_.data() + segment_offset(m);
    const double mean_a = means[3 * m + 2];
    double* __restrict in_flat = &in[0][0];
    if (pair) {
      const double* __restrict b = ring_z_.data() + segment_offset(m + 1);
      const double mean_b = means[3 * (m + 1) + 2];
      for (int i = 0; i < length; ++i) {
        in_flat[2 * i] = (a[i] - mean_a) * window[i];
        in_flat[2 * i + 1] = (b[i] - mean_b) * window[i];
      }
    } else {
      for (int i = 0; i < length; ++i) {
        in_flat[2 * i] = (a[i] - mean_a) * window[i];
        in_flat[2 * i + 1] = 0.0;
      }
    }
    fftw_execute_dft(plan, in, out);
    // reversed[k] = Z_{(L - k) mod L}, so that the loop below is contiguous.
    reversed[0] = out_flat[0];
    reversed[1] = out_flat[1];
    for (int k = 1; k < bins; ++k) {
      reversed[2 * k] = out_flat[2 * (length - k)];
      reversed[2 * k + 1] = out_flat[2 * (length - k) + 1];
    }
    double* __restrict slot_a = SlotPsd(slot_of(missing_[m]));
    if (pair) {
      double* __restrict slot_b = SlotPsd(slot_of(missing_[m + 1]));
      for (int k = 0; k < bins; ++k) {
        const double re = out_flat[2 * k], im = out_flat[2 * k + 1];
        const double re_r = reversed[2 * k], im_r = reversed[2 * k + 1];
        const double sr = re + re_r, di = im - im_r;
        const double si = im + im_r, dr = re - re_r;
        slot_a[k] = scale[k] * (slot_a[k] + 0.25 * (sr * sr + di * di));
        slot_b[k] = scale[k] * (slot_b[k] + 0.25 * (si * si + dr * dr));
      }
    } else {
      for (int k = 0; k < bins; ++k) {
        const double sr = out_flat[2 * k] + reversed[2 * k];
        const double di = out_flat[2 * k + 1] - reversed[2 * k + 1];
        slot_a[k] = scale[k] * (slot_a[k] + 0.25 * (sr * sr + di * di));
      }
    }
  }
  if (reuse_) {
    for (int m = 0; m < missing; ++m) {
      const std::int64_t position =
          start + static_cast<std::int64_t>(missing_[m]) * geometry_.step;
      slot_tag_[slot_of(missing_[m])] = position;
    }
  }
  // Welch average over the window's segments (slot 0 + slot 1 + ..., in
  // that order, then scaled), and its Sum, in fewer passes.
  double* __restrict psd = psd_.data();
  const double* __restrict first = SlotPsd(slot_of(0));
  if (segments_ == 1) {
    std::memcpy(psd, first, sizeof(double) * bins);
  } else {
    const double* __restrict second = SlotPsd(slot_of(1));
    for (int k = 0; k < bins; ++k) psd[k] = first[k] + second[k];
  }
  for (int j = 2; j < segments_; ++j) {
    const double* __restrict slot = SlotPsd(slot_of(j));
    for (int k = 0; k < bins; ++k) psd[k] += slot[k];
  }
  const double inverse_segments = 1.0 / segments_;
  // Scaled, and summed as Sum(psd, bins) sums.
  double t0 = 0.0, t1 = 0.0, t2 = 0.0, t3 = 0.0;
  int k = 0;
  for (; k + 4 <= bins; k += 4) {
    psd[k] *= inverse_segments;
    psd[k + 1] *= inverse_segments;
    psd[k + 2] *= inverse_segments;
    psd[k + 3] *= inverse_segments;
    t0 += psd[k];
    t1 += psd[k + 1];
    t2 += psd[k + 2];
    t3 += psd[k + 3];
  }
  for (; k < bins; ++k) {
    psd[k] *= inverse_segments;
    t0 += psd[k];
  }
  const double total = (t0 + t1) + (t2 + t3);
  // Mean speed, summed afresh so that no rounding accumulates over a flight.
  const double speed_sum = Sum(ring_speed_.data() + base, window_samples_);

  result_.t_start_s = ring_t_[base];
  result_.t_end_s = last_t_s_;
  result_.speed_mps = speed_sum / window_samples_;
  result_.total_power = total * geometry_.bin_width_hz;
  if (options_.compute_band_metrics) {
    result_.band = ComputeBandMetrics(psd_.data(), bins,
                                      geometry_.bin_width_hz,
                                      options_.band_low_hz, band_high_hz_);
  }
  result_.psd = psd_.data();
  result_.bins = bins;
  result_.bin_width_hz = geometry_.bin_width_hz;
  result_.segments = segments_;
  result_.end_index = accepted_ - 1;
}

Status AnalyzeStream(const VelocityStream& stream,
                     const AnalyzerOptions& options, bool keep_psd,
                     StreamAnalysis* analysis) {
  std::unique_ptr<WindowAnalyzer> analyzer;
  Status status = WindowAnalyzer::Create(options, &analyzer);
  if (!status.ok()) return status;
  StreamAnalysis out;
  out.bins = analyzer->geometry().bins;
  out.bin_width_hz = analyzer->geometry().bin_width_hz;
  const std::size_t expected =
      stream.size() / analyzer->hop_samples() + 1;
  out.windows.reserve(expected);
  if (keep_psd) out.psd.reserve(expected * out.bins);
  std::int64_t index_offset = 0;  // stream index = accepted index + rejected
  for (std::size_t i = 0; i < stream.size(); ++i) {
    const PushEvent event = analyzer->Push(stream.t_s[i], stream.vx_mps[i],
                                           stream.vy_mps[i], stream.vz_mps[i]);
    if (event == PushEvent::kRejected) {
      ++out.rejected;
      ++index_offset;
      continue;
    }
    if (event == PushEvent::kDropout) {
      out.dropouts.push_back({i, stream.t_s[i - 1], stream.t_s[i]});
    }
    if (event != PushEvent::kWindow) continue;
    const WindowResult& r = analyzer->result();
    WindowRecord record;
    record.t_start_s = r.t_start_s;
    record.t_end_s = r.t_end_s;
    record.speed_mps = r.speed_mps;
    record.total_power = r.total_power;
    record.band = r.band;
    record.end_index = r.end_index + index_offset;
    out.windows.push_back(record);
    if (keep_psd) out.psd.insert(out.psd.end(), r.psd, r.psd + r.bins);
  }
  *analysis = std::move(out);
  return Status::Ok();
}

}  // namespace lostplot
