// The live sample-rate check (issue 20): file mode refuses an input whose
// median rate differs from the config's by more than kSampleRateTolerance;
// a live stream (`detect -`, `serve`, the ROS node) has no whole file, so
// this watches the median interval of its last samples and says when it
// matches the config, with the same tolerance.
//
// Real-time contract: the constructor allocates the interval ring; Push
// allocates nothing, takes no lock and throws nothing. Not thread-safe.
#pragma once

#include <cstdint>
#include <vector>

namespace lostplot {

class SampleRateMonitor {
 public:
  enum class State : uint8_t {
    kUnknown = 0,  // Fewer than `intervals` intervals seen since the start.
    kMatch,        // The median rate is within the tolerance of the config's.
    kMismatch,     // It is not: the detector's windows are not what was
                   // calibrated, so its decisions must not pass as healthy.
  };

  // `config_rate_hz` > 0 is the detector config's rate; the median is taken
  // over the last `intervals` (>= 3) sample intervals and re-evaluated every
  // `intervals / 4` samples, so a changed rate shows within about 1.25
  // `intervals` samples.
  explicit SampleRateMonitor(double config_rate_hz, int intervals = 32);

  // Takes the time of an accepted sample (s, increasing). Returns true when
  // state() changed with it.
  bool Push(double t_s) noexcept;

  State state() const { return state_; }
  // The last median rate, Hz (0 before the first evaluation).
  double rate_hz() const { return rate_hz_; }
  double config_rate_hz() const { return config_rate_hz_; }
  // Forgets the samples (for example after a config switch); allocates
  // nothing.
  void Reset() noexcept;
  void set_config_rate_hz(double rate_hz) noexcept { config_rate_hz_ = rate_hz; }

 private:
  double config_rate_hz_;
  std::vector<double> ring_;
  std::vector<double> scratch_;
  int next_ = 0;
  int filled_ = 0;
  int since_check_ = 0;
  bool has_last_ = false;
  double last_t_s_ = 0.0;
  double rate_hz_ = 0.0;
  State state_ = State::kUnknown;
};

// "unknown", "match", "mismatch".
const char* SampleRateStateName(SampleRateMonitor::State state);

}  // namespace lostplot
