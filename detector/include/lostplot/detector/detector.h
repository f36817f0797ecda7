// The online detector: one body-frame velocity sample at a time in, every
// hop a decision out.
//
// Built on the WindowAnalyzer (1 s Welch PSD every 0.1 s). For each completed
// window it looks up the speed bin of the window's mean speed in the config,
// scores the window with the power over [f_co(bin), fs / 2] (METHOD.md,
// "Score") and flags it when the score exceeds the bin's threshold (strictly
// greater, so that the calibrated fraction of healthy windows is flagged).
//
// Decisions come every hop: while the window fills after a start or a
// dropout they have status kWarmUp (every H samples, not scored); the sample
// after a gap longer than max_gap_periods / fs gives one kDropout decision
// (the window restarts); a velocity beyond the physical range (a diverged
// estimator's 1e20 m/s) gives one kInvalid decision and restarts the window
// after it, so that no window holding it is scored; scored windows have
// status kOk, or kExtrapolated
// when the window's speed fell in a bin the calibration did not populate or
// beyond the table.
//
// Optional k-of-n debouncing (config `debounce`) flags a decision when at
// least k of the last n scored windows exceeded their threshold; it restarts
// after a dropout. k = n = 1, the default, is off.
//
// Real-time contract: Create allocates everything (the analyzer and its
// FFTW plan, the per-bin tables, the debounce ring). Push allocates nothing,
// takes no lock, throws nothing and does no I/O. A Detector is not
// thread-safe; use one per stream.
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include "lostplot/detector/detector_config.h"
#include "lostplot/base/status.h"
#include "lostplot/detector/window_analyzer.h"

namespace lostplot {

enum class DecisionStatus : uint8_t {
  kOk = 0,        // Scored with a bin calibrated from its own healthy windows.
  kWarmUp,        // The window is still filling; not scored.
  kDropout,       // A gap reset the window; not scored.
  kExtrapolated,  // Scored with an extrapolated bin (or beyond the table).
  kInvalid,       // A finite sample outside the physical range
                  // (set_max_speed_mps): the window restarts after it; not
                  // scored (issue 20).
};

// "ok", "warm-up", "dropout", "extrapolated", "invalid".
const char* DecisionStatusName(DecisionStatus status);

// One decision. Unscored decisions (warm-up, dropout) have NaN speed, cut-off,
// score and threshold, bin -1 and flagged false.
struct Decision {
  double t_end_s = 0.0;          // Time of the newest sample, s.
  double speed_mps = 0.0;        // Mean |v| over the window, m/s.
  int bin = -1;                  // Speed bin used, or -1.
  double cutoff_hz = 0.0;        // f_co of that bin, Hz.
  double score_m2_s2 = 0.0;      // Power over [f_co, fs/2], (m/s)^2.
  double threshold_m2_s2 = 0.0;  // Threshold of that bin, (m/s)^2.
  bool window_flagged = false;   // score > threshold for this window alone.
  bool flagged = false;          // After debouncing (= window_flagged if off).
  DecisionStatus status = DecisionStatus::kWarmUp;

  bool scored() const {
    return status == DecisionStatus::kOk ||
           status == DecisionStatus::kExtrapolated;
  }
};

class Detector {
 public:
  // What one Push did.
  enum class PushResult : uint8_t {
    kNone = 0,   // Sample taken; no decision this sample.
    kDecision,   // Sample taken and a decision is ready: see decision().
    kRejected,   // Non-finite value or non-increasing time: sample dropped,
                 // detector unchanged.
  };

  // Validates `config` and allocates everything the detector will use.
  static Status Create(const DetectorConfig& config,
                       std::unique_ptr<Detector>* detector);
  Detector(const Detector&) = delete;
  Detector& operator=(const Detector&) = delete;

  // Takes one sample: time (s, strictly increasing) and body-frame velocity
  // v_body_mps[0..3) (m/s).
  PushResult Push(double t_s, const double v_body_mps[3]) noexcept;
  PushResult Push(double t_s, double vx_mps, double vy_mps,
                  double vz_mps) noexcept;

  // The last decision (valid after Push returned kDecision).
  const Decision& decision() const { return decision_; }
  // The analyzer, for the last window's PSD (valid after a scored decision
  // until the next Push).
  const WindowAnalyzer& analyzer() const { return *analyzer_; }
  const DetectorConfig& config() const { return config_; }

  // Forgets all samples and the debounce history. Allocates nothing.
  void Reset() noexcept;

  // The largest |vx|, |vy|, |vz| a sample may have, m/s (> 0; default
  // InputLimits().max_speed_mps, 1e4). A finite sample beyond it gives a
  // kInvalid decision.
  void set_max_speed_mps(double max_speed_mps) noexcept {
    max_speed_mps_ = max_speed_mps;
  }
  double max_speed_mps() const { return max_speed_mps_; }

 private:
  explicit Detector(const DetectorConfig& config);
  void Score(const WindowResult& window) noexcept;
  void Unscored(double t_s, DecisionStatus status) noexcept;

  DetectorConfig config_;
  std::unique_ptr<WindowAnalyzer> analyzer_;
  // Per bin: cut-off (Hz), threshold ((m/s)^2), extrapolated.
  std::vector<double> cutoff_hz_;
  std::vector<double> threshold_m2_s2_;
  std::vector<uint8_t> extrapolated_;
  double nyquist_hz_ = 0.0;
  double table_end_mps_ = 0.0;
  int hop_samples_ = 1;
  int window_samples_ = 1;
  double max_speed_mps_ = 1e4;
  // Samples since the last reset (saturating) for warm-up decisions.
  std::int64_t since_reset_ = 0;
  // Debounce ring of the last n window flags.
  std::vector<uint8_t> ring_;
  int ring_next_ = 0;
  int ring_filled_ = 0;
  int ring_count_ = 0;
  Decision decision_;
};

}  // namespace lostplot
