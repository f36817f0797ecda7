// The streaming window analyzer: one sample at a time in, every hop a window
// result out (METHOD.md, "Signal" and "PSD").
//
// Windows hold the last N = max(round(window_s fs), min_window_samples)
// samples; after the first full window a result comes every
// H = max(1, round(hop_s fs)) samples. Each result has the window's Welch PSD
// of the velocity vector (the sum of the three axes' PSDs), its total power,
// band metrics over a configurable band and the mean speed |v|.
//
// Samples are taken as uniformly spaced at fs. A gap longer than
// max_gap_periods / fs resets the window (a dropout, never a failure); a
// sample with a non-finite value or a time not after the previous one is
// rejected and leaves the analyzer unchanged.
//
// Real-time contract: every buffer, the FFTW plan and the segment cache are
// allocated in Create. Push allocates nothing, takes no lock, throws nothing
// and does no I/O. An analyzer is not thread-safe; use one per stream.
//
// Segment reuse: segments start at multiples of g = gcd(H, L - L/2) samples
// since the reset; with H = g h, windows share segments when h < M (at the
// defaults window k's third segment is window k+5's first), and then each
// segment's periodogram is computed once and kept in a small cache (at most
// kMaxCacheBytes). Where no two windows share a segment (h >= M), or the
// cache would be larger, every window transforms its own M segments, as a
// from-scratch Welch does. Two real segments are transformed with one
// complex FFT (x + i y), which halves the FFT work. Either way the result
// equals a from-scratch Welch of each axis to rounding (tested to 1e-12
// relative on every bin).
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <vector>

#include "lostplot/base/status.h"
#include "lostplot/detector/band_metrics.h"
#include "lostplot/detector/signal_options.h"
#include "lostplot/detector/stream.h"
#include "lostplot/detector/welch.h"

namespace lostplot {

struct AnalyzerOptions {
  // The signal geometry: rate, window, hop, segment, smallest window and
  // gap periods (see SignalOptions for units and ranges).
  SignalOptions signal;
  // Band for the metrics in each result, Hz; a negative upper edge means
  // fs / 2. Valid: 0 <= low <= high.
  double band_low_hz = 0.0;
  double band_high_hz = -1.0;
  // Whether each result carries band metrics over [band_low_hz,
  // band_high_hz] (centroid, bandwidth and entropy cost about as much as
  // the PSD itself; the detector and calibration need only the PSD).
  bool compute_band_metrics = true;

  // Returns an error naming the first invalid field (the signal's first).
  Status Validate() const;
  // Derived sizes (valid only after Validate succeeded): see SignalOptions.
  int WindowSamples() const { return signal.WindowSamples(); }      // N
  int HopSamples() const { return signal.HopSamples(); }            // H
  int SegmentLength() const { return signal.SegmentLength(); }      // L
  double WindowSeconds() const { return signal.WindowSeconds(); }
};

// What one Push did.
enum class PushEvent : uint8_t {
  kNone = 0,   // Sample taken; no window completed.
  kWindow,     // Sample taken and a window completed: see result().
  kDropout,    // A gap preceded this sample: the window was reset and this
               // sample starts a new one.
  kRejected,   // Non-finite value or non-increasing time: sample dropped.
};

// One window's analysis. `psd` points into the analyzer and is valid until
// the next Push.
struct WindowResult {
  double t_start_s = 0.0;   // Time of the window's first sample.
  double t_end_s = 0.0;     // Time of the window's last sample.
  double speed_mps = 0.0;   // Mean |v| over the window.
  double total_power = 0.0; // Power over [0, fs/2], (m/s)^2.
  BandMetrics band;         // Metrics over the configured band (zeros
                            // unless compute_band_metrics).
  const double* psd = nullptr;  // bins values, (m/s)^2/Hz, sum of 3 axes.
  int bins = 0;
  double bin_width_hz = 0.0;
  int segments = 0;         // M
  // Index (0-based, counting every accepted sample) of the window's last
  // sample.
  std::int64_t end_index = 0;
};

class WindowAnalyzer {
 public:
  // Validates `options` and allocates everything the analyzer will use.
  static Status Create(const AnalyzerOptions& options,
                       std::unique_ptr<WindowAnalyzer>* analyzer);
  ~WindowAnalyzer();
  WindowAnalyzer(const WindowAnalyzer&) = delete;
  WindowAnalyzer& operator=(const WindowAnalyzer&) = delete;

  // Takes one sample: time (s) and body-frame velocity (m/s).
  PushEvent Push(double t_s, double vx_mps, double vy_mps,
                 double vz_mps) noexcept;

  // The last completed window (after Push returned kWindow).
  const WindowResult& result() const { return result_; }

  // Forgets all samples (as after a dropout). Allocates nothing.
  void Reset() noexcept;

  const AnalyzerOptions& options() const { return options_; }
  const WelchGeometry& geometry() const { return geometry_; }
  int window_samples() const { return window_samples_; }
  int hop_samples() const { return hop_samples_; }
  // Samples since the last reset (saturates at N).
  int fill() const;
  // Whether windows share Welch segments and the analyzer keeps each
  // segment's periodogram for the windows after (see "Segment reuse").
  bool reuses_segments() const { return reuse_; }
  // Segments transformed per window once the window is full (M when no
  // segment is shared).
  int new_segments_per_window() const { return new_segments_; }

  // The segment cache is kept only when it fits in this many bytes; larger
  // geometries take the fallback (every window transforms its M segments).
  static constexpr std::int64_t kMaxCacheBytes = 16 << 20;

 private:
  explicit WindowAnalyzer(const AnalyzerOptions& options);
  // Push's parts: after a gap (the reset, then Store), and the store of an
  // accepted sample (with the window it completes).
  PushEvent PushAfterGap(double t_s, double vx_mps, double vy_mps,
                         double vz_mps) noexcept;
  PushEvent Store(double t_s, double vx_mps, double vy_mps,
                  double vz_mps) noexcept;
  void ComputeWindow() noexcept;
  double* SlotPsd(int slot) { return slot_psd_.data() + slot * geometry_.bins; }

  AnalyzerOptions options_;
  WelchGeometry geometry_;
  int window_samples_ = 0;  // N
  int hop_samples_ = 0;     // H
  int segments_ = 0;        // M
  int position_step_ = 0;   // gcd(H, step): segment starts are multiples
  int slots_ = 0;
  bool reuse_ = false;      // segment cache in use
  int new_segments_ = 0;    // segments transformed per full window
  double band_high_hz_ = 0.0;

  // Mirrored rings (2 N values each): sample c sits at c % N and c % N + N;
  // times only at c % N (N values).
  std::vector<double> ring_t_, ring_x_, ring_y_, ring_z_, ring_speed_;
  std::int64_t count_ = 0;        // Samples since reset.
  int ring_at_ = 0;               // count_ % N, kept without division.
  int until_window_ = 0;          // Samples still needed for the next window.
  std::int64_t accepted_ = 0;     // Samples accepted in all.
  bool has_last_ = false;
  double last_t_s_ = 0.0;
  double max_gap_s_ = 0.0;

  // Segment cache: tag = start position since reset (or -1), periodogram
  // already scaled to a density.
  std::vector<std::int64_t> slot_tag_;
  std::vector<double> slot_psd_;
  std::vector<int> missing_;
  std::vector<double> means_;      // x, y, z mean of each missing segment
  std::vector<int> segment_slot_;  // slot of each segment of this window
  int window_slot_ = 0;   // Slot of the next window's first segment.
  int hop_slots_ = 0;     // H / g
  int step_slots_ = 0;    // (L - L/2) / g

  std::vector<double> window_;  // periodic Hann
  std::vector<double> scale_;   // c_k / (fs U) per bin
  void* fft_in_ = nullptr;      // fftw_complex[L]
  void* fft_out_ = nullptr;     // fftw_complex[L]
  void* plan_ = nullptr;        // fftw_plan, complex forward

  std::vector<double> psd_;
  WindowResult result_;
};

// A window of a whole-stream analysis.
struct WindowRecord {
  double t_start_s = 0.0;
  double t_end_s = 0.0;
  double speed_mps = 0.0;
  double total_power = 0.0;
  BandMetrics band;
  std::int64_t end_index = 0;  // Index into the stream of the last sample.
};

// The windows of a whole stream, with their PSDs when asked for.
struct StreamAnalysis {
  std::vector<WindowRecord> windows;
  // windows.size() x bins values, row-major, when keep_psd was set.
  std::vector<double> psd;
  int bins = 0;
  double bin_width_hz = 0.0;
  std::vector<Dropout> dropouts;
  std::size_t rejected = 0;
  const double* Psd(std::size_t window) const {
    return psd.data() + window * bins;
  }
};

// Runs a WindowAnalyzer over every sample of `stream`.
Status AnalyzeStream(const VelocityStream& stream,
                     const AnalyzerOptions& options, bool keep_psd,
                     StreamAnalysis* analysis);

}  // namespace lostplot
