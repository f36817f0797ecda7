// The Welch PSD of a whole log, per axis.
#pragma once

#include <vector>

#include "lostplot/detector/status.h"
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

}  // namespace lostplot
