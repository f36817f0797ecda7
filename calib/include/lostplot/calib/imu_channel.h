// The IMU consistency channel offline: window scores of a whole stream,
// their calibration from healthy windows only, and the joint (combined)
// thresholds of two channels (detector/IMU_CONSISTENCY.md, "Calibration"
// and "Combining channels").
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "lostplot/detector/imu_consistency.h"
#include "lostplot/detector/status.h"
#include "lostplot/detector/stream.h"

namespace lostplot::calib {

// The IMU score of each window of `stream` ending at the sample stamped
// t_end_s[w] (increasing, each a sample time of the stream), over the
// window's window_samples samples: ImuWindowScore of the residual
// (ComputeImuResidual). Windows crossing a gap score NaN. Fails as
// ComputeImuResidual does, or when a t_end is not a sample time.
Status ImuWindowScores(const VelocityStream& stream,
                       const ImuResidualOptions& options,
                       double max_gap_periods, int window_samples,
                       const std::vector<double>& t_end_s,
                       std::vector<double>* scores);

// The calibrated IMU channel: per speed bin the median healthy score and
// one pooled threshold on score / median.
struct ImuCalibration {
  // Width of the speed bins, m/s (the velocity channel's).
  double bin_width_mps = 0.1;
  // Per bin b covering [b w, (b + 1) w): the median healthy score,
  // (m/s^2)^2, and whether it was taken from another bin (fewer than
  // min_bin_windows windows of its own). Speeds past the table take the
  // last bin.
  std::vector<double> bin_median_m2_s4;
  std::vector<uint8_t> extrapolated;
  // The value that fp_rate of the healthy windows' score / median exceed.
  double threshold = 0.0;
  // Healthy windows used.
  std::int64_t healthy_windows = 0;

  // score / median of the speed's bin / threshold: > 1 means flagged; NaN
  // for a NaN score.
  double Ratio(double score_m2_s4, double speed_mps) const;
};

// Calibrates from the windows whose label is not faulty (unknown counts as
// healthy, as for the velocity channel) and whose score is finite. Bins with
// fewer than min_bin_windows such windows take the median of the nearest
// populated bin below (the lowest populated bin for bins below it). Fails
// when no bin has min_bin_windows windows. The vectors are parallel.
Status CalibrateImuChannel(const std::vector<double>& scores_m2_s4,
                           const std::vector<double>& speeds_mps,
                           const std::vector<int8_t>& labels,
                           double bin_width_mps, int min_bin_windows,
                           double fp_rate, ImuCalibration* calibration);

// A combination of channels whose joint healthy false-positive rate is
// fp_rate: each window's combined score is the largest of its channels'
// ratios (each > 1 when that channel alone flags); the joint threshold is
// the value that fp_rate of the healthy windows' combined scores exceed.
// `ratios` holds one vector per channel, parallel to `labels`; a NaN ratio
// is left out of the maximum (a window with only NaN scores NaN).
std::vector<double> CombinedScores(const std::vector<std::vector<double>>& ratios);

// The joint threshold of CombinedScores over the windows labelled not
// faulty with a finite combined score.
double JointThreshold(const std::vector<double>& combined,
                      const std::vector<int8_t>& labels, double fp_rate);

}  // namespace lostplot::calib
