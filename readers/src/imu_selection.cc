// The IMU channel of a log (issue 16): which IMU and which attitude sit
// beside the chosen velocity (SelectImu), and the stream columns made of
// them (AttachImuChannel): the attitude world (z up) from body at each
// velocity stamp, and the IMU averaged over each velocity interval
// (ResampleImuToStamps), both in the velocity's body frame.
//
// Frames (detector/IMU_CONSISTENCY.md wants world z up and the IMU in the
// body frame the velocity is expressed in):
//   - PX4 and ArduPilot: attitude NED from FRD, IMU and body velocity FRD.
//     The attitude becomes ENU from FRD, q_enu_frd = q_enu_ned * q_ned_frd;
//     the body frame stays FRD (the velocity's, as lostplot has always
//     written it), so the IMU is taken as logged.
//   - ROS (REP 103/105): the odometry's orientation is its world (ENU, z
//     up) from its child frame, the frame of its twist; sensor_msgs/Imu is
//     taken as expressed in that same body frame (no TF is read).
#include <algorithm>
#include <cmath>
#include <deque>
#include <limits>
#include <map>

#include <Eigen/Geometry>

#include "internal.h"
#include "lostplot/base/number_format.h"
#include "lostplot/detector/imu_consistency.h"
#include "lostplot/readers/log_reader.h"

namespace lostplot::readers {

namespace {

// An attitude sample this far from a velocity stamp at most is used for it
// (at the ends of the attitude's span; inside it the two samples around
// the stamp are interpolated and may be at most twice this apart), s.
constexpr double kMaxAttitudeGapS = 0.2;

// IMU gaps longer than this many IMU periods are errors (the spectral
// channel's dropout rule, IMU_CONSISTENCY.md).
constexpr double kMaxImuGapPeriods = 2.5;

// How close to the IMU's first or last sample a gap is taken as the
// logger's start or end, s.
constexpr double kEdgeS = 2.0;

bool HasOwnOrientation(const Series& s) {
  return !s.t_s.empty() && s.q.size() == s.t_s.size();
}

bool IsImu(const Series& s) { return s.kind == SeriesKind::kImu; }

// The series called `topic`: instance `instance` (or 0, or the only one).
const Series* FindInstance(const LogContents& c, const std::string& topic,
                           int instance) {
  const Series* s = c.Find(topic, instance);
  if (s == nullptr && instance != 0) s = c.Find(topic, 0);
  if (s == nullptr) s = c.Find(topic, -1);
  return s;
}

// q_enu_ned: the rotation taking NED vectors to ENU (x and y swapped, z
// negated), a half turn about (1, 1, 0) / sqrt(2).
constexpr double kHalfSqrt2 = 0.70710678118654752440;

Quaternion Multiply(const Quaternion& a, const Quaternion& b) {
  return {a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3],
          a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2],
          a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1],
          a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0]};
}

// Spherical interpolation from a (u = 0) to b (u = 1) along the shorter
// arc (Eigen's slerp takes b or -b, whichever is on a's hemisphere), then
// normalised.
Quaternion Slerp(const Quaternion& a, const Quaternion& b, double u) {
  const Eigen::Quaterniond qa(a[0], a[1], a[2], a[3]), qb(b[0], b[1], b[2], b[3]);
  const Eigen::Quaterniond q = qa.slerp(u, qb);
  return Normalised({q.w(), q.x(), q.y(), q.z()});
}

}  // namespace

std::string ImuSelectionFlags(const Series& s) {
  std::string flags = "--imu-topic " + s.topic;
  if (s.instance >= 0) flags += " --imu-instance " + std::to_string(s.instance);
  return flags;
}

std::string AttitudeSelectionFlags(const Series& s) {
  return "--attitude-topic " + s.topic;
}

Quaternion EnuFromNed(const Quaternion& ned_q_body) {
  return Normalised(Multiply({0.0, kHalfSqrt2, kHalfSqrt2, 0.0}, ned_q_body));
}

Status SelectImu(const LogContents& c, const ReadOptions& o, const Series& velocity,
                 ImuChoice* choice) {
  *choice = ImuChoice();
  const std::string& path = c.path;
  for (const Series& s : c.series) {
    if (IsImu(s) && !s.t_s.empty()) choice->imu_candidates.push_back(&s);
  }
  if (o.imu_topic == "none") {
    choice->off_reason = "--imu-topic none";
    return Status::Ok();
  }
  choice->explicit_choice =
      !o.imu_topic.empty() || o.imu_instance >= 0 || !o.attitude_topic.empty();
  // The IMU.
  if (!o.imu_topic.empty()) {
    std::vector<const Series*> matches;
    for (const Series& s : c.series) {
      if (s.topic == o.imu_topic) matches.push_back(&s);
    }
    if (matches.empty()) {
      return Status::Invalid(path + ": --imu-topic: no topic '" + o.imu_topic + "' in the log");
    }
    const Series* pick = nullptr;
    for (const Series* s : matches) {
      if (matches.size() == 1 && o.imu_instance < 0) pick = s;
      if (s->instance == (o.imu_instance < 0 ? 0 : o.imu_instance)) pick = s;
    }
    if (pick == nullptr) {
      return Status::Invalid(path + ": --imu-topic " + o.imu_topic + ": no instance " +
                             std::to_string(o.imu_instance < 0 ? 0 : o.imu_instance));
    }
    if (!IsImu(*pick)) {
      return Status::Invalid(path + ": --imu-topic: topic '" + pick->topic + "' is of type " +
                             pick->type + ", which holds no IMU samples lostplot reads; "
                             "expected PX4 sensor_combined, ArduPilot IMU or sensor_msgs/Imu");
    }
    if (pick->t_s.empty()) {
      return Status::Input(path + ": --imu-topic: topic '" + pick->topic +
                           "' has no decoded IMU samples (" + std::to_string(pick->count) +
                           " messages)");
    }
    choice->imu = pick;
  } else {
    const char* name = c.format == LogFormat::kULog        ? "sensor_combined"
                       : c.format == LogFormat::kDataFlash ? "IMU"
                                                           : nullptr;
    if (name != nullptr) {
      for (const Series* s : choice->imu_candidates) {
        if (s->topic != name) continue;
        if (o.imu_instance >= 0 ? s->instance == o.imu_instance
                                : (choice->imu == nullptr || s->instance < choice->imu->instance)) {
          choice->imu = s;
        }
      }
      choice->imu_why = c.format == LogFormat::kULog
                            ? "PX4 default: sensor_combined"
                            : "ArduPilot default: IMU, primary instance";
    } else if (choice->imu_candidates.size() == 1) {
      choice->imu = choice->imu_candidates[0];
      choice->imu_why = "the only topic with IMU samples";
    } else if (choice->imu_candidates.size() > 1) {
      std::string list;
      for (const Series* s : choice->imu_candidates) list += " [" + ImuSelectionFlags(*s) + "]";
      choice->off_reason = std::to_string(choice->imu_candidates.size()) +
                           " topics hold IMU samples; choose one:" + list;
      return Status::Ok();
    }
    if (choice->imu == nullptr && o.imu_instance >= 0 && name != nullptr) {
      return Status::Invalid(path + ": --imu-instance " + std::to_string(o.imu_instance) +
                             ": the log has no " + name + " of that instance");
    }
    if (choice->imu == nullptr) {
      choice->off_reason = "no IMU in the log";
      return Status::Ok();
    }
  }
  // The attitude.
  if (!o.attitude_topic.empty()) {
    const Series* a = FindInstance(c, o.attitude_topic, velocity.instance);
    if (a == nullptr) {
      return Status::Invalid(path + ": --attitude-topic: no topic '" + o.attitude_topic +
                             "' (of one instance) in the log");
    }
    if (!HasOwnOrientation(*a)) {
      return Status::Invalid(path + ": --attitude-topic: topic '" + a->topic + "' (" + a->type +
                             ") holds no orientation lostplot reads");
    }
    if (a == &velocity) {
      choice->attitude_own = true;
    } else {
      choice->attitude_series = a;
    }
  } else if (HasOwnOrientation(velocity)) {
    choice->attitude_own = true;
    choice->attitude_why = "the velocity's own orientation";
  } else {
    std::string topic = velocity.attitude_topic;
    if (topic.empty() && c.format == LogFormat::kULog) topic = "vehicle_attitude";
    if (topic.empty() && c.format == LogFormat::kDataFlash) topic = "ATT";
    const Series* a = topic.empty() ? nullptr : FindInstance(c, topic, velocity.instance);
    if (a == nullptr || !HasOwnOrientation(*a)) {
      choice->off_reason = "no attitude beside " + SelectionFlags(velocity) +
                           (topic.empty() ? std::string(" (its messages carry no orientation)")
                                          : " (looked for '" + topic + "')") +
                           "; give --attitude-topic";
      return Status::Ok();
    }
    choice->attitude_series = a;
    choice->attitude_why = "the attitude beside the velocity";
  }
  return Status::Ok();
}

namespace internal {

Status AttachImuChannel(const LogContents& c, const ReadOptions& o, const Series& velocity,
                        VelocityStream* stream, std::vector<std::string>* notes) {
  ImuChoice choice;
  LOSTPLOT_RETURN_IF_ERROR(SelectImu(c, o, velocity, &choice));
  const std::string what = c.path + " " + SelectionFlags(velocity);
  if (!choice.off_reason.empty()) {
    if (choice.explicit_choice) {
      return Status::Input(what + ": IMU channel: " + choice.off_reason);
    }
    if (!choice.imu_candidates.empty() || !o.imu_topic.empty()) {
      notes->push_back(what + ": IMU channel off: " + choice.off_reason);
    }
    return Status::Ok();
  }
  const Series& imu_series = *choice.imu;
  const Series& att = choice.attitude_own ? velocity : *choice.attitude_series;
  const std::string imu_what = c.path + " " + ImuSelectionFlags(imu_series);
  const std::string att_what = c.path + " " + SelectionFlags(att);
  // A failure of the default choice leaves the channel off, said in a note;
  // of a named one it is an error.
  auto fail = [&](const Status& status) {
    if (choice.explicit_choice) return status;
    notes->push_back(what + ": IMU channel off: " + status.message());
    return Status::Ok();
  };
  // The IMU in log order (out of order is an error of ResampleImuToStamps).
  ImuSeries imu;
  imu.source = imu_what;
  const std::size_t m = imu_series.t_s.size();
  if (imu_series.f_mps2.size() != m || imu_series.w_rps.size() != m) {
    return Status::Input(imu_what + ": internal: IMU columns of unequal length");
  }
  // Reserved once (a long log's columns would otherwise grow by doubling).
  for (auto* column : {&imu.t_s, &imu.ax_mps2, &imu.ay_mps2, &imu.az_mps2, &imu.wx_rps,
                       &imu.wy_rps, &imu.wz_rps}) {
    column->reserve(m);
  }
  for (std::size_t j = 0; j < m; ++j) {
    imu.t_s.push_back(imu_series.t_s[j]);
    imu.ax_mps2.push_back(imu_series.f_mps2[j][0]);
    imu.ay_mps2.push_back(imu_series.f_mps2[j][1]);
    imu.az_mps2.push_back(imu_series.f_mps2[j][2]);
    imu.wx_rps.push_back(imu_series.w_rps[j][0]);
    imu.wy_rps.push_back(imu_series.w_rps[j][1]);
    imu.wz_rps.push_back(imu_series.w_rps[j][2]);
  }
  if (m < 2) return fail(Status::Input(imu_what + ": fewer than two IMU samples"));
  // Gaps within kEdgeS of the IMU's first or last sample (a logger starting
  // or stopping) cut that edge off; a gap further inside is an error of
  // ResampleImuToStamps.
  {
    const double rate_hz = MedianSampleRateHz(imu.t_s);
    const double max_gap_s = rate_hz > 0 ? kMaxImuGapPeriods / rate_hz : 0.0;
    std::size_t begin = 0, end = m;
    for (std::size_t j = 1; j < m && rate_hz > 0; ++j) {
      if (!(imu.t_s[j] - imu.t_s[j - 1] > max_gap_s)) continue;
      if (imu.t_s[j - 1] <= imu.t_s[0] + kEdgeS) begin = j;
      if (imu.t_s[j] >= imu.t_s[m - 1] - kEdgeS && end == m) end = j;
    }
    if (begin > 0 || end < m) {
      if (end < begin + 2) {
        return fail(Status::Input(imu_what + ": no stretch of the IMU without gaps"));
      }
      std::vector<double>* columns[7] = {&imu.t_s, &imu.ax_mps2, &imu.ay_mps2, &imu.az_mps2,
                                         &imu.wx_rps, &imu.wy_rps, &imu.wz_rps};
      for (auto* column : columns) {
        column->erase(column->begin() + end, column->end());
        column->erase(column->begin(), column->begin() + begin);
      }
      notes->push_back(imu_what + ": " + std::to_string(begin + (m - end)) +
                       " IMU samples before a gap at its start or after one at its end "
                       "left out of the IMU channel");
    }
  }
  // An IMU that starts or ends within kMaxImuGapPeriods periods of the
  // velocity's first or last sample is held to it (its end sample
  // repeated), as a gap that short inside the span would be bridged.
  {
    const double period_s = 1.0 / std::max(MedianSampleRateHz(imu.t_s), 1e-9);
    const double reach_s = kMaxImuGapPeriods * period_s;
    std::vector<double>* columns[7] = {&imu.t_s, &imu.ax_mps2, &imu.ay_mps2, &imu.az_mps2,
                                       &imu.wx_rps, &imu.wy_rps, &imu.wz_rps};
    if (stream->size() > 0 && stream->t_s.front() < imu.t_s.front() - period_s &&
        stream->t_s.front() >= imu.t_s.front() - reach_s) {
      for (auto* column : columns) column->insert(column->begin(), column->front());
      imu.t_s.front() = stream->t_s.front();
    }
    if (stream->size() > 0 && stream->t_s.back() > imu.t_s.back() &&
        stream->t_s.back() <= imu.t_s.back() + reach_s) {
      for (auto* column : columns) column->push_back(column->back());
      imu.t_s.back() = stream->t_s.back();
    }
  }
  // The attitude, world z up, in time order (a repeated stamp keeps the
  // first sample).
  const bool ned = c.format == LogFormat::kULog || c.format == LogFormat::kDataFlash;
  std::vector<std::size_t> order(att.t_s.size());
  for (std::size_t k = 0; k < order.size(); ++k) order[k] = k;
  std::stable_sort(order.begin(), order.end(),
                   [&](std::size_t a, std::size_t b) { return att.t_s[a] < att.t_s[b]; });
  std::vector<double> ta;
  std::vector<Quaternion> qa;
  ta.reserve(order.size());
  qa.reserve(order.size());
  for (std::size_t k : order) {
    const Quaternion& q = att.q[k];
    const double norm = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
    if (!std::isfinite(att.t_s[k]) || !(norm > 0.5 && norm < 2.0)) continue;
    if (!ta.empty() && !(att.t_s[k] > ta.back())) continue;
    ta.push_back(att.t_s[k]);
    qa.push_back(ned ? EnuFromNed(q) : Normalised(q));
  }
  if (ta.empty()) {
    return fail(Status::Input(att_what + ": attitude for the IMU channel: no sample with a "
                              "finite time and a quaternion q of norm in (0.5, 2)"));
  }
  // The span both cover: velocity samples outside it are dropped.
  const double lo = std::max(imu.t_s[0] - (imu.t_s[1] - imu.t_s[0]), ta.front() - kMaxAttitudeGapS);
  const double hi = std::min(imu.t_s.back(), ta.back() + kMaxAttitudeGapS);
  std::size_t first = 0, last = stream->size();
  while (first < last && stream->t_s[first] < lo) ++first;
  while (last > first && stream->t_s[last - 1] > hi) --last;
  if (last - first < 3) {
    return fail(Status::Input(what + ": the IMU (" + imu_what + ", " +
                              FormatNumber(imu.t_s.front()) + " .. " +
                              FormatNumber(imu.t_s.back()) + " s) and the attitude (" +
                              FormatNumber(ta.front()) + " .. " + FormatNumber(ta.back()) +
                              " s) cover fewer than 3 of the velocity samples"));
  }
  // The IMU never changes the velocity channel by default: when it does not
  // cover every velocity sample the default channel is off and psd/detect of
  // the velocity stay as without an IMU; a named IMU (or attitude) analyses
  // the covered span only, said in a note.
  if ((first > 0 || last < stream->size()) && !choice.explicit_choice) {
    return fail(Status::Input(
        "the IMU (" + imu_what + ", " + FormatNumber(imu.t_s.front()) + " .. " +
        FormatNumber(imu.t_s.back()) + " s) and the attitude (" + FormatNumber(ta.front()) +
        " .. " + FormatNumber(ta.back()) + " s) leave " +
        std::to_string(stream->size() - (last - first)) +
        " velocity samples uncovered; name the IMU (--imu-topic) to analyse the covered span "
        "only"));
  }
  // The attitude at each kept stamp.
  const std::size_t n = last - first;
  std::vector<Quaternion> q_at(n);
  for (std::size_t i = 0; i < n; ++i) {
    const double t = stream->t_s[first + i];
    const auto it = std::lower_bound(ta.begin(), ta.end(), t);
    if (it == ta.end()) {
      q_at[i] = qa.back();
    } else if (*it == t || it == ta.begin()) {
      q_at[i] = qa[it - ta.begin()];
    } else {
      const std::size_t hi_k = it - ta.begin(), lo_k = hi_k - 1;
      const double gap = ta[hi_k] - ta[lo_k];
      if (gap > 2 * kMaxAttitudeGapS) {
        return fail(Status::Input(att_what + ": attitude gap of " + FormatNumber(gap) +
                                  " s (" + FormatNumber(ta[lo_k]) + " .. " +
                                  FormatNumber(ta[hi_k]) + " s) around the velocity sample at " +
                                  FormatNumber(t) + " s; the IMU channel needs the attitude "
                                  "within " + FormatNumber(kMaxAttitudeGapS) + " s"));
      }
      q_at[i] = Slerp(qa[lo_k], qa[hi_k], (t - ta[lo_k]) / gap);
    }
  }
  VelocityStream out;
  out.source = stream->source;
  out.comments = stream->comments;
  for (auto* column : {&out.t_s, &out.vx_mps, &out.vy_mps, &out.vz_mps}) column->reserve(n);
  for (std::size_t i = first; i < last; ++i) {
    out.Append(stream->t_s[i], stream->vx_mps[i], stream->vy_mps[i], stream->vz_mps[i]);
  }
  for (int k = 0; k < 4; ++k) {
    out.extra_names.push_back(kAttitudeColumns[k]);
    out.extra_columns.emplace_back(n);
    for (std::size_t i = 0; i < n; ++i) out.extra_columns.back()[i] = q_at[i][k];
  }
  const Status resampled = ResampleImuToStamps(imu, kMaxImuGapPeriods, &out);
  if (!resampled.ok()) return fail(resampled);
  const std::size_t dropped = stream->size() - n;
  *stream = std::move(out);
  const std::string imu_how = ImuSelectionFlags(imu_series) + " (" + imu_series.type + ", " +
                              FormatNumber(std::round(MedianSampleRateHz(imu.t_s) * 10) / 10) +
                              " Hz, body frame " + imu_series.frame + ")";
  const std::string att_how =
      (choice.attitude_own ? std::string("the velocity's own orientation")
                           : SelectionFlags(att).substr(8)) +
      (ned ? ", NED rotated to ENU (world z up)" : ", world z up (REP 103)");
  stream->comments.push_back(" imu: " + imu_how + "; attitude: " + att_how);
  notes->push_back(what + ": IMU channel on: " + imu_how + (choice.imu_why.empty() ? "" : " [" + choice.imu_why + "]") +
                   "; attitude " + att_how);
  if (dropped > 0) {
    notes->push_back(what + ": " + std::to_string(dropped) +
                     " velocity samples outside the span of the IMU and the attitude dropped "
                     "(the IMU channel needs both on every interval)");
  }
  return Status::Ok();
}

namespace {

// More distinct IMU intervals than this, or more IMU samples within kEdgeS
// of an end (or attitude or velocity stamps waiting for the other in the
// checks), and ImuChannelSummary leaves the log to the whole path.
constexpr std::size_t kMaxDistinctIntervals = std::size_t{1} << 16;
constexpr std::size_t kMaxEdgeSamples = std::size_t{1} << 20;

// One IMU sample and its index in the log's IMU series.
struct IndexedImuSample {
  std::size_t j;
  double t_s;
};

// MedianSampleRateHz of a series whose `n` intervals are counted in
// `counts`, exactly (the same middle elements, the same arithmetic).
double MedianRateHz(const std::map<double, std::uint64_t>& counts, std::uint64_t n) {
  if (n == 0) return 0.0;
  auto order = [&](std::uint64_t k) {
    for (const auto& [interval, count] : counts) {
      if (k < count) return interval;
      k -= count;
    }
    return counts.rbegin()->first;
  };
  const std::uint64_t mid = n / 2;
  double median = order(mid);
  if (n % 2 == 0) median = 0.5 * (median + order(mid - 1));
  return median > 0.0 ? 1.0 / median : 0.0;
}

}  // namespace

struct ImuChannelSummary::State {
  State(const LogContents& c, const Series& v, const ImuChoice& ch)
      : contents(c), velocity(v), choice(ch),
        attitude(ch.attitude_own ? v : *ch.attitude_series) {}
  const LogContents& contents;
  const Series& velocity;
  const ImuChoice& choice;
  const Series& attitude;
  // Why the whole path is needed; empty while the summary holds.
  std::string stop;
  // The IMU: its count, first and last stamps, interval counts, the
  // samples from its start to one past the last interval starting within
  // kEdgeS of it, and from one before the first stamp within kEdgeS of its
  // end.
  std::size_t m = 0;
  double t0_s = 0.0, last_t_s = 0.0;
  std::map<double, std::uint64_t> counts;
  std::uint64_t intervals = 0;
  std::vector<IndexedImuSample> head;
  std::deque<IndexedImuSample> tail;
  // The attitude: its first and last usable stamps (AttachImuChannel's
  // `ta` front and back).
  bool any_attitude = false, any_usable = false;
  double last_attitude_t_s = 0.0, ta_front_s = 0.0, ta_back_s = 0.0;
  // The decision: the IMU's span as AttachImuChannel holds it, the span
  // both cover, the notes.
  double imu_front_s = 0.0, imu_back_s = 0.0, lo_s = 0.0, hi_s = 0.0;
  std::string edge_note, off_message;
  // Where the channel is on: the IMU samples kept ([begin, end) of the log
  // series), its ends held to the velocity's, the held series' rate.
  std::size_t begin = 0, end = 0;
  bool front_held = false, back_held = false, on = false;
  double first_kept_s = 0.0, last_kept_s = 0.0, held_rate_hz = 0.0;
  // The checks of every interval (CheckImu, CheckAttitude, CheckKept): the
  // first failure of each, in the whole path's order of checks.
  std::size_t check_j = 0;
  double check_prev_t_s = 0.0;
  std::string attitude_gap, non_finite, imu_gap;
  std::deque<double> usable_t_s, pending_t_s;
  bool any_checked_usable = false;
  double last_checked_usable_s = 0.0, last_kept_check_s = 0.0;
  std::map<double, std::uint64_t> kept_counts;
  std::uint64_t kept_intervals = 0;
  bool any_kept_check = false;

  void Stop(const std::string& why) {
    if (stop.empty()) stop = why;
  }

  // ResampleImuToStamps' check of the gap before held sample `jh` at
  // `t_s`, the one before at `prev_s`; the first failure is kept.
  void CheckGap(std::size_t jh, double t_s, double prev_s) {
    const double max_gap_s = kMaxImuGapPeriods / held_rate_hz;
    if (imu_gap.empty() && t_s - prev_s > max_gap_s && t_s > first_kept_s &&
        prev_s < last_kept_s) {
      imu_gap = contents.path + " " + ImuSelectionFlags(*choice.imu) + ": IMU gap of " +
                FormatNumber(t_s - prev_s) + " s before sample " + std::to_string(jh) +
                " (t = " + FormatNumber(t_s) + " s), over " + FormatNumber(kMaxImuGapPeriods) +
                " IMU periods";
    }
  }
};

ImuChannelSummary::ImuChannelSummary(const LogContents& contents, const Series& velocity,
                                     const ImuChoice& choice)
    : state_(std::make_unique<State>(contents, velocity, choice)) {}

ImuChannelSummary::~ImuChannelSummary() = default;

bool ImuChannelSummary::IsImu(const Series& s) const {
  return s.topic == state_->choice.imu->topic && s.instance == state_->choice.imu->instance;
}

bool ImuChannelSummary::IsAttitude(const Series& s) const {
  return s.topic == state_->attitude.topic && s.instance == state_->attitude.instance;
}

void ImuChannelSummary::TakeImu(const Series& s) {
  State& st = *state_;
  const std::size_t n = s.t_s.size();
  if (s.f_mps2.size() != n || s.w_rps.size() != n) st.Stop("IMU columns of unequal length");
  for (std::size_t i = 0; i < n && st.stop.empty(); ++i) {
    const double t = s.t_s[i];
    // The whole path keeps the IMU in log order; in time order, the gaps
    // at its ends lie within kEdgeS of its first and last stamps.
    if (!std::isfinite(t) || (st.m > 0 && !(t > st.last_t_s))) {
      return st.Stop("IMU stamps out of time order");
    }
    if (st.m == 0) st.t0_s = t;
    if (st.m > 0) {
      ++st.counts[t - st.last_t_s];
      ++st.intervals;
      if (st.counts.size() > kMaxDistinctIntervals) return st.Stop("too many distinct IMU intervals");
    }
    const IndexedImuSample sample{st.m, t};
    if (st.head.size() == st.m && (st.m <= 1 || st.head[st.m - 2].t_s <= st.t0_s + kEdgeS)) {
      st.head.push_back(sample);
    }
    st.tail.push_back(sample);
    while (st.tail.size() >= 2 && st.tail[1].t_s < t - kEdgeS) st.tail.pop_front();
    if (st.head.size() > kMaxEdgeSamples || st.tail.size() > kMaxEdgeSamples) {
      return st.Stop("too many IMU samples near its ends");
    }
    ++st.m;
    st.last_t_s = t;
  }
}

void ImuChannelSummary::TakeAttitude(const Series& s) {
  State& st = *state_;
  const std::size_t n = s.t_s.size();
  if (s.q.size() != n) st.Stop("attitude columns of unequal length");
  for (std::size_t i = 0; i < n && st.stop.empty(); ++i) {
    const double t = s.t_s[i];
    // The whole path sorts the attitude stably: in time order, no change.
    if (!std::isfinite(t) || (st.any_attitude && t < st.last_attitude_t_s)) {
      return st.Stop("attitude stamps out of time order");
    }
    st.any_attitude = true;
    st.last_attitude_t_s = t;
    const Quaternion& q = s.q[i];
    const double norm = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
    if (!(norm > 0.5 && norm < 2.0)) continue;
    if (st.any_usable && !(t > st.ta_back_s)) continue;
    if (!st.any_usable) st.ta_front_s = t;
    st.any_usable = true;
    st.ta_back_s = t;
  }
}

std::string ImuChannelSummary::Decide(double first_kept_s, double last_kept_s,
                                      std::size_t kept) {
  State& st = *state_;
  if (!st.stop.empty()) return st.stop;
  const std::string imu_what = st.contents.path + " " + ImuSelectionFlags(*st.choice.imu);
  const std::string att_what = st.contents.path + " " + SelectionFlags(st.attitude);
  if (st.m < 2) {
    st.off_message = imu_what + ": fewer than two IMU samples";
    return "";
  }
  // The gaps at the ends (AttachImuChannel's loop, over the samples kept
  // near the ends: the only places its conditions can hold).
  const double rate_hz = MedianRateHz(st.counts, st.intervals);
  const double max_gap_s = rate_hz > 0 ? kMaxImuGapPeriods / rate_hz : 0.0;
  std::size_t begin = 0, end = st.m;
  for (std::size_t k = 1; k < st.head.size() && rate_hz > 0; ++k) {
    if (st.head[k].t_s - st.head[k - 1].t_s > max_gap_s && st.head[k - 1].t_s <= st.t0_s + kEdgeS) {
      begin = st.head[k].j;
    }
  }
  for (std::size_t k = 1; k < st.tail.size() && rate_hz > 0; ++k) {
    if (st.tail[k].t_s - st.tail[k - 1].t_s > max_gap_s &&
        st.tail[k].t_s >= st.last_t_s - kEdgeS && end == st.m) {
      end = st.tail[k].j;
    }
  }
  std::uint64_t intervals = st.intervals;
  if (begin > 0 || end < st.m) {
    if (end < begin + 2) {
      st.off_message = imu_what + ": no stretch of the IMU without gaps";
      return "";
    }
    st.edge_note = imu_what + ": " + std::to_string(begin + (st.m - end)) +
                   " IMU samples before a gap at its start or after one at its end "
                   "left out of the IMU channel";
    // The intervals cut off: those ending at or before `begin` (all in
    // the head) and those ending at or after `end` (all in the tail).
    auto remove = [&](double interval) {
      const auto it = st.counts.find(interval);
      if (--it->second == 0) st.counts.erase(it);
      --intervals;
    };
    for (std::size_t k = 1; k < st.head.size(); ++k) {
      if (st.head[k].j <= begin) remove(st.head[k].t_s - st.head[k - 1].t_s);
    }
    for (std::size_t k = 1; k < st.tail.size(); ++k) {
      if (st.tail[k].j >= end) remove(st.tail[k].t_s - st.tail[k - 1].t_s);
    }
  }
  auto stamp = [&](std::size_t j) {
    for (const IndexedImuSample& s : st.head) {
      if (s.j == j) return s.t_s;
    }
    for (const IndexedImuSample& s : st.tail) {
      if (s.j == j) return s.t_s;
    }
    return std::numeric_limits<double>::quiet_NaN();
  };
  // The IMU held to the velocity's ends (its end samples repeated).
  const double period_s = 1.0 / std::max(MedianRateHz(st.counts, intervals), 1e-9);
  const double reach_s = kMaxImuGapPeriods * period_s;
  double imu_t0 = stamp(begin), imu_t1 = stamp(begin + 1), imu_back = stamp(end - 1);
  if (!std::isfinite(imu_t0) || !std::isfinite(imu_t1) || !std::isfinite(imu_back)) {
    return "IMU samples near its ends not kept";  // Not expected: the head and tail hold them.
  }
  if (first_kept_s < imu_t0 - period_s && first_kept_s >= imu_t0 - reach_s) {
    imu_t1 = imu_t0;
    imu_t0 = first_kept_s;
  }
  if (last_kept_s > imu_back && last_kept_s <= imu_back + reach_s) imu_back = last_kept_s;
  st.begin = begin;
  st.end = end;
  st.first_kept_s = first_kept_s;
  st.last_kept_s = last_kept_s;
  st.front_held = imu_t0 != stamp(begin);
  st.back_held = imu_back != stamp(end - 1);
  {
    // The held series' rate (ResampleImuToStamps' and the note's).
    std::map<double, std::uint64_t> held = st.counts;
    std::uint64_t held_intervals = intervals;
    if (st.front_held) {
      ++held[stamp(begin) - imu_t0];
      ++held_intervals;
    }
    if (st.back_held) {
      ++held[imu_back - stamp(end - 1)];
      ++held_intervals;
    }
    st.held_rate_hz = MedianRateHz(held, held_intervals);
  }
  st.imu_front_s = imu_t0;
  st.imu_back_s = imu_back;
  if (!st.any_usable) {
    st.off_message = att_what + ": attitude for the IMU channel: no sample with a "
                     "finite time and a quaternion q of norm in (0.5, 2)";
    return "";
  }
  // The span both cover.
  st.lo_s = std::max(imu_t0 - (imu_t1 - imu_t0), st.ta_front_s - kMaxAttitudeGapS);
  st.hi_s = std::min(imu_back, st.ta_back_s + kMaxAttitudeGapS);
  if (first_kept_s >= st.lo_s && last_kept_s <= st.hi_s && kept >= 3) {
    return "the IMU channel is on";
  }
  return "";
}

double ImuChannelSummary::lo_s() const { return state_->lo_s; }
double ImuChannelSummary::hi_s() const { return state_->hi_s; }

void ImuChannelSummary::Notes(std::size_t kept, std::size_t below_lo, std::size_t above_hi,
                              std::vector<std::string>* notes) const {
  const State& st = *state_;
  const std::string what = st.contents.path + " " + SelectionFlags(st.velocity);
  const std::string imu_what = st.contents.path + " " + ImuSelectionFlags(*st.choice.imu);
  if (!st.edge_note.empty()) notes->push_back(st.edge_note);
  if (st.on) {
    // AttachImuChannel's note of a channel on.
    const Series& imu = *st.choice.imu;
    const bool ned = st.contents.format == LogFormat::kULog ||
                     st.contents.format == LogFormat::kDataFlash;
    const std::string imu_how = ImuSelectionFlags(imu) + " (" + imu.type + ", " +
                                FormatNumber(std::round(st.held_rate_hz * 10) / 10) +
                                " Hz, body frame " + imu.frame + ")";
    const std::string att_how =
        (st.choice.attitude_own ? std::string("the velocity's own orientation")
                                : SelectionFlags(st.attitude).substr(8)) +
        (ned ? ", NED rotated to ENU (world z up)" : ", world z up (REP 103)");
    notes->push_back(what + ": IMU channel on: " + imu_how +
                     (st.choice.imu_why.empty() ? "" : " [" + st.choice.imu_why + "]") +
                     "; attitude " + att_how);
    return;
  }
  std::string message = st.off_message;
  if (message.empty()) {
    // AttachImuChannel's `first` and `last` over the time-ordered stamps.
    const std::size_t first = std::min(below_lo, kept);
    const std::size_t last = std::max(first, kept - std::min(above_hi, kept));
    const std::string spans = FormatNumber(st.imu_front_s) + " .. " +
                              FormatNumber(st.imu_back_s) + " s) and the attitude (" +
                              FormatNumber(st.ta_front_s) + " .. " +
                              FormatNumber(st.ta_back_s) + " s)";
    if (last - first < 3) {
      message = what + ": the IMU (" + imu_what + ", " + spans +
                " cover fewer than 3 of the velocity samples";
    } else {
      message = "the IMU (" + imu_what + ", " + spans + " leave " +
                std::to_string(kept - (last - first)) +
                " velocity samples uncovered; name the IMU (--imu-topic) to analyse the "
                "covered span only";
    }
  }
  notes->push_back(what + ": IMU channel off: " + message);
}

void ImuChannelSummary::CheckImu(const Series& s) {
  State& st = *state_;
  const std::string imu_what = st.contents.path + " " + ImuSelectionFlags(*st.choice.imu);
  const std::size_t n = std::min({s.t_s.size(), s.f_mps2.size(), s.w_rps.size()});
  for (std::size_t i = 0; i < n; ++i) {
    const std::size_t j = st.check_j++;
    if (j < st.begin || j >= st.end) continue;
    const double t = s.t_s[i];
    const std::size_t jh = j - st.begin + (st.front_held ? 1 : 0);
    // The first non-finite value (the front's held copy comes first).
    for (int k = 0; k < 6 && st.non_finite.empty(); ++k) {
      const double value = k < 3 ? s.f_mps2[i][k] : s.w_rps[i][k - 3];
      if (std::isfinite(value)) continue;
      const bool copy = j == st.begin && st.front_held;
      st.non_finite = imu_what + ": IMU sample " + std::to_string(copy ? 0 : jh) + " (t = " +
                      FormatNumber(copy ? st.first_kept_s : t) + " s), " + kImuColumns[k] +
                      ": non-finite value '" + FormatNumber(value) + "'";
    }
    if (j > st.begin) {
      st.CheckGap(jh, t, st.check_prev_t_s);
    } else if (st.front_held) {
      st.CheckGap(jh, t, st.first_kept_s);
    }
    st.check_prev_t_s = t;
  }
}

void ImuChannelSummary::CheckAttitude(const Series& s) {
  State& st = *state_;
  const std::size_t n = std::min(s.t_s.size(), s.q.size());
  for (std::size_t i = 0; i < n; ++i) {
    // AttachImuChannel's `ta`: finite, of norm in (0.5, 2), after the one
    // before.
    const double t = s.t_s[i];
    const Quaternion& q = s.q[i];
    const double norm = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
    if (!std::isfinite(t) || !(norm > 0.5 && norm < 2.0)) continue;
    if (st.any_checked_usable && !(t > st.last_checked_usable_s)) continue;
    st.any_checked_usable = true;
    st.last_checked_usable_s = t;
    st.usable_t_s.push_back(t);
    if (st.usable_t_s.size() > kMaxEdgeSamples) {
      return st.Stop("too many attitude samples waiting");
    }
  }
}

namespace {

// The attitude gap around each pending kept stamp whose attitude samples
// around it are known (AttachImuChannel's lower_bound over `ta`); all of
// them when `done`.
void ResolveAttitudeGaps(bool done, const std::string& att_what, std::deque<double>* ta,
                         std::deque<double>* pending, std::string* failure) {
  while (!pending->empty()) {
    const double t = pending->front();
    while (ta->size() >= 2 && (*ta)[1] < t) ta->pop_front();
    if (ta->empty() || (ta->size() == 1 && ta->front() < t)) {
      if (!done) return;
    } else if (ta->front() < t && (*ta)[1] != t && failure->empty()) {
      const double gap = (*ta)[1] - (*ta)[0];
      if (gap > 2 * kMaxAttitudeGapS) {
        *failure = att_what + ": attitude gap of " + FormatNumber(gap) + " s (" +
                   FormatNumber((*ta)[0]) + " .. " + FormatNumber((*ta)[1]) +
                   " s) around the velocity sample at " + FormatNumber(t) +
                   " s; the IMU channel needs the attitude within " +
                   FormatNumber(kMaxAttitudeGapS) + " s";
      }
    }
    pending->pop_front();
  }
}

}  // namespace

void ImuChannelSummary::CheckKept(const VelocityStream& chunk) {
  State& st = *state_;
  for (std::size_t i = 0; i < chunk.size(); ++i) {
    const double t = chunk.t_s[i];
    if (st.any_kept_check) {
      ++st.kept_counts[t - st.last_kept_check_s];
      ++st.kept_intervals;
      if (st.kept_counts.size() > kMaxDistinctIntervals) {
        st.Stop("too many distinct velocity intervals");
      }
    }
    st.any_kept_check = true;
    st.last_kept_check_s = t;
    st.pending_t_s.push_back(t);
  }
  if (st.pending_t_s.size() > kMaxEdgeSamples) st.Stop("too many velocity samples waiting");
  ResolveAttitudeGaps(false, st.contents.path + " " + SelectionFlags(st.attitude),
                      &st.usable_t_s, &st.pending_t_s, &st.attitude_gap);
}

std::string ImuChannelSummary::FinishCheck() {
  State& st = *state_;
  if (!st.stop.empty()) return st.stop;
  const std::string imu_what = st.contents.path + " " + ImuSelectionFlags(*st.choice.imu);
  ResolveAttitudeGaps(true, st.contents.path + " " + SelectionFlags(st.attitude),
                      &st.usable_t_s, &st.pending_t_s, &st.attitude_gap);
  if (st.back_held) {
    // The interval to the back's held copy.
    st.CheckGap(st.end - st.begin + (st.front_held ? 1 : 0), st.last_kept_s, st.check_prev_t_s);
  }
  // ResampleImuToStamps' rate check, with the kept velocity's median rate.
  const double velocity_rate_hz = MedianRateHz(st.kept_counts, st.kept_intervals);
  std::string rate;
  if (st.held_rate_hz < velocity_rate_hz * (1.0 - 1e-6)) {
    rate = imu_what + ": IMU at " + FormatNumber(st.held_rate_hz) +
           " Hz is slower than the velocity at " + FormatNumber(velocity_rate_hz) +
           " Hz; the residual needs at least one IMU sample per velocity interval";
  }
  for (const std::string* failure : {&st.attitude_gap, &st.non_finite, &rate, &st.imu_gap}) {
    if (!failure->empty()) {
      st.off_message = *failure;
      return "";
    }
  }
  st.on = true;
  return "";
}

}  // namespace internal

}  // namespace lostplot::readers
