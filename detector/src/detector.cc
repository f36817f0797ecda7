#include "lostplot/detector/detector.h"

#include <cmath>
#include <limits>

#include "lostplot/detector/band_metrics.h"

namespace lostplot {

const char* DecisionStatusName(DecisionStatus status) {
  switch (status) {
    case DecisionStatus::kOk: return "ok";
    case DecisionStatus::kWarmUp: return "warm-up";
    case DecisionStatus::kDropout: return "dropout";
    case DecisionStatus::kExtrapolated: return "extrapolated";
    case DecisionStatus::kInvalid: return "invalid";
    case DecisionStatus::kWrongRate: return "wrong_rate";
  }
  return "ok";
}

Status Detector::Create(const DetectorConfig& config,
                        std::unique_ptr<Detector>* detector) {
  Status status = config.Validate();
  if (!status.ok()) return status;
  std::unique_ptr<Detector> made(new Detector(config));
  status = WindowAnalyzer::Create(config.ToAnalyzerOptions(), &made->analyzer_);
  if (!status.ok()) return status;
  made->hop_samples_ = made->analyzer_->hop_samples();
  made->window_samples_ = made->analyzer_->window_samples();
  *detector = std::move(made);
  return Status::Ok();
}

Detector::Detector(const DetectorConfig& config) : config_(config) {
  const std::size_t n = config_.bins.size();
  cutoff_hz_.resize(n);
  threshold_m2_s2_.resize(n);
  extrapolated_.resize(n);
  for (std::size_t b = 0; b < n; ++b) {
    cutoff_hz_[b] = config_.bins[b].cutoff_hz;
    threshold_m2_s2_[b] = config_.BinThreshold(static_cast<int>(b));
    extrapolated_[b] = config_.bins[b].extrapolated ? 1 : 0;
  }
  nyquist_hz_ = config_.signal.sample_rate_hz / 2.0;
  table_end_mps_ = config_.bins.empty() ? 0.0 : config_.bins.back().speed_max_mps;
  ring_.assign(static_cast<std::size_t>(config_.debounce.n), 0);
}

void Detector::Reset() noexcept {
  analyzer_->Reset();
  since_reset_ = 0;
  ring_next_ = ring_filled_ = ring_count_ = 0;
}

Detector::PushResult Detector::Push(double t_s,
                                    const double v_body_mps[3]) noexcept {
  return Push(t_s, v_body_mps[0], v_body_mps[1], v_body_mps[2]);
}

Detector::PushResult Detector::Push(double t_s, double vx_mps, double vy_mps,
                                    double vz_mps) noexcept {
  // A velocity the method cannot use (a component non-finite or beyond the
  // physical range, each component checked): no window that holds it is
  // scored; the window restarts after it. (A non-finite time is rejected
  // by the analyzer and leaves the detector unchanged.)
  if (std::isfinite(t_s) &&
      !(std::fabs(vx_mps) <= max_speed_mps_ && std::fabs(vy_mps) <= max_speed_mps_ &&
        std::fabs(vz_mps) <= max_speed_mps_)) {
    Reset();
    Unscored(t_s, DecisionStatus::kInvalid);
    return PushResult::kDecision;
  }
  const PushEvent event = analyzer_->Push(t_s, vx_mps, vy_mps, vz_mps);
  switch (event) {
    case PushEvent::kRejected:
      return PushResult::kRejected;
    case PushEvent::kDropout:
      // The window restarts with this sample; the debounce history too.
      since_reset_ = 1;
      ring_next_ = ring_filled_ = ring_count_ = 0;
      Unscored(t_s, DecisionStatus::kDropout);
      return PushResult::kDecision;
    case PushEvent::kWindow:
      if (since_reset_ < window_samples_) ++since_reset_;
      Score(analyzer_->result());
      return PushResult::kDecision;
    case PushEvent::kNone:
      break;
  }
  // Warm-up decisions every hop while the first window fills.
  ++since_reset_;
  if (since_reset_ < window_samples_ && since_reset_ % hop_samples_ == 0) {
    Unscored(t_s, DecisionStatus::kWarmUp);
    return PushResult::kDecision;
  }
  return PushResult::kNone;
}

void Detector::Unscored(double t_s, DecisionStatus status) noexcept {
  decision_.t_end_s = t_s;
  MarkUnscored(status, &decision_);
}

void MarkUnscored(DecisionStatus status, Decision* decision) noexcept {
  constexpr double kNan = std::numeric_limits<double>::quiet_NaN();
  decision->speed_mps = kNan;
  decision->bin = -1;
  decision->cutoff_hz = kNan;
  decision->score_m2_s2 = kNan;
  decision->threshold_m2_s2 = kNan;
  decision->window_flagged = false;
  decision->flagged = false;
  decision->status = status;
}

void Detector::Score(const WindowResult& window) noexcept {
  const int bin = config_.BinIndex(window.speed_mps);
  const double cutoff_hz = cutoff_hz_[bin];
  const double threshold = threshold_m2_s2_[bin];
  // Score: power over [f_co, fs/2] (METHOD.md).
  const double score =
      BandPower(window.psd, window.bins, window.bin_width_hz, cutoff_hz,
                nyquist_hz_);
  const bool over = score > threshold;
  // k-of-n debouncing over the scored windows.
  const int n = config_.debounce.n;
  if (ring_filled_ == n) ring_count_ -= ring_[ring_next_];
  ring_[ring_next_] = over ? 1 : 0;
  ring_count_ += ring_[ring_next_];
  ring_next_ = ring_next_ + 1 == n ? 0 : ring_next_ + 1;
  if (ring_filled_ < n) ++ring_filled_;

  decision_.t_end_s = window.t_end_s;
  decision_.speed_mps = window.speed_mps;
  decision_.bin = bin;
  decision_.cutoff_hz = cutoff_hz;
  decision_.score_m2_s2 = score;
  decision_.threshold_m2_s2 = threshold;
  decision_.window_flagged = over;
  decision_.flagged = ring_count_ >= config_.debounce.k;
  const bool extrapolated =
      extrapolated_[bin] != 0 || !(window.speed_mps < table_end_mps_);
  decision_.status =
      extrapolated ? DecisionStatus::kExtrapolated : DecisionStatus::kOk;
}

}  // namespace lostplot
