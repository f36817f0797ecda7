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
// multiversioning). Neither target has FMA ("avx2" does not imply it), so
// no a * b + c is contracted and both clones give the same bits (GCC
// contracts wherever FMA is enabled, in ISO C++ mode too: an AVX-512 clone,
// which implies FMA, moved the last bits of the PSDs).
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__) && \
    !defined(LOSTPLOT_NO_CLONES)
#define LOSTPLOT_VECTOR_CLONES __attribute__((target_clones("avx2", "default")))
#else
#define LOSTPLOT_VECTOR_CLONES
#endif

namespace lostplot {
namespace {

// Four doubles in one vector register (GCC's and Clang's vector extension;
// the default clone builds it from SSE2 pairs), read from any double array
// whatever its alignment.
typedef double V4 __attribute__((vector_size(32)));
typedef double V4Unaligned
    __attribute__((vector_size(32), aligned(8), may_alias));
#if defined(__GNUC__)
#define LOSTPLOT_INLINE __attribute__((always_inline)) inline
#else
#define LOSTPLOT_INLINE inline
#endif
#define LOSTPLOT_LOAD4(p) (*reinterpret_cast<const V4Unaligned*>(p))
#define LOSTPLOT_STORE4(p, v) (*reinterpret_cast<V4Unaligned*>(p) = (v))
#if defined(__clang__)
#define LOSTPLOT_SHUFFLE(a, b, i0, i1, i2, i3) \
  __builtin_shufflevector(a, b, i0, i1, i2, i3)
#else
typedef long long V4Index __attribute__((vector_size(32)));
#define LOSTPLOT_SHUFFLE(a, b, i0, i1, i2, i3) \
  __builtin_shuffle(a, b, V4Index{i0, i1, i2, i3})
#endif

// Real and imaginary parts of Z_k .. Z_{k+3} (interleaved complex values
// from z = &Z_0), and of Z_{L-k} .. Z_{L-k-3} (so 1 <= k and k + 3 <= L - 1).
LOSTPLOT_INLINE void LoadFourBins(const double* z, int length, int k, V4* re,
                                  V4* im, V4* re_reversed,
                                  V4* im_reversed) {
  const V4 a = LOSTPLOT_LOAD4(z + 2 * k);      // Z_k, Z_k+1
  const V4 b = LOSTPLOT_LOAD4(z + 2 * k + 4);  // Z_k+2, Z_k+3
  *re = LOSTPLOT_SHUFFLE(a, b, 0, 2, 4, 6);
  *im = LOSTPLOT_SHUFFLE(a, b, 1, 3, 5, 7);
  const V4 c = LOSTPLOT_LOAD4(z + 2 * (length - k - 1));  // Z_L-k-1, Z_L-k
  const V4 d = LOSTPLOT_LOAD4(z + 2 * (length - k - 3));  // Z_L-k-3, Z_L-k-2
  *re_reversed = LOSTPLOT_SHUFFLE(c, d, 2, 0, 6, 4);
  *im_reversed = LOSTPLOT_SHUFFLE(c, d, 3, 1, 7, 5);
}

// in[2 i] = (a[i] - mean_a) w[i], in[2 i + 1] = (b[i] - mean_b) w[i] for
// i < n (b = nullptr: imaginary parts 0).
LOSTPLOT_INLINE void WindowedPair(const double* __restrict a, double mean_a,
                                  const double* __restrict b, double mean_b,
                                  const double* __restrict w, int n,
                                  double* __restrict in) {
  const V4 ma = {mean_a, mean_a, mean_a, mean_a};
  const V4 mb = {mean_b, mean_b, mean_b, mean_b};
  const V4 zero = {0.0, 0.0, 0.0, 0.0};
  int i = 0;
  for (; i + 4 <= n; i += 4) {
    const V4 wi = LOSTPLOT_LOAD4(w + i);
    const V4 re = (LOSTPLOT_LOAD4(a + i) - ma) * wi;
    const V4 im = b ? (LOSTPLOT_LOAD4(b + i) - mb) * wi : zero;
    LOSTPLOT_STORE4(in + 2 * i, LOSTPLOT_SHUFFLE(re, im, 0, 4, 1, 5));
    LOSTPLOT_STORE4(in + 2 * i + 4, LOSTPLOT_SHUFFLE(re, im, 2, 6, 3, 7));
  }
  for (; i < n; ++i) {
    in[2 * i] = (a[i] - mean_a) * w[i];
    in[2 * i + 1] = b ? (b[i] - mean_b) * w[i] : 0.0;
  }
}

// Sum with four independent accumulators (element i in chain i % 4, the
// tail in chain 0, then (s0 + s1) + (s2 + s3)): not bound by the latency of
// one chain of additions, and the order of additions is fixed, so results
// are reproducible. The four chains are the four lanes of one vector.
// Inlined, so that it is built for AVX2 with ComputeWindow.
LOSTPLOT_INLINE double Sum(const double* x, int n) {
  V4 s = {0.0, 0.0, 0.0, 0.0};
  int i = 0;
  for (; i + 4 <= n; i += 4) s += LOSTPLOT_LOAD4(x + i);
  double s0 = s[0];
  for (; i < n; ++i) s0 += x[i];
  return (s0 + s[1]) + (s[2] + s[3]);
}

// Sums of `count` arrays (count <= 6) of n values each, in one loop: each
// exactly as Sum adds it (the same four chains in the same order), up to
// six times the chains in flight.
LOSTPLOT_INLINE void SumMany(const double* const* x, int count, int n,
                             double* sums) {
  V4 s[6];
  for (int a = 0; a < 6; ++a) s[a] = V4{0.0, 0.0, 0.0, 0.0};
  int i = 0;
  if (count == 6) {
    for (; i + 4 <= n; i += 4) {
      for (int a = 0; a < 6; ++a) s[a] += LOSTPLOT_LOAD4(x[a] + i);
    }
  } else {
    for (; i + 4 <= n; i += 4) {
      for (int a = 0; a < 3; ++a) s[a] += LOSTPLOT_LOAD4(x[a] + i);
    }
  }
  for (int a = 0; a < count; ++a) {
    double s0 = s[a][0];
    for (int j = i; j < n; ++j) s0 += x[a][j];
    sums[a] = (s0 + s[a][1]) + (s[a][2] + s[a][3]);
  }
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
  // A gap resets the window (METHOD.md: a dropout, not a failure).
  if (has_last_ && t_s - last_t_s_ > max_gap_s_) {
    return PushAfterGap(t_s, vx_mps, vy_mps, vz_mps);
  }
  return Store(t_s, vx_mps, vy_mps, vz_mps);
}

// Out of line, so that the common path keeps no registers across a call.
#if defined(__GNUC__)
__attribute__((noinline, cold))
#endif
PushEvent WindowAnalyzer::PushAfterGap(double t_s, double vx_mps,
                                       double vy_mps, double vz_mps) noexcept {
  count_ = 0;
  ring_at_ = 0;
  until_window_ = window_samples_;
  window_slot_ = 0;
  std::fill(slot_tag_.begin(), slot_tag_.end(), -1);
  const PushEvent event = Store(t_s, vx_mps, vy_mps, vz_mps);
  return event == PushEvent::kWindow ? event : PushEvent::kDropout;
}

inline PushEvent WindowAnalyzer::Store(double t_s, double vx_mps,
                                       double vy_mps, double vz_mps) noexcept {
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
  return PushEvent::kNone;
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

  // Mean speed, summed afresh so that no rounding accumulates over a flight
  // (first: its chain of additions overlaps the work below).
  const double speed_sum = Sum(ring_speed_.data() + base, window_samples_);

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
  // The means of the missing segments' x, y and z (as Sum(x, L) / L), two
  // segments at a time.
  double* __restrict means = means_.data();
  for (int m = 0; m < missing; m += 2) {
    const int count = m + 1 < missing ? 6 : 3;
    const double* arrays[6];
    for (int a = 0; a < count; ++a) {
      const std::size_t offset = segment_offset(m + a / 3);
      const std::vector<double>& ring =
          a % 3 == 0 ? ring_x_ : a % 3 == 1 ? ring_y_ : ring_z_;
      arrays[a] = ring.data() + offset;
    }
    double sums[6];
    SumMany(arrays, count, length, sums);
    for (int a = 0; a < count; ++a) means[3 * m + a] = sums[a] / length;
  }
  // x and y of each missing segment in one complex FFT:
  // |X_k|^2 + |Y_k|^2 = (|Z_k|^2 + |Z_{L-k}|^2) / 2 for Z = FFT(x + i y).
  // The loops below take four values or bins at a time (V4), each with the
  // arithmetic of the scalar expression in its tail, so the same bits.
  for (int m = 0; m < missing; ++m) {
    const std::size_t offset = segment_offset(m);
    const double* __restrict x = ring_x_.data() + offset;
    const double* __restrict y = ring_y_.data() + offset;
    const double mean_x = means[3 * m], mean_y = means[3 * m + 1];
    WindowedPair(x, mean_x, y, mean_y, window, length, &in[0][0]);
    fftw_execute_dft(plan, in, out);
    // slot[k] = (|Z_k|^2 + |Z_{L-k}|^2) / 2 (Z_L = Z_0), four bins at a
    // time.
    double* __restrict slot = SlotPsd(slot_of(missing_[m]));
    const double power_0 = out_flat[0] * out_flat[0] + out_flat[1] * out_flat[1];
    slot[0] = 0.5 * (power_0 + power_0);
    int k = 1;
    for (; k + 4 <= bins; k += 4) {
      V4 re, im, re_r, im_r;
      LoadFourBins(out_flat, length, k, &re, &im, &re_r, &im_r);
      LOSTPLOT_STORE4(slot + k, 0.5 * ((re * re + im * im) +
                                       (re_r * re_r + im_r * im_r)));
    }
    for (; k < bins; ++k) {
      const double* z = out_flat + 2 * k;
      const double* r = out_flat + 2 * (length - k);
      slot[k] = 0.5 * ((z[0] * z[0] + z[1] * z[1]) + (r[0] * r[0] + r[1] * r[1]));
    }
  }
  // z of two missing segments a and b in one complex FFT:
  // A_k = (Z_k + conj Z_{L-k}) / 2, B_k = (Z_k - conj Z_{L-k}) / 2i.
  for (int m = 0; m < missing; m += 2) {
    const bool pair = m + 1 < missing;
    const double* __restrict a = ring_z_.data() + segment_offset(m);
    const double mean_a = means[3 * m + 2];
    const double* b = nullptr;
    double mean_b = 0.0;
    if (pair) {
      b = ring_z_.data() + segment_offset(m + 1);
      mean_b = means[3 * (m + 1) + 2];
    }
    WindowedPair(a, mean_a, b, mean_b, window, length, &in[0][0]);
    fftw_execute_dft(plan, in, out);
    // With Z_{L-k} (Z_L = Z_0): |A_k|^2 = ((Re Z_k + Re Z_{L-k})^2 +
    // (Im Z_k - Im Z_{L-k})^2) / 4, |B_k|^2 the same with the parts swapped.
    double* __restrict slot_a = SlotPsd(slot_of(missing_[m]));
    double* __restrict slot_b = pair ? SlotPsd(slot_of(missing_[m + 1])) : nullptr;
    auto scalar_bin = [&](int k) {
      const double* z = out_flat + 2 * k;
      const double* r = out_flat + 2 * (k == 0 ? 0 : length - k);
      const double sr = z[0] + r[0], di = z[1] - r[1];
      slot_a[k] = scale[k] * (slot_a[k] + 0.25 * (sr * sr + di * di));
      if (pair) {
        const double si = z[1] + r[1], dr = z[0] - r[0];
        slot_b[k] = scale[k] * (slot_b[k] + 0.25 * (si * si + dr * dr));
      }
    };
    scalar_bin(0);
    int k = 1;
    for (; k + 4 <= bins; k += 4) {
      V4 re, im, re_r, im_r;
      LoadFourBins(out_flat, length, k, &re, &im, &re_r, &im_r);
      const V4 scale_k = LOSTPLOT_LOAD4(scale + k);
      const V4 sr = re + re_r, di = im - im_r;
      LOSTPLOT_STORE4(slot_a + k, scale_k * (LOSTPLOT_LOAD4(slot_a + k) +
                                             0.25 * (sr * sr + di * di)));
      if (pair) {
        const V4 si = im + im_r, dr = re - re_r;
        LOSTPLOT_STORE4(slot_b + k, scale_k * (LOSTPLOT_LOAD4(slot_b + k) +
                                               0.25 * (si * si + dr * dr)));
      }
    }
    for (; k < bins; ++k) scalar_bin(k);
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
