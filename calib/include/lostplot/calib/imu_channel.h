// The IMU consistency channel offline: window scores of a whole stream,
// their calibration from healthy windows only, and the joint (combined)
// thresholds of two channels (detector/IMU_CONSISTENCY.md, "Calibration"
// and "Combining channels").
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "lostplot/detector/black_box_detector.h"
#include "lostplot/detector/detector_config.h"
#include "lostplot/detector/imu_consistency.h"
#include "lostplot/base/status.h"
#include "lostplot/detector/stream.h"

namespace lostplot::calib {

// The IMU score of each window of `stream` ending at the sample stamped
// t_end_s[w] (increasing, each a sample time of the stream), over the
// window's window_samples samples: ImuWindowScore of the residual
// (ComputeImuResidual) against the bias of the options.bias_horizon_s
// before. Windows without the whole baseline since the last gap score NaN. Fails as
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

// How CombinedScores joins the channels' ratios (each > 1 when that
// channel alone flags at fp_rate).
enum class CombineRule {
  // The largest ratio: flags what either channel flags (the service's
  // learning of NIS-free OR rules; the black box combines on tail
  // probabilities instead, BlackBoxCombinedScores).
  kMax,
  // The geometric mean of the ratios: the evidence of both adds (nis_imu;
  // NIS and the IMU residual both see the estimator's corrections).
  kGeometricMean,
};

// A combination of channels whose joint healthy false-positive rate is
// fp_rate once thresholded with JointThreshold. `ratios` holds one vector
// per channel, all of one length; a NaN ratio is left out (a window with
// only NaN ratios scores NaN).
std::vector<double> CombinedScores(const std::vector<std::vector<double>>& ratios,
                                   CombineRule rule);

// The joint threshold of CombinedScores over the windows labelled not
// faulty with a finite combined score.
double JointThreshold(const std::vector<double>& combined,
                      const std::vector<int8_t>& labels, double fp_rate);

// The black box's tail tables and joint threshold (IMU_CONSISTENCY.md,
// "Combining channels"): spec->velocity_tail and spec->imu_tail from the
// finite ratios of the windows labelled not faulty, then the joint
// threshold that fp_rate of those windows' BlackBoxCombined scores exceed.
// The vectors are parallel.
void CalibrateBlackBoxTails(const std::vector<double>& velocity_ratio,
                            const std::vector<double>& imu_ratio,
                            const std::vector<int8_t>& labels, double fp_rate,
                            ImuChannelSpec* spec);

// spec.Combined of each window's two ratios (parallel vectors).
std::vector<double> BlackBoxCombinedScores(const ImuChannelSpec& spec,
                                           const std::vector<double>& velocity_ratio,
                                           const std::vector<double>& imu_ratio);

// The online black-box detector's IMU calibration from healthy streams
// (every one with the IMU columns): the velocity detector of `config` and
// the IMU channel score the same windows; CalibrateImuChannel with the
// config's bin width, min_bin_windows and fp_rate; CalibrateBlackBoxTails
// over the velocity ratio (score / its bin's threshold) and the IMU ratio. Windows labelled faulty (label column, else the truth rule) are
// left out. Fails naming the stream when one has no or broken IMU columns.
Status CalibrateImuSpec(const std::vector<const VelocityStream*>& healthy,
                        const DetectorConfig& config,
                        const ImuResidualOptions& options, ImuChannelSpec* spec);

}  // namespace lostplot::calib
