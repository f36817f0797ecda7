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

}  // namespace internal

}  // namespace lostplot::readers
