// The signal geometry of a window analysis (METHOD.md, "Signal"): the
// nominal sample rate, the window, the hop, the Welch segment, the smallest
// window and the gap that resets a window. One value, embedded wherever the
// geometry is needed (AnalyzerOptions, DetectorConfig, the calibrator's and
// the statistics' options, StatsGeometry), so that it is validated, sized
// and compared in one place.
#pragma once

#include "lostplot/base/status.h"

namespace lostplot {

struct SignalOptions {
  // Nominal sample rate fs, Hz. Valid range (0, 1e5]. Options that learn the
  // rate from their input (the calibrator, the statistics builder) take 0 as
  // "the first input's NominalRateHz".
  double sample_rate_hz = 0.0;
  // Window length W, s (METHOD.md: 1 s). Valid range (0, 3600]. The window
  // holds N = max(round(W fs), min_window_samples) samples.
  double window_s = 1.0;
  // Hop H between results, s (METHOD.md: 0.1 s). Valid range (0, window_s];
  // H = max(1, round(hop_s fs)) samples.
  double hop_s = 0.1;
  // Welch segment length L, samples; 0 means max(2, floor(N / 2)). Valid
  // range [max(2, floor(N / 2)), N].
  int segment_length = 0;
  // The window grows to hold at least this many samples (METHOD.md: 20, so
  // 10 Hz logs get a 2 s window). Valid range [4, 1e7].
  int min_window_samples = 20;
  // A gap longer than this many nominal periods resets the window
  // (METHOD.md: 2.5). Valid range [1.01, 1e6].
  double max_gap_periods = 2.5;

  // Returns an error naming the first invalid field (its configuration
  // name, for example "hop_s must be in (0, window_s], got 2").
  Status Validate() const;
  // Derived sizes; valid only after Validate succeeded.
  int WindowSamples() const;  // N
  int HopSamples() const;     // H
  int SegmentLength() const;  // L
  // N / fs, s: the window actually analysed.
  double WindowSeconds() const { return WindowSamples() / sample_rate_hz; }
  // The same geometry with the window and segment written out as they are
  // analysed (window_s = N / fs, segment_length = L), as a detector config
  // records it. Valid only after Validate succeeded.
  SignalOptions Resolved() const;

  // Field-by-field equality (exact, as the values are written and read back
  // in shortest round-trip form).
  bool operator==(const SignalOptions& other) const;
  bool operator!=(const SignalOptions& other) const { return !(*this == other); }
};

}  // namespace lostplot
