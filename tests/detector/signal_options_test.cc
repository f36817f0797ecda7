// Tests of the one signal geometry: validation naming the field, the
// window/hop/segment sample counts of METHOD.md, Resolved and equality.
#include "lostplot/detector/signal_options.h"

#include <gtest/gtest.h>

#include <vector>

#include "lostplot/detector/detector_config.h"
#include "lostplot/detector/stream.h"
#include "lostplot/detector/window_analyzer.h"

namespace lostplot {
namespace {

SignalOptions At(double rate_hz) {
  SignalOptions s;
  s.sample_rate_hz = rate_hz;
  return s;
}

TEST(SignalOptionsTest, SizesFollowMethod) {
  // 100 Hz, W = 1 s, H = 0.1 s: N = 100, H = 10, L = N / 2 = 50.
  const SignalOptions s = At(100.0);
  ASSERT_TRUE(s.Validate().ok());
  EXPECT_EQ(s.WindowSamples(), 100);
  EXPECT_EQ(s.HopSamples(), 10);
  EXPECT_EQ(s.SegmentLength(), 50);
  EXPECT_DOUBLE_EQ(s.WindowSeconds(), 1.0);
  // 10 Hz: the window grows to min_window_samples = 20 samples (2 s).
  const SignalOptions slow = At(10.0);
  EXPECT_EQ(slow.WindowSamples(), 20);
  EXPECT_EQ(slow.HopSamples(), 1);
  EXPECT_DOUBLE_EQ(slow.WindowSeconds(), 2.0);
  // A hop shorter than a period is one sample.
  SignalOptions fine = At(5.0);
  fine.hop_s = 0.01;
  EXPECT_EQ(fine.HopSamples(), 1);
}

TEST(SignalOptionsTest, ResolvedWritesOutWindowAndSegment) {
  const SignalOptions r = At(10.0).Resolved();
  EXPECT_DOUBLE_EQ(r.window_s, 2.0);
  EXPECT_EQ(r.segment_length, 10);
  EXPECT_EQ(r.WindowSamples(), At(10.0).WindowSamples());
  EXPECT_EQ(r.Resolved(), r);  // Idempotent.
}

TEST(SignalOptionsTest, ValidateNamesTheField) {
  SignalOptions s = At(0.0);
  EXPECT_EQ(s.Validate().message(), "sample_rate_hz must be in (0, 100000], got 0");
  s = At(100.0);
  s.hop_s = 2.0;
  EXPECT_EQ(s.Validate().message(), "hop_s must be in (0, window_s], got 2");
  s = At(100.0);
  s.segment_length = 10;
  EXPECT_EQ(s.Validate().message(),
            "segment_length must be 0 (N/2) or in [50, 100] for a window of "
            "100 samples, got 10");
  s = At(100.0);
  s.max_gap_periods = 1.0;
  EXPECT_EQ(s.Validate().message(), "max_gap_periods must be in [1.01, 1e6], got 1");
  s = At(100.0);
  s.min_window_samples = 3;
  EXPECT_FALSE(s.Validate().ok());
}

TEST(SignalOptionsTest, EqualityIsFieldByField) {
  SignalOptions a = At(100.0), b = At(100.0);
  EXPECT_EQ(a, b);
  b.max_gap_periods = 3.0;
  EXPECT_NE(a, b);
  b = a;
  b.min_window_samples = 21;
  EXPECT_NE(a, b);
}

TEST(SignalOptionsTest, AnalyzerAndConfigShareTheGeometry) {
  // GIVEN a config's signal WHEN made into analyzer options THEN the same
  // geometry and sizes, and the config's validation reports the signal's
  // message under its key.
  DetectorConfig config;
  config.signal = At(200.0).Resolved();
  const AnalyzerOptions a = config.ToAnalyzerOptions();
  EXPECT_EQ(a.signal, config.signal);
  EXPECT_EQ(a.WindowSamples(), 200);
  config.signal.hop_s = 5.0;
  const Status status = config.Validate();
  EXPECT_EQ(status.message(), "key 'signal': hop_s must be in (0, window_s], got 5");
}

// The one nominal-rate rule: within 1e-4 of an integer is that integer.
TEST(NominalRateTest, RoundsWithin100PpmOnly) {
  // EuRoC's ground truth: a median interval 23 ppm longer than 5 ms.
  EXPECT_EQ(NominalRateHz(199.99542246805265), 200.0);
  EXPECT_EQ(NominalRateHz(100.0099), 100.0);
  EXPECT_EQ(NominalRateHz(100.0101), 100.0101);
  EXPECT_EQ(NominalRateHz(199.9), 199.9);
  EXPECT_EQ(NominalRateHz(0.0), 0.0);
  EXPECT_EQ(NominalRateHz(0.3), 0.3);  // Nearest integer 0: kept.
  // The median of a 1 kHz clock with nanosecond stamps.
  std::vector<double> t;
  for (int i = 0; i < 1000; ++i) t.push_back(5.0 + i * 0.001000003);
  EXPECT_EQ(NominalRateHz(MedianSampleRateHz(t)), 1000.0);
}

}  // namespace
}  // namespace lostplot
