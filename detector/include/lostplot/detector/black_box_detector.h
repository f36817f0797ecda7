// The black-box detector online: the velocity spectrum (Detector) and the
// IMU consistency channel (imu_consistency.h) on one stream, one sample at
// a time, flagging at one joint false-positive rate
// (detector/IMU_CONSISTENCY.md, "Combining channels").
//
// Each sample brings the body-frame velocity and, beside it, the
// estimator's attitude and the IMU's mean over the interval since the
// previous sample. Every decision of the velocity detector also gets the
// IMU score of the same window, its ratio to the IMU threshold, the
// velocity's ratio score / threshold, and the combined score (each ratio's
// calibrated healthy tail probability, joined by BlackBoxCombined); a
// scored window is flagged when the combined score exceeds the joint
// threshold. While the IMU channel cannot score (its first seconds, after
// a gap or an IMU sample with a non-finite value) the velocity ratio's
// probability alone is.
//
// Real-time contract: Create allocates everything; Push allocates nothing,
// takes no lock, throws nothing and does no I/O. Not thread-safe.
#pragma once

#include <memory>
#include <vector>

#include "lostplot/detector/detector.h"
#include "lostplot/detector/detector_config.h"
#include "lostplot/detector/imu_consistency.h"
#include "lostplot/base/status.h"

namespace lostplot {

// The IMU beside one velocity sample.
struct ImuSampleInput {
  double world_q_body[4];  // (w, x, y, z), the estimator's attitude
  double f_body_mps2[3];   // mean specific force since the previous sample
  double w_body_rps[3];    // mean angular rate since the previous sample
};

struct BlackBoxDecision {
  Decision velocity;             // The velocity detector's decision.
  double imu_score_m2_s4 = 0.0;  // NaN when the IMU channel cannot score.
  double imu_ratio = 0.0;        // imu score / median / threshold, or NaN.
  double velocity_ratio = 0.0;   // velocity score / its threshold, or NaN.
  double combined = 0.0;         // BlackBoxCombined, decades, or NaN.
  bool flagged = false;          // combined > joint threshold.
};

// The IMU channel's online part, beside any velocity detector: the
// residual of each new interval and the window score. BlackBoxDetector runs
// one; the service runs one beside its velocity detector. The constructor
// allocates the ring; Push, Score and Reset allocate nothing and throw
// nothing. Not thread-safe.
class ImuChannelTracker {
 public:
  // window_samples >= 3, baseline_samples >= window_samples - 1.
  ImuChannelTracker(double gravity_mps2, int window_samples, int baseline_samples);
  // Takes the velocity sample at t_s with its IMU. `restart` (a dropout
  // before this sample) leaves it without an interval, as does a
  // non-finite IMU value, which also restarts the window and baseline.
  void Push(double t_s, const double v_body_mps[3], const ImuSampleInput& imu,
            bool restart) noexcept;
  // The score of the window ending at the newest sample, (m/s^2)^2, or NaN.
  double Score() const noexcept { return scorer_.Score(); }
  void Reset() noexcept;

 private:
  double gravity_mps2_;
  ImuWindowScorer scorer_;
  bool has_previous_ = false;
  ImuResidualInput interval_{};
};

// Fills `out` from the velocity decision `d` and the IMU score of the same
// window: the ratios, the combined score (ImuChannelSpec::Combined) and
// the joint flag. An unscored decision gets NaN and no flag. Allocates nothing.
void CombineBlackBox(const Decision& d, double imu_score_m2_s4,
                     const ImuChannelSpec& imu, BlackBoxDecision* out) noexcept;

class BlackBoxDetector {
 public:
  // Validates both and allocates everything.
  static Status Create(const DetectorConfig& config, const ImuChannelSpec& imu,
                       std::unique_ptr<BlackBoxDetector>* detector);
  BlackBoxDetector(const BlackBoxDetector&) = delete;
  BlackBoxDetector& operator=(const BlackBoxDetector&) = delete;

  // Takes one sample. Returns what the velocity detector's Push returned;
  // a rejected sample changes nothing.
  Detector::PushResult Push(double t_s, const double v_body_mps[3],
                            const ImuSampleInput& imu) noexcept;
  // The last decision (valid after Push returned kDecision).
  const BlackBoxDecision& decision() const { return decision_; }
  // The velocity detector's physical speed limit (Detector::set_max_speed_mps).
  void set_max_speed_mps(double max_speed_mps) noexcept {
    velocity_->set_max_speed_mps(max_speed_mps);
  }
  // Forgets all samples. Allocates nothing.
  void Reset() noexcept;

 private:
  BlackBoxDetector(const ImuChannelSpec& imu, int window_samples,
                   int baseline_samples);

  ImuChannelSpec imu_;
  std::unique_ptr<Detector> velocity_;
  ImuChannelTracker tracker_;
  BlackBoxDecision decision_;
};

}  // namespace lostplot
