#include "lostplot/detector/signal_options.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "lostplot/base/number_format.h"

namespace lostplot {

Status SignalOptions::Validate() const {
  if (!(sample_rate_hz > 0.0 && sample_rate_hz <= 1e5)) {
    return Status::Invalid("sample_rate_hz must be in (0, 100000], got " +
                           FormatNumber(sample_rate_hz));
  }
  if (!(window_s > 0.0 && window_s <= 3600.0)) {
    return Status::Invalid("window_s must be in (0, 3600], got " +
                           FormatNumber(window_s));
  }
  if (!(hop_s > 0.0 && hop_s <= window_s)) {
    return Status::Invalid("hop_s must be in (0, window_s], got " +
                           FormatNumber(hop_s));
  }
  if (min_window_samples < 4 || min_window_samples > 10000000) {
    return Status::Invalid("min_window_samples must be in [4, 1e7], got " +
                           std::to_string(min_window_samples));
  }
  const double n = std::max(std::round(window_s * sample_rate_hz),
                            static_cast<double>(min_window_samples));
  if (n > 1e7) {
    return Status::Invalid("the window holds " + FormatNumber(n) +
                           " samples; at most 1e7 are allowed");
  }
  const int window = static_cast<int>(n);
  if (segment_length != 0 &&
      (segment_length < std::max(2, window / 2) || segment_length > window)) {
    return Status::Invalid("segment_length must be 0 (N/2) or in [" +
                           std::to_string(std::max(2, window / 2)) + ", " +
                           std::to_string(window) + "] for a window of " +
                           std::to_string(window) + " samples, got " +
                           std::to_string(segment_length));
  }
  if (!(max_gap_periods >= 1.01 && max_gap_periods <= 1e6)) {
    return Status::Invalid("max_gap_periods must be in [1.01, 1e6], got " +
                           FormatNumber(max_gap_periods));
  }
  return Status::Ok();
}

int SignalOptions::WindowSamples() const {
  return static_cast<int>(std::max(std::round(window_s * sample_rate_hz),
                                   static_cast<double>(min_window_samples)));
}

int SignalOptions::HopSamples() const {
  return std::max(1, static_cast<int>(std::round(hop_s * sample_rate_hz)));
}

int SignalOptions::SegmentLength() const {
  return segment_length != 0 ? segment_length
                             : std::max(2, WindowSamples() / 2);
}

SignalOptions SignalOptions::Resolved() const {
  SignalOptions resolved = *this;
  resolved.window_s = WindowSeconds();
  resolved.segment_length = SegmentLength();
  return resolved;
}

bool SignalOptions::operator==(const SignalOptions& o) const {
  return sample_rate_hz == o.sample_rate_hz && window_s == o.window_s &&
         hop_s == o.hop_s && segment_length == o.segment_length &&
         min_window_samples == o.min_window_samples &&
         max_gap_periods == o.max_gap_periods;
}

}  // namespace lostplot
