// The Welch PSD of a whole log, per axis.
#pragma once

#include <cstddef>
#include <memory>
#include <string>
#include <vector>

#include "lostplot/base/status.h"
#include "lostplot/detector/stream.h"

namespace lostplot {

struct LogPsd {
  std::vector<double> frequency_hz;
  // Per-axis densities and their sum, (m/s)^2/Hz.
  std::vector<double> psd_x, psd_y, psd_z, psd_sum;
  int segments = 0;       // Segments averaged, over all gap-free runs.
  int runs = 0;           // Gap-free runs that held at least one segment.
  std::vector<Dropout> dropouts;
};

// Welch PSD (METHOD.md) of the whole stream with segments of
// `segment_length` samples at `sample_rate_hz`. Gaps longer than
// 2.5 / sample_rate_hz split the log into runs; every segment of every run is
// averaged, so a log without gaps gives exactly scipy.signal.welch.
// Fails when no run holds a whole segment.
Status ComputeLogPsd(const VelocityStream& stream, double sample_rate_hz,
                     int segment_length, LogPsd* psd);

class WelchPsd;

// The same PSD built from samples given in order, a chunk at a time, in
// memory of one segment per axis (plus the list of dropouts): what
// ComputeLogPsd gives for the whole stream, to the last bit. Not
// thread-safe.
class LogPsdBuilder {
 public:
  // Fails when the rate or the segment length is invalid.
  static Status Create(double sample_rate_hz, int segment_length,
                       std::unique_ptr<LogPsdBuilder>* builder);
  ~LogPsdBuilder();
  LogPsdBuilder(const LogPsdBuilder&) = delete;
  LogPsdBuilder& operator=(const LogPsdBuilder&) = delete;

  // Takes the next `n` samples: times (s) and velocity (m/s).
  void Add(const double* t_s, const double* vx_mps, const double* vy_mps,
           const double* vz_mps, std::size_t n);
  // The PSD of every sample added; fails (naming `source`) as ComputeLogPsd
  // does when no gap-free run holds a whole segment.
  Status Finish(const std::string& source, LogPsd* psd);

 private:
  LogPsdBuilder() = default;
  std::unique_ptr<WelchPsd> welch_;
  double max_gap_s_ = 0.0;
  std::size_t samples_ = 0;
  bool has_last_ = false;
  double last_t_s_ = 0.0;
  int run_segments_ = 0;  // Segments of the current run so far.
  // The current segment's samples so far, per axis (at most L).
  std::vector<double> x_, y_, z_;
  std::size_t fill_ = 0;
  LogPsd out_;
};

}  // namespace lostplot
