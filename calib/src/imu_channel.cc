#include "lostplot/calib/imu_channel.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "lostplot/calib/calibrator.h"
#include "lostplot/calib/comparison.h"
#include "lostplot/base/number_format.h"

namespace lostplot::calib {
namespace {

// The most speed bins the IMU calibration keeps (10 km/s at 0.1 m/s bins;
// 2.4 MB of empty bins at most).
constexpr int kMaxImuSpeedBins = 100000;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

double Median(std::vector<double> values) {
  const std::size_t n = values.size();
  std::sort(values.begin(), values.end());
  return n % 2 ? values[n / 2] : 0.5 * (values[n / 2 - 1] + values[n / 2]);
}

}  // namespace

Status ImuWindowScores(const VelocityStream& stream,
                       const ImuResidualOptions& options,
                       double max_gap_periods, int window_samples,
                       const std::vector<double>& t_end_s,
                       std::vector<double>* scores) {
  std::vector<double> residual[3];
  LOSTPLOT_RETURN_IF_ERROR(
      ComputeImuResidual(stream, options, max_gap_periods, residual));
  scores->assign(t_end_s.size(), kNaN);
  const int baseline_samples = ImuBaselineSamples(
      options, MedianSampleRateHz(stream.t_s), window_samples);
  auto at = stream.t_s.begin();
  for (std::size_t w = 0; w < t_end_s.size(); ++w) {
    at = std::lower_bound(at, stream.t_s.end(), t_end_s[w]);
    if (at == stream.t_s.end() || *at != t_end_s[w]) {
      return Status::Invalid(stream.source + ": window end " +
                             FormatNumber(t_end_s[w]) +
                             " s is not a sample time");
    }
    (*scores)[w] = ImuWindowScore(residual, at - stream.t_s.begin(),
                                  window_samples, baseline_samples);
  }
  return Status::Ok();
}

double ImuCalibration::Ratio(double score_m2_s4, double speed_mps) const {
  return ImuBinRatio(bin_median_m2_s4, bin_width_mps, threshold, score_m2_s4,
                     speed_mps);
}

Status CalibrateImuChannel(const std::vector<double>& scores_m2_s4,
                           const std::vector<double>& speeds_mps,
                           const std::vector<int8_t>& labels,
                           double bin_width_mps, int min_bin_windows,
                           double fp_rate, ImuCalibration* calibration) {
  if (!(bin_width_mps > 0.0) || min_bin_windows < 1 || !(fp_rate > 0.0) ||
      !(fp_rate < 1.0)) {
    return Status::Invalid("IMU calibration: bin width " +
                           FormatNumber(bin_width_mps) + ", min_bin_windows " +
                           std::to_string(min_bin_windows) + ", fp_rate " +
                           FormatNumber(fp_rate) + " out of range");
  }
  // Healthy windows by speed bin.
  std::vector<std::vector<double>> by_bin;
  std::vector<std::size_t> healthy;
  for (std::size_t i = 0; i < scores_m2_s4.size(); ++i) {
    if (labels[i] == kLabelFaulty || !std::isfinite(scores_m2_s4[i]) ||
        !std::isfinite(speeds_mps[i])) {
      continue;
    }
    // Range-checked (issue 20): speeds past the last of kMaxImuSpeedBins
    // pool in it, as lookups beyond the table take the last bin.
    const int bin = SaturatingInt(std::floor(speeds_mps[i] / bin_width_mps), 0,
                                  kMaxImuSpeedBins - 1);
    if (bin >= static_cast<int>(by_bin.size())) by_bin.resize(bin + 1);
    by_bin[bin].push_back(scores_m2_s4[i]);
    healthy.push_back(i);
  }
  ImuCalibration c;
  c.bin_width_mps = bin_width_mps;
  c.bin_median_m2_s4.assign(by_bin.size(), kNaN);
  c.extrapolated.assign(by_bin.size(), 1);
  int lowest = -1;
  for (std::size_t b = 0; b < by_bin.size(); ++b) {
    if (static_cast<int>(by_bin[b].size()) < min_bin_windows) continue;
    c.bin_median_m2_s4[b] = Median(by_bin[b]);
    c.extrapolated[b] = 0;
    if (lowest < 0) lowest = static_cast<int>(b);
  }
  if (lowest < 0) {
    return Status::Input("IMU calibration: no speed bin has " +
                         std::to_string(min_bin_windows) +
                         " healthy windows with IMU scores (" +
                         std::to_string(healthy.size()) + " in all)");
  }
  // Fallback: nearest populated bin below, the lowest for bins below it.
  for (std::size_t b = 0; b < by_bin.size(); ++b) {
    if (!c.extrapolated[b]) continue;
    c.bin_median_m2_s4[b] = static_cast<int>(b) < lowest
                                ? c.bin_median_m2_s4[lowest]
                                : c.bin_median_m2_s4[b - 1];
  }
  // Pooled threshold on score / median.
  std::vector<double> normalised;
  normalised.reserve(healthy.size());
  c.threshold = 1.0;
  for (std::size_t i : healthy) {
    normalised.push_back(c.Ratio(scores_m2_s4[i], speeds_mps[i]));
  }
  c.threshold = ExceedanceThreshold(normalised, fp_rate);
  c.healthy_windows = static_cast<std::int64_t>(healthy.size());
  if (!(c.threshold > 0.0)) {
    return Status::Input("IMU calibration: the healthy scores are all zero");
  }
  *calibration = std::move(c);
  return Status::Ok();
}

std::vector<double> CombinedScores(const std::vector<std::vector<double>>& ratios,
                                   CombineRule rule) {
  const std::size_t n = ratios.empty() ? 0 : ratios[0].size();
  std::vector<double> combined(n, kNaN);
  for (std::size_t i = 0; i < n; ++i) {
    double best = kNaN, log_sum = 0.0;
    int count = 0;
    for (const auto& channel : ratios) {
      const double r = channel[i];
      if (!std::isfinite(r)) continue;
      if (!(r <= best)) best = r;
      log_sum += std::log(std::max(r, 1e-300));
      ++count;
    }
    if (count == 0) continue;
    combined[i] = rule == CombineRule::kMax ? best : std::exp(log_sum / count);
  }
  return combined;
}

double JointThreshold(const std::vector<double>& combined,
                      const std::vector<int8_t>& labels, double fp_rate) {
  std::vector<double> healthy;
  for (std::size_t i = 0; i < combined.size(); ++i) {
    if (labels[i] != kLabelFaulty && std::isfinite(combined[i])) {
      healthy.push_back(combined[i]);
    }
  }
  return ExceedanceThreshold(healthy, fp_rate);
}

void CalibrateBlackBoxTails(const std::vector<double>& velocity_ratio,
                            const std::vector<double>& imu_ratio,
                            const std::vector<int8_t>& labels, double fp_rate,
                            ImuChannelSpec* spec) {
  std::vector<std::pair<double, std::uint64_t>> v, m;
  for (std::size_t i = 0; i < labels.size(); ++i) {
    if (labels[i] == kLabelFaulty) continue;
    if (std::isfinite(velocity_ratio[i])) v.push_back({velocity_ratio[i], 1});
    if (std::isfinite(imu_ratio[i])) m.push_back({imu_ratio[i], 1});
  }
  spec->velocity_tail = TailTable::FromWeighted(std::move(v));
  spec->imu_tail = TailTable::FromWeighted(std::move(m));
  spec->joint_threshold = JointThreshold(
      BlackBoxCombinedScores(*spec, velocity_ratio, imu_ratio), labels, fp_rate);
}

std::vector<double> BlackBoxCombinedScores(const ImuChannelSpec& spec,
                                           const std::vector<double>& velocity_ratio,
                                           const std::vector<double>& imu_ratio) {
  std::vector<double> combined(velocity_ratio.size());
  for (std::size_t i = 0; i < combined.size(); ++i) {
    combined[i] = spec.Combined(velocity_ratio[i], imu_ratio[i]);
  }
  return combined;
}

Status CalibrateImuSpec(const std::vector<const VelocityStream*>& healthy,
                        const DetectorConfig& config,
                        const ImuResidualOptions& options, ImuChannelSpec* spec) {
  AnalyzerOptions analyzer = config.ToAnalyzerOptions();
  LOSTPLOT_RETURN_IF_ERROR(analyzer.Validate());
  const int window_samples = analyzer.WindowSamples();
  ComparisonWindows windows;
  std::vector<double> scores;
  for (std::size_t i = 0; i < healthy.size(); ++i) {
    const VelocityStream& stream = *healthy[i];
    const std::size_t before = windows.size();
    LOSTPLOT_RETURN_IF_ERROR(AppendComparisonWindows(
        stream, config, LabelOptions(), static_cast<int>(i), &windows));
    const std::vector<double> t_end(windows.t_end_s.begin() + before,
                                    windows.t_end_s.end());
    std::vector<double> own;
    LOSTPLOT_RETURN_IF_ERROR(ImuWindowScores(
        stream, options, config.signal.max_gap_periods, window_samples, t_end, &own));
    scores.insert(scores.end(), own.begin(), own.end());
  }
  ImuCalibration imu;
  LOSTPLOT_RETURN_IF_ERROR(CalibrateImuChannel(
      scores, windows.speed_mps, windows.label, config.bin_width_mps,
      static_cast<int>(config.min_bin_windows), config.fp_rate, &imu));
  std::vector<double> velocity_ratio(windows.size()), imu_ratio(windows.size());
  for (std::size_t i = 0; i < windows.size(); ++i) {
    velocity_ratio[i] = windows.spectral_score[i] / windows.spectral_threshold[i];
    imu_ratio[i] = imu.Ratio(scores[i], windows.speed_mps[i]);
  }
  ImuChannelSpec made;
  made.residual = options;
  made.bin_width_mps = imu.bin_width_mps;
  made.bin_median_m2_s4 = imu.bin_median_m2_s4;
  made.bin_extrapolated = imu.extrapolated;
  made.healthy_windows = imu.healthy_windows;
  made.threshold = imu.threshold;
  CalibrateBlackBoxTails(velocity_ratio, imu_ratio, windows.label, config.fp_rate, &made);
  LOSTPLOT_RETURN_IF_ERROR(made.Validate());
  *spec = std::move(made);
  return Status::Ok();
}

}  // namespace lostplot::calib
