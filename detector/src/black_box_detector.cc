#include "lostplot/detector/black_box_detector.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "lostplot/base/number_format.h"

namespace lostplot {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// Decades of the tail table's end used for its slope past the end.
constexpr double kTailSlopeDecades = 1.0;

}  // namespace

double TailTable::Log10Exceedance(double ratio) const noexcept {
  if (std::isnan(ratio) || log10_ratio.empty()) return kNaN;
  const double x = ratio > 0.0 ? std::log10(ratio) : -INFINITY;
  const std::vector<double>& t = log10_ratio;
  if (!(x > t[0])) return 0.0;
  // The largest k with t[k] <= x.
  const std::size_t k =
      static_cast<std::size_t>(std::upper_bound(t.begin(), t.end(), x) - t.begin()) - 1;
  const std::size_t last = t.size() - 1;
  if (k < last) {
    return -step_decades * (k + (x - t[k]) / (t[k + 1] - t[k]));
  }
  // Past the end: the slope of the table's last decade (or what it has).
  const std::size_t m = std::min<std::size_t>(
      last, static_cast<std::size_t>(std::lround(kTailSlopeDecades / step_decades)));
  const double rise = m > 0 ? t[last] - t[last - m] : 0.0;
  const double slope = rise > 0.0 ? m * step_decades / rise : 1.0;
  if (std::isinf(x)) return -INFINITY;
  return -step_decades * last - (x - t[last]) * slope;
}

TailTable TailTable::FromWeighted(std::vector<std::pair<double, std::uint64_t>> ratios,
                                  double step_decades) {
  TailTable table;
  table.step_decades = step_decades;
  std::vector<std::pair<double, std::uint64_t>> kept;
  kept.reserve(ratios.size());
  std::uint64_t n = 0;
  for (const auto& r : ratios) {
    if (!std::isfinite(r.first) || r.second == 0) continue;
    kept.push_back(r);
    n += r.second;
  }
  if (n == 0) return table;
  // Largest first: entry k is the ceil(f_k n)-th largest ratio.
  std::sort(kept.begin(), kept.end(),
            [](const auto& a, const auto& b) { return a.first > b.first; });
  const int entries = 1 + static_cast<int>(std::floor(
                              std::log10(static_cast<double>(n)) / step_decades + 1e-9));
  table.log10_ratio.assign(entries, 0.0);
  std::size_t at = 0;
  std::uint64_t reached = kept[0].second;  // windows at or above kept[at]
  for (int k = entries - 1; k >= 0; --k) {
    const double fraction = std::pow(10.0, -k * step_decades);
    const std::uint64_t rank = std::max<std::uint64_t>(
        1, static_cast<std::uint64_t>(std::ceil(fraction * n - 1e-9 * n)));
    while (reached < rank) reached += kept[++at].second;
    const double value = kept[at].first;
    table.log10_ratio[k] = value > 0.0 ? std::log10(value) : -300.0;
  }
  return table;
}

Status TailTable::Validate(const std::string& name) const {
  if (!(step_decades > 0.0 && step_decades <= 1.0)) {
    return Status::Config(name + ": tail step must be in (0, 1] decades, got " +
                          FormatNumber(step_decades));
  }
  if (log10_ratio.empty()) return Status::Config(name + ": no entries");
  for (std::size_t k = 0; k < log10_ratio.size(); ++k) {
    if (!std::isfinite(log10_ratio[k]) || (k > 0 && log10_ratio[k] < log10_ratio[k - 1])) {
      return Status::Config(name + "[" + std::to_string(k) +
                            "] must be finite and >= the entry before, got " +
                            FormatNumber(log10_ratio[k]));
    }
  }
  return Status::Ok();
}

double BlackBoxCombined(const TailTable& velocity_tail, const TailTable& imu_tail,
                        double velocity_ratio, double imu_ratio) noexcept {
  const double lv = velocity_tail.Log10Exceedance(velocity_ratio);
  const double li = imu_tail.Log10Exceedance(imu_ratio);
  const bool has_v = !std::isnan(lv), has_i = !std::isnan(li);
  if (!has_v && !has_i) return kNaN;
  if (!has_v || !has_i) return -(has_v ? lv : li);
  // Sidak: p = 1 - (1 - p_min)^2, in logs for tiny p_min.
  const double ln_min = std::min(lv, li) * std::log(10.0);
  const double p_min = std::exp(ln_min);
  if (p_min < 1e-8) return -(ln_min + std::log(2.0 - p_min)) / std::log(10.0);
  return -std::log10(-std::expm1(2.0 * std::log1p(-p_min)));
}

Status ImuChannelSpec::Validate() const {
  LOSTPLOT_RETURN_IF_ERROR(residual.Validate());
  if (!(bin_width_mps > 0.0 && bin_width_mps <= 100.0)) {
    return Status::Config("imu bin_width_mps must be in (0, 100], got " +
                          FormatNumber(bin_width_mps));
  }
  if (!(latency_s >= -1.0 && latency_s <= 1.0)) {
    return Status::Config("imu latency_s must be in [-1, 1] s, got " +
                          FormatNumber(latency_s));
  }
  if (!bin_extrapolated.empty() &&
      bin_extrapolated.size() != bin_median_m2_s4.size()) {
    return Status::Config("imu bin_extrapolated has " +
                          std::to_string(bin_extrapolated.size()) +
                          " entries for " +
                          std::to_string(bin_median_m2_s4.size()) + " bins");
  }
  if (healthy_windows < 0) {
    return Status::Config("imu healthy_windows must be >= 0, got " +
                          std::to_string(healthy_windows));
  }
  if (bin_median_m2_s4.empty()) {
    return Status::Config("imu bin_median_m2_s4: no bins");
  }
  for (std::size_t b = 0; b < bin_median_m2_s4.size(); ++b) {
    if (!(bin_median_m2_s4[b] > 0.0) || !std::isfinite(bin_median_m2_s4[b])) {
      return Status::Config("imu bin_median_m2_s4[" + std::to_string(b) +
                            "] must be positive, got " +
                            FormatNumber(bin_median_m2_s4[b]));
    }
  }
  if (!(threshold > 0.0) || !std::isfinite(threshold)) {
    return Status::Config("imu threshold must be positive, got " +
                          FormatNumber(threshold));
  }
  LOSTPLOT_RETURN_IF_ERROR(velocity_tail.Validate("imu velocity_tail_log10"));
  LOSTPLOT_RETURN_IF_ERROR(imu_tail.Validate("imu imu_tail_log10"));
  if (velocity_tail.step_decades != imu_tail.step_decades) {
    return Status::Config("imu: the two tail tables have different steps");
  }
  if (!(joint_threshold > 0.0) || !std::isfinite(joint_threshold)) {
    return Status::Config("imu joint_threshold must be positive, got " +
                          FormatNumber(joint_threshold));
  }
  return Status::Ok();
}

double ImuBinRatio(const std::vector<double>& bin_median_m2_s4,
                   double bin_width_mps, double threshold, double score_m2_s4,
                   double speed_mps) {
  if (!std::isfinite(score_m2_s4) || bin_median_m2_s4.empty()) return kNaN;
  const int last = static_cast<int>(bin_median_m2_s4.size()) - 1;
  const double b = std::floor(speed_mps / bin_width_mps);
  const int bin = b >= last ? last : b <= 0.0 ? 0 : static_cast<int>(b);
  return score_m2_s4 / bin_median_m2_s4[bin] / threshold;
}

double ImuChannelSpec::Ratio(double score_m2_s4, double speed_mps) const {
  return ImuBinRatio(bin_median_m2_s4, bin_width_mps, threshold, score_m2_s4,
                     speed_mps);
}

ImuChannelTracker::ImuChannelTracker(double gravity_mps2, int window_samples,
                                     int baseline_samples)
    : gravity_mps2_(gravity_mps2), scorer_(window_samples, baseline_samples) {}

void ImuChannelTracker::Reset() noexcept {
  scorer_.Reset();
  has_previous_ = false;
}

void ImuChannelTracker::Push(double t_s, const double v_body_mps[3],
                             const ImuSampleInput& imu, bool restart) noexcept {
  // The residual of the interval since the previous sample (none after a
  // dropout or at the start; a non-finite IMU value restarts the channel).
  double r[3] = {kNaN, kNaN, kNaN};
  bool finite = true;
  for (double x : imu.world_q_body) finite = finite && std::isfinite(x);
  for (double x : imu.f_body_mps2) finite = finite && std::isfinite(x);
  for (double x : imu.w_body_rps) finite = finite && std::isfinite(x);
  if (has_previous_ && !restart && finite) {
    interval_.t1_s = t_s;
    for (int k = 0; k < 3; ++k) {
      interval_.v1_body_mps[k] = v_body_mps[k];
      interval_.f_body_mps2[k] = imu.f_body_mps2[k];
      interval_.w_body_rps[k] = imu.w_body_rps[k];
    }
    for (int k = 0; k < 4; ++k) interval_.q1[k] = imu.world_q_body[k];
    ImuResidual(interval_, gravity_mps2_, r);
  }
  scorer_.Push(r);
  // This sample starts the next interval.
  has_previous_ = finite;
  interval_.t0_s = t_s;
  for (int k = 0; k < 3; ++k) interval_.v0_body_mps[k] = v_body_mps[k];
  for (int k = 0; k < 4; ++k) interval_.q0[k] = imu.world_q_body[k];
}

void CombineBlackBox(const Decision& d, double imu_score_m2_s4,
                     const ImuChannelSpec& imu, BlackBoxDecision* out) noexcept {
  out->velocity = d;
  if (!d.scored()) {
    out->imu_score_m2_s4 = out->imu_ratio = kNaN;
    out->velocity_ratio = out->combined = kNaN;
    out->flagged = false;
    return;
  }
  out->imu_score_m2_s4 = imu_score_m2_s4;
  out->imu_ratio = imu.Ratio(imu_score_m2_s4, d.speed_mps);
  out->velocity_ratio = d.score_m2_s2 / d.threshold_m2_s2;
  out->combined = imu.Combined(out->velocity_ratio, out->imu_ratio);
  out->flagged = out->combined > imu.joint_threshold;
}

BlackBoxDetector::BlackBoxDetector(const ImuChannelSpec& imu,
                                   int window_samples, int baseline_samples)
    : imu_(imu),
      tracker_(imu.residual.gravity_mps2, window_samples, baseline_samples) {}

Status BlackBoxDetector::Create(const DetectorConfig& config,
                                const ImuChannelSpec& imu,
                                std::unique_ptr<BlackBoxDetector>* detector) {
  LOSTPLOT_RETURN_IF_ERROR(imu.Validate());
  std::unique_ptr<Detector> velocity;
  LOSTPLOT_RETURN_IF_ERROR(Detector::Create(config, &velocity));
  const int n = velocity->analyzer().window_samples();
  const int baseline =
      ImuBaselineSamples(imu.residual, config.signal.sample_rate_hz, n);
  std::unique_ptr<BlackBoxDetector> made(new BlackBoxDetector(imu, n, baseline));
  made->velocity_ = std::move(velocity);
  *detector = std::move(made);
  return Status::Ok();
}

void BlackBoxDetector::Reset() noexcept {
  velocity_->Reset();
  tracker_.Reset();
}

Detector::PushResult BlackBoxDetector::Push(double t_s,
                                            const double v_body_mps[3],
                                            const ImuSampleInput& imu) noexcept {
  const Detector::PushResult result = velocity_->Push(t_s, v_body_mps);
  if (result == Detector::PushResult::kRejected) return result;
  const Decision& d = velocity_->decision();
  const bool restart = result == Detector::PushResult::kDecision &&
                       d.status == DecisionStatus::kDropout;
  tracker_.Push(t_s, v_body_mps, imu, restart);
  if (result != Detector::PushResult::kDecision) return result;
  // The IMU score only for a scored decision (its sums cost N - 1 + B).
  CombineBlackBox(d, d.scored() ? tracker_.Score() : kNaN, imu_, &decision_);
  return result;
}

}  // namespace lostplot
