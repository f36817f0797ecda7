#include "lostplot/service/service.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

#include "lostplot/base/file_io.h"
#include "lostplot/base/number_format.h"
#include "lostplot/detector/black_box_detector.h"
#include "lostplot/detector/sample_rate_monitor.h"

namespace lostplot::service {
namespace {

constexpr double kNan = std::numeric_limits<double>::quiet_NaN();

bool FileExists(const std::string& path) {
  std::string contents;
  return ReadFile(path, &contents).ok();
}

}  // namespace

const char* HealthName(Health health) {
  switch (health) {
    case Health::kHealthy: return "healthy";
    case Health::kDegraded: return "degraded";
    case Health::kStale: return "stale";
    case Health::kWrongRate: return "wrong_rate";
  }
  return "?";
}

const char* ErrorKindName(ErrorKind kind) {
  switch (kind) {
    case ErrorKind::kMalformed: return "malformed";
    case ErrorKind::kUnknownEstimator: return "unknown_estimator";
    case ErrorKind::kOutOfOrder: return "out_of_order";
    case ErrorKind::kCommand: return "command";
    case ErrorKind::kReload: return "reload";
    case ErrorKind::kCommit: return "commit";
    case ErrorKind::kInput: return "input";
    case ErrorKind::kRate: return "rate";
    case ErrorKind::kInvalid: return "invalid";
    case ErrorKind::kImu: return "imu";
  }
  return "?";
}

bool HealthTracker::OnDecision(bool scored, bool flagged) noexcept {
  if (!scored || wrong_rate_) return false;
  const Health before = health();
  if (flagged) {
    clear_run_ = 0;
    ++flagged_run_;
    if (base_ == Health::kHealthy && flagged_run_ >= spec_.degrade_after) {
      base_ = Health::kDegraded;
    }
  } else {
    flagged_run_ = 0;
    ++clear_run_;
    if (base_ == Health::kDegraded && clear_run_ >= spec_.recover_after) {
      base_ = Health::kHealthy;
    }
  }
  if (health() != before) {
    previous_ = before;
    return true;
  }
  return false;
}

bool HealthTracker::SetWrongRate(bool wrong) noexcept {
  if (wrong == wrong_rate_) return false;
  const Health before = health();
  wrong_rate_ = wrong;
  flagged_run_ = clear_run_ = 0;
  if (health() == before) return false;
  previous_ = before;
  return true;
}

bool HealthTracker::SetStale(bool stale) noexcept {
  if (stale == stale_) return false;
  previous_ = health();
  stale_ = stale;
  flagged_run_ = clear_run_ = 0;
  return true;
}

// One watched estimator.
struct Service::Monitor {
  explicit Monitor(const EstimatorSpec& s) : spec(s), tracker(s.hysteresis) {}

  EstimatorSpec spec;
  DetectorConfig config;
  std::string config_path;
  std::unique_ptr<Detector> detector;
  // The live rate check (created with the detector; the rate never changes
  // at a switch, which requires the same rate).
  std::unique_ptr<SampleRateMonitor> rate;
  HealthTracker tracker;
  // The last samples since the window's last reset (ring of capacity).
  std::vector<double> ring_t, ring_v;
  int ring_capacity = 0;
  std::int64_t ring_count = 0;   // Samples written in all.
  std::int64_t since_reset = 0;  // Accepted samples since the last reset.
  // Counters.
  bool has_last = false;
  double last_t_s = kNan;
  double last_wall_s = 0.0;
  std::int64_t samples = 0, rejected = 0, decisions = 0, scored = 0, flagged = 0;
  std::int64_t invalid = 0, wrong_rate = 0;
  std::int64_t switches = 0;
  Decision last_decision;
  // Self-calibration.
  std::unique_ptr<calib::CalibrationStats> stats;
  bool learning = false;
  std::int64_t learned_samples = 0;
  double learn_first_t_s = kNan, learn_last_t_s = kNan;
  int live_input = -1;  // Index of this run's entry in the stats inputs.
  bool flight_limit_reported = false;
  // The IMU channel (with the config's imu block): the tracker, the last
  // kImuRing IMU samples (stamps minus the latency) and the last attitude.
  static constexpr int kImuRing = 256;
  std::unique_ptr<ImuChannelTracker> imu;
  ImuResidualOptions imu_residual;  // The tracker's.
  double imu_latency_s = 0.0;       // Subtracted from the IMU lines' t.
  bool imu_learned_input = false;   // This run counted in stats' IMU block.
  std::vector<double> imu_t, imu_x;  // imu_x: 6 values per sample.
  std::int64_t imu_count = 0;
  double imu_dt_s = kNan;            // The last IMU interval.
  bool imu_gap = false;              // A gap since the last velocity sample.
  bool imu_missing_reported = false, att_missing_reported = false;
  bool imu_off_reported = false;
  bool imu_disabled = false;         // ServiceOptions::imu_off names it.
  bool has_att = false;
  double att_t_s = kNan, att_q[4] = {1.0, 0.0, 0.0, 0.0};

  // The tracker runs with the config's imu block, and without one while
  // the estimator can learn (its statistics' IMU block learns the channel
  // from the imu and att lines; the decisions stay the velocity channel's).
  void CreateImu(bool can_learn) {
    imu.reset();
    if (imu_disabled) return;
    if (!config.has_imu() && !can_learn) return;
    imu_residual = config.has_imu() ? config.imu.residual : ImuResidualOptions();
    imu_latency_s = config.has_imu() ? config.imu.latency_s : 0.0;
    const int n = detector->analyzer().window_samples();
    imu = std::make_unique<ImuChannelTracker>(
        imu_residual.gravity_mps2, n,
        ImuBaselineSamples(imu_residual, config.signal.sample_rate_hz, n));
    if (imu_t.empty()) {
      imu_t.assign(kImuRing, 0.0);
      imu_x.assign(6 * kImuRing, 0.0);
    }
  }
  // The mean over (t0, t1] of the IMU held over the period ending at each
  // stamp, the part after the newest stamp held from it; false when the
  // ring does not reach back to t0.
  bool ImuMean(double t0, double t1, double mean[6]) const noexcept {
    double sum[6] = {0, 0, 0, 0, 0, 0};
    double covered = 0.0;
    const std::int64_t oldest = std::max<std::int64_t>(1, imu_count - kImuRing + 1);
    const std::int64_t newest = imu_count - 1;
    const double* x_newest = &imu_x[6 * (newest % kImuRing)];
    const double t_newest = imu_t[newest % kImuRing];
    if (t1 > t_newest) {
      const double a = std::max(t0, t_newest);
      for (int k = 0; k < 6; ++k) sum[k] += (t1 - a) * x_newest[k];
      covered += t1 - a;
    }
    bool reached = t_newest <= t0;
    for (std::int64_t j = newest; j >= oldest && !reached; --j) {
      const double tj = imu_t[j % kImuRing], tp = imu_t[(j - 1) % kImuRing];
      const double a = std::max(t0, tp), b = std::min(t1, tj);
      if (b > a) {
        const double* x = &imu_x[6 * (j % kImuRing)];
        for (int k = 0; k < 6; ++k) sum[k] += (b - a) * x[k];
        covered += b - a;
      }
      reached = tp <= t0;
    }
    if (!reached || !(covered > 0.0)) return false;
    for (int k = 0; k < 6; ++k) mean[k] = sum[k] / covered;
    return true;
  }

  void AllocateRing() {
    const WindowAnalyzer& a = detector->analyzer();
    ring_capacity = a.window_samples() + a.hop_samples();
    ring_t.assign(ring_capacity, 0.0);
    ring_v.assign(3 * static_cast<std::size_t>(ring_capacity), 0.0);
  }
  void Remember(double t_s, const double v[3]) noexcept {
    const int at = static_cast<int>(ring_count % ring_capacity);
    ring_t[at] = t_s;
    ring_v[3 * at] = v[0];
    ring_v[3 * at + 1] = v[1];
    ring_v[3 * at + 2] = v[2];
    ++ring_count;
  }
};

Service::Service(const ServiceConfig& config, const ServiceOptions& options,
                 ServiceListener* listener, double now_s)
    : config_(config), options_(options), listener_(listener),
      start_s_(now_s), last_status_s_(now_s) {}

Service::~Service() = default;

Status Service::CreateStats(Monitor* m) {
  const LearnSpec& l = m->spec.learn;
  const DetectorConfig& c = m->config;
  calib::StatsGeometry g = calib::StatsGeometry::For(
      m->detector->analyzer().options(), c.bin_width_mps,
      std::max(1, static_cast<int>(std::ceil(l.max_speed_mps / c.bin_width_mps - 1e-9))));
  g.histogram_min_m2_s2 = l.histogram_min_m2_s2;
  g.histogram_max_m2_s2 = l.histogram_max_m2_s2;
  g.bins_per_decade = l.bins_per_decade;
  m->flight_limit_reported = false;
  Status status = calib::CalibrationStats::Create(g, &m->stats);
  if (!status.ok()) return status;
  // The IMU channel's block, scored with the tracker's residual and
  // latency; written once an IMU-scored window was learned.
  calib::ImuStatsGeometry imu_geometry;
  imu_geometry.bin_width_mps = g.bin_width_mps;
  imu_geometry.speed_bins = g.speed_bins;
  imu_geometry.residual = m->imu_residual;
  imu_geometry.latency_s = m->imu_latency_s;
  std::unique_ptr<calib::ImuStats> imu;
  status = calib::ImuStats::Create(imu_geometry, &imu);
  if (!status.ok()) return status;
  m->stats->set_imu(std::move(imu));
  return Status::Ok();
}

void Service::StartFlight(int estimator) {
  Monitor& m = *monitors_[estimator];
  calib::CalibrationStats& stats = *m.stats;
  const int flights = stats.flights();
  if (flights > 0 && stats.in_flight() && stats.flight_windows(flights - 1) == 0) return;
  if (flights >= m.spec.learn.max_flights) {
    if (!m.flight_limit_reported) {
      m.flight_limit_reported = true;
      Report(ErrorKind::kCommand, estimator, 0,
             "learning of '" + m.spec.name + "': " + std::to_string(flights) +
                 " flights learned (learn.max_flights); the windows go on into the last "
                 "one (!commit, then !reset_stats, to learn more flights)");
    }
    return;
  }
  stats.BeginFlight();
}

Status Service::Create(const ServiceConfig& config, const ServiceOptions& options,
                       ServiceListener* listener, double now_s,
                       std::unique_ptr<Service>* service) {
  Status status = config.Validate();
  if (!status.ok()) return status;
  if (listener == nullptr) return Status::Invalid("service: no listener");
  std::unique_ptr<Service> s(new Service(config, options, listener, now_s));
  for (const EstimatorSpec& spec : config.estimators) {
    auto m = std::make_unique<Monitor>(spec);
    m->last_wall_s = now_s;
    // The learned config, when one was written and is valid, else the given one.
    bool loaded = false;
    if (!spec.learned_config_path.empty() && FileExists(spec.learned_config_path)) {
      DetectorConfig learned;
      if (LoadDetectorConfig(spec.learned_config_path, &learned).ok()) {
        m->config = std::move(learned);
        m->config_path = spec.learned_config_path;
        loaded = true;
      }
    }
    if (!loaded) {
      status = LoadDetectorConfig(spec.config_path, &m->config);
      if (!status.ok()) {
        return Status::Config("estimator '" + spec.name + "': " + status.message());
      }
      m->config_path = spec.config_path;
    }
    status = Detector::Create(m->config, &m->detector);
    if (!status.ok()) {
      return Status::Config("estimator '" + spec.name + "': " + status.message());
    }
    m->detector->set_max_speed_mps(config.input.max_speed_mps);
    m->rate = std::make_unique<SampleRateMonitor>(
        m->config.signal.sample_rate_hz,
        std::clamp(m->detector->analyzer().window_samples() - 1, 8, 32));
    m->AllocateRing();
    m->imu_disabled = std::find(options.imu_off.begin(), options.imu_off.end(), spec.name) !=
                      options.imu_off.end();
    m->CreateImu(spec.learn.enabled || options.learn_all);
    if (spec.learn.enabled || options.learn_all) {
      status = s->CreateStats(m.get());
      if (!status.ok()) {
        return Status::Config("estimator '" + spec.name + "': learn: " + status.message());
      }
      m->learning = options.learn_all;
    }
    s->monitors_.push_back(std::move(m));
    if (s->monitors_.back()->learning) s->StartFlight(static_cast<int>(s->monitors_.size()) - 1);
  }
  *service = std::move(s);
  return Status::Ok();
}

void Service::Start() {
  for (std::size_t i = 0; i < monitors_.size(); ++i) {
    listener_->OnConfig(static_cast<int>(i), monitors_[i]->config_path, "start", kNan);
    if (monitors_[i]->learning) listener_->OnLearning(static_cast<int>(i), true, 0);
  }
}

const DetectorConfig& Service::detector_config(int estimator) const {
  return monitors_[estimator]->config;
}

bool Service::learning(int estimator) const { return monitors_[estimator]->learning; }

bool Service::imu_on(int estimator) const { return monitors_[estimator]->imu != nullptr; }

Health Service::health(int estimator) const {
  return monitors_[estimator]->tracker.health();
}

DiagnosticState Service::Diagnose(int estimator, const Decision* decision) const noexcept {
  const Monitor& m = *monitors_[estimator];
  DiagnosticState out;
  const Health health = m.tracker.health();
  const char* text = HealthName(health);
  switch (health) {
    case Health::kStale: out.level = 3; break;
    case Health::kDegraded: out.level = 2; break;
    case Health::kWrongRate:
      // The decisions mean nothing: an error naming both rates.
      out.level = 2;
      std::snprintf(out.message, sizeof(out.message),
                    "wrong_rate: sample rate %.6g Hz, config's %.6g Hz", m.rate->rate_hz(),
                    m.config.signal.sample_rate_hz);
      return out;
    case Health::kHealthy:
      if (decision != nullptr && decision->flagged) {
        out.level = 1;
        text = "flagged window";
      } else if (decision != nullptr && decision->status == DecisionStatus::kInvalid) {
        out.level = 1;
        text = "invalid sample (velocity not finite or beyond input.max_speed_mps)";
      }
      break;
  }
  std::snprintf(out.message, sizeof(out.message), "%s", text);
  return out;
}

void Service::Report(ErrorKind kind, int estimator, std::int64_t line_number,
                     std::string message) {
  if (kind == ErrorKind::kMalformed || kind == ErrorKind::kUnknownEstimator) ++malformed_;
  // At most max_errors_per_s reports per second of wall time.
  if (errors_this_second_ >= config_.max_errors_per_s) {
    ++suppressed_;
    return;
  }
  ++errors_this_second_;
  ServiceError error;
  error.kind = kind;
  error.estimator = estimator;
  error.line_number = line_number != 0 ? line_number : current_line_;
  error.message = std::move(message);
  listener_->OnError(error);
}

bool Service::PushSample(int estimator, double t_s, const double v[3], double now_s) {
  Monitor& m = *monitors_[estimator];
  if (m.has_last && !(t_s > m.last_t_s)) {
    ++m.rejected;
    Report(ErrorKind::kOutOfOrder, estimator, 0,
           "sample at t = " + FormatNumber(t_s) + " s is not after the previous one (" +
               FormatNumber(m.last_t_s) + " s); dropped");
    return false;
  }
  const Detector::PushResult result = m.detector->Push(t_s, v);
  if (result == Detector::PushResult::kRejected) {
    ++m.rejected;
    Report(ErrorKind::kMalformed, estimator, 0,
           "sample at t = " + FormatNumber(t_s) + " s: the time is not finite; dropped");
    return false;
  }
  // Without an imu block (learning only) the channel starts with the first
  // imu or att line: a velocity-only stream reports nothing about it.
  if (m.imu && (m.config.has_imu() || m.imu_count > 0 || m.has_att)) {
    const bool restart = result == Detector::PushResult::kDecision &&
                         m.detector->decision().status == DecisionStatus::kDropout;
    PushImuChannel(estimator, t_s, v, restart);
  }
  m.has_last = true;
  m.last_t_s = t_s;
  m.last_wall_s = now_s;
  ++m.samples;
  // The live rate check: a mismatch is reported once and holds the health
  // at wrong_rate until the rate matches again.
  if (m.rate->Push(t_s)) {
    const bool wrong = m.rate->state() == SampleRateMonitor::State::kMismatch;
    const Health from = m.tracker.health();
    if (wrong) {
      Report(ErrorKind::kRate, estimator, 0,
             CheckSampleRate(m.config, m.rate->rate_hz(), m.spec.name).message() +
                 " (median of the last sample intervals); its decisions do not "
                 "count for health until it does");
    }
    if (m.tracker.SetWrongRate(wrong)) {
      listener_->OnHealthChange(estimator, t_s, from, m.tracker.health());
    }
  }
  if (m.tracker.health() == Health::kStale) {
    const Health from = m.tracker.health();
    m.tracker.SetStale(false);
    listener_->OnHealthChange(estimator, t_s, from, m.tracker.health());
  }
  if (m.learning && !m.tracker.wrong_rate()) {
    ++m.learned_samples;
    if (std::isnan(m.learn_first_t_s)) m.learn_first_t_s = t_s;
    m.learn_last_t_s = t_s;
    m.stats->AddFlightTime(1.0 / m.config.signal.sample_rate_hz);
  }
  if (result == Detector::PushResult::kNone) {
    ++m.since_reset;
    m.Remember(t_s, v);
    return true;
  }
  Decision d = m.detector->decision();
  if (d.status == DecisionStatus::kDropout) m.since_reset = 0;
  if (d.status == DecisionStatus::kInvalid) {
    // The window restarts after this sample, which the ring must not
    // replay at a switch.
    ++m.invalid;
    m.since_reset = -1;
    const bool finite = std::isfinite(v[0]) && std::isfinite(v[1]) && std::isfinite(v[2]);
    Report(ErrorKind::kInvalid, estimator, 0,
           "sample at t = " + FormatNumber(t_s) + " s: velocity (" + ShortNumber(v[0]) +
               ", " + ShortNumber(v[1]) + ", " + ShortNumber(v[2]) + ") m/s is " +
               (finite ? "beyond input.max_speed_mps " +
                             ShortNumber(config_.input.max_speed_mps) + " (per axis)"
                       : std::string("not finite")) +
               "; decision 'invalid', window restarted");
  } else if (m.tracker.wrong_rate()) {
    // Not what was calibrated: never scored (issue 20).
    MarkUnscored(DecisionStatus::kWrongRate, &d);
    ++m.wrong_rate;
  }
  const bool black_box = m.imu && m.config.has_imu();
  BlackBoxDecision joint;
  if (black_box) {
    // The black box's joint decision drives the flag and the health.
    CombineBlackBox(d, d.scored() ? m.imu->Score() : kNan, m.config.imu, &joint);
    d.flagged = joint.flagged;
  }
  ++m.since_reset;
  m.Remember(t_s, v);
  ++m.decisions;
  m.last_decision = d;
  if (d.scored()) {
    ++m.scored;
    if (d.flagged) ++m.flagged;
    if (m.learning && !m.tracker.wrong_rate()) {
      const WindowResult& w = m.detector->analyzer().result();
      m.stats->AddWindow(w.speed_mps, w.psd, w.bins);
      if (m.imu && m.stats->mutable_imu()) {
        m.stats->mutable_imu()->AddWindow(w.speed_mps, m.imu->Score());
      }
    }
  }
  const Health before = m.tracker.health();
  const bool changed = m.tracker.OnDecision(d.scored(), d.flagged);
  if (config_.emit_decisions) {
    if (black_box) listener_->OnBlackBoxDecision(estimator, joint);
    listener_->OnDecision(estimator, d, m.tracker.health());
  }
  if (changed) listener_->OnHealthChange(estimator, t_s, before, m.tracker.health());
  return true;
}

void Service::PushImuChannel(int estimator, double t_s, const double v[3],
                             bool restart) {
  Monitor& m = *monitors_[estimator];
  ImuSampleInput in;
  for (double& x : in.world_q_body) x = kNan;
  bool ok = !m.imu_gap;
  m.imu_gap = false;
  // The attitude: stamped at this sample, or at most 1.5 periods before.
  const double period_s = 1.0 / m.config.signal.sample_rate_hz;
  if (!m.has_att || m.att_t_s > t_s + 1e-9 || m.att_t_s < t_s - 1.5 * period_s) {
    ok = false;
    if (!m.att_missing_reported) {
      m.att_missing_reported = true;
      Report(ErrorKind::kImu, estimator, 0,
             "sample at t = " + FormatNumber(t_s) +
                 " s: no attitude line (name,att,t,qw,qx,qy,qz) at its stamp or up to "
                 "1.5 sample periods before" +
                 (m.has_att ? " (the last at " + FormatNumber(m.att_t_s) + " s)"
                            : std::string()) +
                 "; the IMU channel restarts (the velocity channel goes on)");
    }
  } else {
    m.att_missing_reported = false;
    for (int k = 0; k < 4; ++k) in.world_q_body[k] = m.att_q[k];
  }
  // The IMU over the interval since the previous sample.
  double mean[6] = {kNan, kNan, kNan, kNan, kNan, kNan};
  const double t0 = m.has_last ? m.last_t_s : t_s;
  const bool lagging =
      m.imu_count == 0 ||
      (std::isfinite(m.imu_dt_s) &&
       m.imu_t[(m.imu_count - 1) % Monitor::kImuRing] < t_s - 2.5 * m.imu_dt_s);
  if (lagging || (m.has_last && !m.ImuMean(t0, t_s, mean))) {
    ok = false;
    if (!m.imu_missing_reported) {
      m.imu_missing_reported = true;
      Report(ErrorKind::kImu, estimator, 0,
             "sample at t = " + FormatNumber(t_s) + " s: " +
                 (m.imu_count == 0
                      ? std::string("no IMU line (name,imu,t,ax,ay,az,wx,wy,wz) yet")
                      : "the IMU lines do not cover (" + FormatNumber(t0) + ", " +
                            FormatNumber(t_s) + "] s (the last at " +
                            FormatNumber(m.imu_t[(m.imu_count - 1) % Monitor::kImuRing]) +
                            " s)") +
                 "; the IMU channel restarts (the velocity channel goes on)");
    }
  } else {
    m.imu_missing_reported = false;
    if (!m.has_last) {
      const double* x = &m.imu_x[6 * ((m.imu_count - 1) % Monitor::kImuRing)];
      for (int k = 0; k < 6; ++k) mean[k] = x[k];
    }
  }
  for (int k = 0; k < 3; ++k) {
    in.f_body_mps2[k] = ok ? mean[k] : kNan;
    in.w_body_rps[k] = ok ? mean[3 + k] : kNan;
  }
  m.imu->Push(t_s, v, in, restart);
}

bool Service::ImuOff(int estimator, std::int64_t line_number) {
  Monitor& m = *monitors_[estimator];
  if (!m.imu_off_reported) {
    m.imu_off_reported = true;
    Report(ErrorKind::kImu, estimator, line_number,
           "estimator '" + m.spec.name + "': " +
               (m.imu_disabled ? std::string("no IMU input is configured for it")
                               : m.config_path + " has no imu block") +
               ": the IMU channel is off and its IMU and attitude lines are ignored");
  }
  return false;
}

bool Service::PushImu(int estimator, double t_s, const double f_body_mps2[3],
                      const double w_body_rps[3], std::int64_t line_number) {
  Monitor& m = *monitors_[estimator];
  if (!m.imu) return ImuOff(estimator, line_number);
  const double t_imu_s = t_s - m.imu_latency_s;
  if (m.imu_count > 0) {
    const double last = m.imu_t[(m.imu_count - 1) % Monitor::kImuRing];
    if (!(t_imu_s > last)) {
      Report(ErrorKind::kOutOfOrder, estimator, line_number,
             "imu sample at t = " + FormatNumber(t_s) +
                 " s is not after the previous IMU sample (" +
                 FormatNumber(last + m.imu_latency_s) + " s); dropped");
      return false;
    }
    const double dt = t_imu_s - last;
    if (std::isfinite(m.imu_dt_s) && dt > 2.5 * m.imu_dt_s) {
      m.imu_gap = true;
      Report(ErrorKind::kImu, estimator, line_number,
             "imu gap of " + FormatNumber(dt) + " s before the IMU sample at t = " +
                 FormatNumber(t_s) + " s (over 2.5 IMU periods of " +
                 FormatNumber(m.imu_dt_s) + " s); the IMU channel restarts");
    } else {
      m.imu_dt_s = dt;
    }
  }
  const int at = static_cast<int>(m.imu_count % Monitor::kImuRing);
  m.imu_t[at] = t_imu_s;
  for (int k = 0; k < 3; ++k) {
    m.imu_x[6 * at + k] = f_body_mps2[k];
    m.imu_x[6 * at + 3 + k] = w_body_rps[k];
  }
  ++m.imu_count;
  return true;
}

bool Service::PushAttitude(int estimator, double t_s, const double world_q_body[4],
                           std::int64_t line_number) {
  Monitor& m = *monitors_[estimator];
  if (!m.imu) return ImuOff(estimator, line_number);
  const double norm = std::sqrt(world_q_body[0] * world_q_body[0] +
                                world_q_body[1] * world_q_body[1] +
                                world_q_body[2] * world_q_body[2] +
                                world_q_body[3] * world_q_body[3]);
  if (!(norm >= 0.5 && norm <= 2.0)) {
    Report(ErrorKind::kImu, estimator, line_number,
           "att sample at t = " + FormatNumber(t_s) + " s: quaternion norm " +
               FormatNumber(norm) + " is not near 1 (qw,qx,qy,qz); dropped");
    return false;
  }
  if (m.has_att && !(t_s > m.att_t_s)) {
    Report(ErrorKind::kOutOfOrder, estimator, line_number,
           "att sample at t = " + FormatNumber(t_s) +
               " s is not after the previous attitude (" + FormatNumber(m.att_t_s) +
               " s); dropped");
    return false;
  }
  m.has_att = true;
  m.att_t_s = t_s;
  for (int k = 0; k < 4; ++k) m.att_q[k] = world_q_body[k];
  return true;
}

void Service::HandleOverlongLine(std::int64_t line_number) {
  ++lines_;
  Report(ErrorKind::kMalformed, -1, line_number,
         "line longer than " + std::to_string(config_.input.max_line_bytes) +
             " bytes; dropped");
}

void Service::HandleLine(std::string_view text, std::int64_t line_number, double now_s) {
  ++lines_;
  // Commands and samples report errors at this line.
  struct LineScope {
    std::int64_t* current;
    ~LineScope() { *current = 0; }
  } scope{&current_line_};
  current_line_ = line_number;
  InputLine line;
  const char* error = nullptr;
  if (!ParseInputLine(text, config_.input.format, &line, &error)) {
    Report(ErrorKind::kMalformed, -1, line_number, std::string(error) + "; dropped");
    return;
  }
  if (line.kind == InputLine::Kind::kSkip) return;
  if (line.kind == InputLine::Kind::kCommand) {
    HandleCommand(line, line_number, now_s);
    return;
  }
  const int index = config_.EstimatorIndex(line.estimator);
  if (index < 0) {
    Report(ErrorKind::kUnknownEstimator, -1, line_number,
           "unknown estimator '" + std::string(line.estimator) + "'; dropped");
    return;
  }
  if (line.kind == InputLine::Kind::kImu) {
    PushImu(index, line.t_s, line.values, line.values + 3, line_number);
    return;
  }
  if (line.kind == InputLine::Kind::kAttitude) {
    PushAttitude(index, line.t_s, line.values, line_number);
    return;
  }
  Monitor& m = *monitors_[index];
  if (m.has_last && !(line.t_s > m.last_t_s)) {
    ++m.rejected;
    Report(ErrorKind::kOutOfOrder, index, line_number,
           "sample at t = " + FormatNumber(line.t_s) + " s is not after the previous one (" +
               FormatNumber(m.last_t_s) + " s); dropped");
    return;
  }
  PushSample(index, line.t_s, line.v_body_mps, now_s);
}

void Service::HandleCommand(const InputLine& line, std::int64_t line_number, double now_s) {
  int index = -1;
  if (line.verb != CommandVerb::kStatus) {
    if (line.estimator == "*" && line.verb != CommandVerb::kReload) {
      index = -1;
    } else {
      index = config_.EstimatorIndex(line.estimator);
      if (index < 0) {
        Report(ErrorKind::kCommand, -1, line_number,
               std::string(CommandVerbName(line.verb)) + ": unknown estimator '" +
                   std::string(line.estimator) + "'");
        return;
      }
    }
  }
  switch (line.verb) {
    case CommandVerb::kStatus:
      ReportStatus(now_s);
      return;
    case CommandVerb::kHealthy:
      SetHealthy(index, line.value);
      return;
    case CommandVerb::kCommit:
      Commit(index);
      return;
    case CommandVerb::kReload:
      Reload(index, std::string(line.path));
      return;
    case CommandVerb::kResetStats:
      ResetStats(index);
      return;
    case CommandVerb::kFlight:
      NewFlight(index);
      return;
  }
}

Status Service::SetHealthy(int estimator, bool healthy) {
  if (estimator >= static_cast<int>(monitors_.size())) {
    return Status::Invalid("healthy: no estimator " + std::to_string(estimator));
  }
  const int first = estimator < 0 ? 0 : estimator;
  const int last = estimator < 0 ? static_cast<int>(monitors_.size()) - 1 : estimator;
  for (int i = first; i <= last; ++i) {
    Monitor& m = *monitors_[i];
    if (!m.stats) {
      const std::string message = "healthy: estimator '" + m.spec.name +
                                  "' cannot learn (learn.enabled is false in the service config)";
      Report(ErrorKind::kCommand, i, 0, message);
      if (estimator >= 0) return Status::Invalid(message);
      continue;
    }
    if (m.learning == healthy) continue;
    m.learning = healthy;
    if (healthy) StartFlight(i);
    listener_->OnLearning(i, healthy, m.stats->windows());
  }
  return Status::Ok();
}

Status Service::ResetStats(int estimator) {
  const int first = estimator < 0 ? 0 : estimator;
  const int last = estimator < 0 ? static_cast<int>(monitors_.size()) - 1 : estimator;
  for (int i = first; i <= last; ++i) {
    Monitor& m = *monitors_[i];
    if (!m.stats) continue;
    m.stats->Clear();
    m.flight_limit_reported = false;
    if (m.learning) StartFlight(i);
    m.learned_samples = 0;
    m.learn_first_t_s = m.learn_last_t_s = kNan;
    m.live_input = -1;
    m.imu_learned_input = false;
    listener_->OnLearning(i, m.learning, 0);
  }
  return Status::Ok();
}

Status Service::NewFlight(int estimator) {
  const int first = estimator < 0 ? 0 : estimator;
  const int last = estimator < 0 ? static_cast<int>(monitors_.size()) - 1 : estimator;
  for (int i = first; i <= last; ++i) {
    Monitor& m = *monitors_[i];
    if (!m.stats) {
      const std::string message = "flight: estimator '" + m.spec.name +
                                  "' cannot learn (learn.enabled is false in the service config)";
      Report(ErrorKind::kCommand, i, 0, message);
      if (estimator >= 0) return Status::Invalid(message);
      continue;
    }
    if (m.learning) StartFlight(i);
  }
  return Status::Ok();
}

Status Service::Switch(int estimator, DetectorConfig config, const std::string& path,
                       const std::string& reason) {
  Monitor& m = *monitors_[estimator];
  Status status = CheckSampleRate(config, m.config.signal.sample_rate_hz, m.spec.name);
  if (!status.ok()) return status;
  std::unique_ptr<Detector> detector;
  status = Detector::Create(config, &detector);
  if (!status.ok()) return status;
  detector->set_max_speed_mps(config_.input.max_speed_mps);
  // Feed the new detector the samples of the current window so that its
  // windows continue at the same hop phase (see the file comment).
  const int n_new = detector->analyzer().window_samples();
  const int h_new = detector->analyzer().hop_samples();
  const std::int64_t available = std::min<std::int64_t>(
      {m.since_reset, m.ring_count, static_cast<std::int64_t>(m.ring_capacity)});
  std::int64_t replay = available;
  if (m.since_reset >= n_new) {
    replay = n_new + (m.since_reset - n_new) % h_new;
  }
  replay = std::min(replay, available);
  for (std::int64_t j = m.ring_count - replay; j < m.ring_count; ++j) {
    const int at = static_cast<int>(j % m.ring_capacity);
    detector->Push(m.ring_t[at], &m.ring_v[3 * static_cast<std::size_t>(at)]);
  }
  // Keep the samples for a later switch in a ring sized for the new detector.
  std::vector<double> old_t = std::move(m.ring_t), old_v = std::move(m.ring_v);
  const int old_capacity = m.ring_capacity;
  const std::int64_t old_count = m.ring_count;
  m.detector = std::move(detector);
  m.config = std::move(config);
  m.config_path = path;
  m.AllocateRing();
  m.ring_count = 0;
  const std::int64_t keep = std::min<std::int64_t>(
      {old_count, static_cast<std::int64_t>(old_capacity), static_cast<std::int64_t>(m.ring_capacity)});
  for (std::int64_t j = old_count - keep; j < old_count; ++j) {
    const int at = static_cast<int>(j % old_capacity);
    m.Remember(old_t[at], &old_v[3 * static_cast<std::size_t>(at)]);
  }
  m.since_reset = replay;
  // The IMU channel follows the new config (on with its imu block, else
  // off); its window starts again.
  m.CreateImu(m.stats != nullptr);
  ++m.switches;
  listener_->OnConfig(estimator, path, reason, m.last_t_s);
  return Status::Ok();
}

Status Service::CommitOne(int estimator) {
  Monitor& m = *monitors_[estimator];
  auto fail = [&](const std::string& message) {
    Report(ErrorKind::kCommit, estimator, 0, message);
    return Status::Config(message);
  };
  if (!m.stats) {
    return fail("commit: estimator '" + m.spec.name +
                "' cannot learn (learn.enabled is false in the service config)");
  }
  if (m.spec.learned_config_path.empty()) {
    return fail("commit: estimator '" + m.spec.name +
                "' has no learned_config path in the service config");
  }
  // The calibrator's options: the running config's rules.
  calib::CalibratorOptions options;
  options.estimator = m.config.estimator.empty() ? m.spec.name : m.config.estimator;
  options.signal = m.config.signal;
  options.bin_width_mps = m.config.bin_width_mps;
  options.cutoff = m.config.cutoff;
  options.fp_rate = m.config.fp_rate;
  // The threshold rule is the learn block's (calibrate's default): the
  // running config records the pooling it got, the windows' quantile when
  // it was calibrated on one flight.
  options.threshold_pooling = m.spec.learn.threshold_pooling;
  options.scale_beyond_calibrated_speeds = m.config.cutoff.rule == CutoffRule::kDetectable;
  options.min_bin_windows = m.config.min_bin_windows;
  options.min_threshold_windows = m.config.min_threshold_windows;
  options.table_max_speed_mps = m.spec.learn.max_speed_mps;
  options.tool_version = options_.tool_version;
  options.created_utc = options_.created_utc.empty() ? UtcNowText() : options_.created_utc;
  // The provenance entry of this run's learning.
  InputProvenance live;
  live.path = "live:" + m.spec.name + " (learned " +
              FormatNumber(std::round(m.stats->flight_time_s() * 1000.0) / 1000.0) +
              " s of flight, stream t " + FormatNumber(m.learn_first_t_s) + " .. " +
              FormatNumber(m.learn_last_t_s) + " s)";
  live.samples = m.learned_samples;
  live.windows = m.stats->windows();
  live.healthy_windows = m.stats->windows();
  std::vector<InputProvenance>* inputs = m.stats->mutable_inputs();
  if (m.live_input < 0) {
    m.live_input = static_cast<int>(inputs->size());
    inputs->push_back(live);
  } else {
    (*inputs)[m.live_input] = live;
  }
  // This run counts as one input of the IMU block once it learned an
  // IMU-scored window.
  calib::ImuStats* imu = m.stats->mutable_imu();
  if (imu != nullptr && imu->windows() > 0 && !m.imu_learned_input) {
    imu->AddInput();
    m.imu_learned_input = true;
  }
  DetectorConfig learned;
  calib::StatsConfigSummary summary;
  Status status = m.stats->ToConfig(options, &learned, &summary);
  if (!status.ok()) return fail("commit: estimator '" + m.spec.name + "': " + status.message());
  // The IMU channel from the imu and att lines learned (calib/imu_stats.h);
  // without them the learned config is velocity-only.
  if (imu != nullptr && imu->windows() > 0) {
    status = calib::ImuSpecFromStats(*m.stats, learned, &learned.imu, nullptr);
    if (!status.ok()) {
      learned.imu = ImuChannelSpec();
      Report(ErrorKind::kImu, estimator, 0,
             "commit: estimator '" + m.spec.name + "': the IMU channel is not learned (" +
                 status.message() + "); the learned config is velocity-only");
    }
  }
  learned.debounce = m.config.debounce;
  status = learned.Validate();
  if (!status.ok()) return fail("commit: " + status.message());
  // The statistics and the learned config: both whole, or neither replaced.
  const std::string config_text = FormatDetectorConfig(learned);
  const std::string stats_text =
      m.spec.learn.stats_path.empty() ? std::string() : m.stats->Format();
  std::vector<OutputFile> outputs = {{m.spec.learned_config_path, config_text}};
  if (!stats_text.empty()) outputs.push_back({m.spec.learn.stats_path, stats_text});
  status = WriteFilesAtomically(outputs);
  if (!status.ok()) return fail("commit: " + status.message());
  listener_->OnCommit(estimator, m.spec.learned_config_path, m.spec.learn.stats_path,
                      summary, learned);
  status = Switch(estimator, std::move(learned), m.spec.learned_config_path, "commit");
  if (!status.ok()) return fail("commit: switching: " + status.message());
  return Status::Ok();
}

Status Service::Commit(int estimator) {
  if (estimator >= 0) return CommitOne(estimator);
  Status first;
  for (int i = 0; i < static_cast<int>(monitors_.size()); ++i) {
    if (!monitors_[i]->stats) continue;
    const Status status = CommitOne(i);
    if (!status.ok() && first.ok()) first = status;
  }
  return first;
}

Status Service::Reload(int estimator, const std::string& path) {
  if (estimator < 0 || estimator >= static_cast<int>(monitors_.size())) {
    return Status::Invalid("reload: needs one estimator");
  }
  Monitor& m = *monitors_[estimator];
  DetectorConfig config;
  Status status = LoadDetectorConfig(path, &config);
  if (status.ok()) status = Switch(estimator, std::move(config), path, "reload");
  if (!status.ok()) {
    Report(ErrorKind::kReload, estimator, 0,
           "reload of '" + m.spec.name + "' from " + path + " failed, keeping " +
               m.config_path + ": " + status.message());
    return status;
  }
  if (m.stats) {
    // Statistics of another geometry cannot continue.
    const calib::StatsGeometry& g = m.stats->geometry();
    const AnalyzerOptions& a = m.detector->analyzer().options();
    if (g.signal != calib::StatsGeometry::For(a, g.bin_width_mps, g.speed_bins).signal ||
        g.bin_width_mps != m.config.bin_width_mps) {
      status = CreateStats(&m);
      if (status.ok() && m.learning) StartFlight(estimator);
      m.learned_samples = 0;
      m.live_input = -1;
      m.imu_learned_input = false;
      m.learn_first_t_s = m.learn_last_t_s = kNan;
      if (!status.ok()) {
        m.learning = false;
        Report(ErrorKind::kReload, estimator, 0, "learning stopped: " + status.message());
      }
    }
    // IMU scores of another residual or latency cannot continue either.
    const calib::ImuStats* imu = m.stats ? m.stats->imu() : nullptr;
    const bool imu_changed =
        imu != nullptr &&
        (imu->geometry().residual.gravity_mps2 != m.imu_residual.gravity_mps2 ||
         imu->geometry().residual.bias_horizon_s != m.imu_residual.bias_horizon_s ||
         imu->geometry().latency_s != m.imu_latency_s);
    if (imu_changed) {
      calib::ImuStatsGeometry g = imu->geometry();
      g.residual = m.imu_residual;
      g.latency_s = m.imu_latency_s;
      std::unique_ptr<calib::ImuStats> fresh;
      if (calib::ImuStats::Create(g, &fresh).ok()) m.stats->set_imu(std::move(fresh));
      m.imu_learned_input = false;
    }
  }
  return Status::Ok();
}

ServiceStatus Service::GetStatus(double now_s) const {
  ServiceStatus s;
  s.uptime_s = now_s - start_s_;
  s.lines = lines_;
  s.malformed = malformed_;
  s.suppressed_errors = suppressed_;
  if (counters_) {
    s.received = counters_->received();
    s.dropped = counters_->dropped();
  }
  for (const auto& mp : monitors_) {
    const Monitor& m = *mp;
    EstimatorStatus e;
    e.name = m.spec.name;
    e.health = m.tracker.health();
    e.config_path = m.config_path;
    e.samples = m.samples;
    e.rejected = m.rejected;
    e.invalid = m.invalid;
    e.wrong_rate = m.wrong_rate;
    e.rate_hz = m.rate->rate_hz();
    e.decisions = m.decisions;
    e.scored = m.scored;
    e.flagged = m.flagged;
    e.last_t_s = m.last_t_s;
    e.silent_s = now_s - m.last_wall_s;
    e.learning = m.learning;
    e.learned_windows = m.stats ? m.stats->windows() : 0;
    e.learned_flights = m.stats ? m.stats->flights() : 0;
    e.learned_s = m.stats ? m.stats->flight_time_s() : 0.0;
    e.switches = m.switches;
    e.last_decision = m.last_decision;
    s.estimators.push_back(std::move(e));
  }
  return s;
}

void Service::ReportStatus(double now_s) {
  last_status_s_ = now_s;
  listener_->OnStatus(GetStatus(now_s));
}

void Service::Tick(double now_s) {
  // The error rate limit counts per second of wall time.
  const double second = std::floor(now_s);
  if (second != error_second_) {
    error_second_ = second;
    errors_this_second_ = 0;
  }
  for (std::size_t i = 0; i < monitors_.size(); ++i) {
    Monitor& m = *monitors_[i];
    if (m.tracker.health() != Health::kStale &&
        now_s - m.last_wall_s > m.spec.stale_timeout_s) {
      const Health from = m.tracker.health();
      m.tracker.SetStale(true);
      listener_->OnHealthChange(static_cast<int>(i), m.last_t_s, from, Health::kStale);
    }
  }
  if (config_.status_interval_s > 0.0 && now_s - last_status_s_ >= config_.status_interval_s) {
    ReportStatus(now_s);
  }
}

Status Service::Finish(double now_s) {
  Status status;
  if (options_.learn_all) status = Commit(-1);
  ReportStatus(now_s);
  return status;
}

}  // namespace lostplot::service
