#include "lostplot/detector/sample_rate_monitor.h"

#include <algorithm>
#include <cmath>

#include "lostplot/detector/detector_config.h"
#include "lostplot/detector/stream.h"

namespace lostplot {

SampleRateMonitor::SampleRateMonitor(double config_rate_hz, int intervals)
    : config_rate_hz_(config_rate_hz),
      ring_(static_cast<std::size_t>(std::max(3, intervals)), 0.0),
      scratch_(ring_.size(), 0.0) {}

void SampleRateMonitor::Reset() noexcept {
  next_ = filled_ = since_check_ = 0;
  has_last_ = false;
  rate_hz_ = 0.0;
  state_ = State::kUnknown;
}

bool SampleRateMonitor::Push(double t_s) noexcept {
  if (!has_last_) {
    has_last_ = true;
    last_t_s_ = t_s;
    return false;
  }
  const double dt = t_s - last_t_s_;
  last_t_s_ = t_s;
  if (!(dt > 0.0)) return false;
  const int size = static_cast<int>(ring_.size());
  ring_[next_] = dt;
  next_ = next_ + 1 == size ? 0 : next_ + 1;
  if (filled_ < size) ++filled_;
  ++since_check_;
  if (filled_ < size || (state_ != State::kUnknown && since_check_ < std::max(1, size / 4))) {
    return false;
  }
  since_check_ = 0;
  // The median interval, as MedianSampleRateHz takes it over a whole file.
  std::copy(ring_.begin(), ring_.end(), scratch_.begin());
  const int mid = size / 2;
  std::nth_element(scratch_.begin(), scratch_.begin() + mid, scratch_.end());
  double median = scratch_[mid];
  if (size % 2 == 0) {
    median = 0.5 * (median + *std::max_element(scratch_.begin(), scratch_.begin() + mid));
  }
  // The nominal rate, as a whole file's is named (clock rounding).
  const double rate = NominalRateHz(1.0 / median);
  rate_hz_ = rate;
  const bool match = std::fabs(rate - config_rate_hz_) <= kSampleRateTolerance * config_rate_hz_;
  const State state = match ? State::kMatch : State::kMismatch;
  const bool changed = state != state_;
  state_ = state;
  return changed;
}

const char* SampleRateStateName(SampleRateMonitor::State state) {
  switch (state) {
    case SampleRateMonitor::State::kUnknown: return "unknown";
    case SampleRateMonitor::State::kMatch: return "match";
    case SampleRateMonitor::State::kMismatch: return "mismatch";
  }
  return "?";
}

}  // namespace lostplot
