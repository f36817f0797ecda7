// Velocity selection: which series of a log is the velocity (the topic and
// instance asked for, or the default of DESIGN.md and issue 5), and its
// samples brought into the body frame (world-frame velocity rotated with the
// attitude of the same message or the nearest one of another topic, poses
// differentiated when asked), kept finite, in time order and within the
// physical range.
#include <algorithm>
#include <cmath>
#include <deque>
#include <functional>
#include <memory>
#include <set>
#include <numeric>

#include "byte_source.h"
#include "internal.h"
#include "lostplot/base/number_format.h"
#include "lostplot/detector/rotation.h"
#include "lostplot/readers/log_reader.h"

namespace lostplot::readers {

Quaternion Normalised(Quaternion q) {
  const double n = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
  if (n > 0.0) {
    for (double& c : q) c /= n;
  }
  return q;
}

Vector3 RotateWorldToBody(const Quaternion& q, const Vector3& v) {
  const Quaternion unit = Normalised(q);
  Vector3 v_body;
  lostplot::RotateWorldToBody(unit.data(), v.data(), v_body.data());
  return v_body;
}

Quaternion QuaternionFromEuler(double roll, double pitch, double yaw) {
  const double cr = std::cos(roll / 2), sr = std::sin(roll / 2);
  const double cp = std::cos(pitch / 2), sp = std::sin(pitch / 2);
  const double cy = std::cos(yaw / 2), sy = std::sin(yaw / 2);
  return {cr * cp * cy + sr * sp * sy, sr * cp * cy - cr * sp * sy,
          cr * sp * cy + sr * cp * sy, cr * cp * sy - sr * sp * cy};
}

std::string SelectionFlags(const Series& s) {
  std::string flags = "--topic " + s.topic;
  if (s.instance >= 0) flags += " --instance " + std::to_string(s.instance);
  return flags;
}

namespace {

bool IsVelocity(const Series& s) {
  return s.kind == SeriesKind::kVelocityBody || s.kind == SeriesKind::kVelocityWorld;
}
bool HasPoses(const Series& s) { return !s.p_m.empty() || s.kind == SeriesKind::kPose; }

std::string ListSeries(const std::vector<const Series*>& list) {
  std::string out;
  for (const Series* s : list) {
    out += "\n  " + SelectionFlags(*s) + "   (" + s->type + ", " +
           std::to_string(s->count) + " messages)";
  }
  return out;
}

std::string AllTopics(const LogContents& c) {
  std::vector<const Series*> all;
  for (const Series& s : c.series) all.push_back(&s);
  return all.empty() ? std::string(" (none)") : ListSeries(all);
}

// The default series of a flight-controller log: `names` in order of
// preference, primary instance (0) first.
const Series* FlightDefault(const LogContents& c, std::initializer_list<const char*> names) {
  for (const char* name : names) {
    const Series* best = nullptr;
    for (const Series& s : c.series) {
      if (s.topic != name || !IsVelocity(s) || s.t_s.empty()) continue;
      if (best == nullptr || (s.instance >= 0 && s.instance < best->instance)) best = &s;
    }
    if (best != nullptr) return best;
  }
  return nullptr;
}

}  // namespace

namespace internal {

Status ChooseSeries(const LogContents& c, const ReadOptions& o,
                    const Series** chosen, std::string* why) {
  const std::string& path = c.path;
  if (!o.topic.empty()) {
    std::vector<const Series*> matches;
    for (const Series& s : c.series) {
      if (s.topic == o.topic) matches.push_back(&s);
    }
    if (matches.empty()) {
      return Status::Invalid(path + ": no topic '" + o.topic +
                             "'; the log holds:" + AllTopics(c));
    }
    const Series* pick = nullptr;
    if (o.instance >= 0) {
      for (const Series* s : matches) {
        if (s->instance == o.instance) pick = s;
      }
      if (pick == nullptr) {
        return Status::Invalid(path + ": topic '" + o.topic + "' has no instance " +
                               std::to_string(o.instance) + "; it has:" +
                               ListSeries(matches));
      }
    } else if (matches.size() == 1) {
      pick = matches[0];
    } else {
      for (const Series* s : matches) {
        if (s->instance == 0) pick = s;
      }
      if (pick == nullptr) {
        return Status::Invalid(path + ": topic '" + o.topic +
                               "' has several instances; choose one:" +
                               ListSeries(matches));
      }
      *why = "primary instance 0 of " + std::to_string(matches.size());
    }
    *chosen = pick;
  } else if (o.from_poses) {
    std::vector<const Series*> poses;
    for (const Series& s : c.series) {
      if (HasPoses(s) && s.count > 0) poses.push_back(&s);
    }
    if (poses.size() != 1) {
      return Status::Invalid(path + (poses.empty()
                                         ? ": --from-poses, but no topic holds poses; "
                                           "the log holds:" + AllTopics(c)
                                         : ": --from-poses: several topics hold poses; "
                                           "choose one:" + ListSeries(poses)));
    }
    *chosen = poses[0];
    *why = "the only topic with poses";
  } else {
    const Series* pick = nullptr;
    if (c.format == LogFormat::kULog) {
      pick = FlightDefault(c, {"vehicle_odometry", "vehicle_local_position"});
      *why = "PX4 default: vehicle_odometry, else vehicle_local_position, primary instance";
    } else if (c.format == LogFormat::kDataFlash) {
      pick = FlightDefault(c, {"XKF1", "NKF1"});
      *why = "ArduPilot default: XKF1 (EKF3) of the primary core";
    }
    if (pick == nullptr) {
      std::vector<const Series*> velocity, poses;
      for (const Series& s : c.series) {
        if (IsVelocity(s) && s.count > 0) velocity.push_back(&s);
        if (s.kind == SeriesKind::kPose && s.count > 0) poses.push_back(&s);
      }
      if (velocity.size() == 1) {
        pick = velocity[0];
        *why = "the only topic with velocity";
      } else if (velocity.size() > 1) {
        return Status::Invalid(path + ": " + std::to_string(velocity.size()) +
                               " topics hold velocity; choose one:" +
                               ListSeries(velocity));
      } else if (!poses.empty()) {
        return Status::Invalid(
            path + ": no topic holds velocity, only poses:" + ListSeries(poses) +
            "\nlostplot does not differentiate poses unless asked: add "
            "--from-poses (and --topic when there are several)");
      } else {
        // The input lacks what is needed (a truncated log, a log without an
        // estimator): an input error, not a command-line one.
        return Status::Input(path + ": no topic holds velocity or poses "
                             "that lostplot reads" +
                             (c.notes.empty() ? std::string() : " (" + c.notes.front() + ")") +
                             "; the log holds:" + AllTopics(c));
      }
    }
    *chosen = pick;
  }
  const Series& s = **chosen;
  if (o.from_poses) {
    if (!HasPoses(s)) {
      return Status::Invalid(path + ": --from-poses, but topic '" + s.topic +
                             "' (" + s.type + ") holds no poses");
    }
  } else if (s.kind == SeriesKind::kPose) {
    return Status::Invalid(path + ": topic '" + s.topic + "' (" + s.type +
                           ") holds poses only, no velocity; add --from-poses "
                           "to differentiate them");
  } else if (!IsVelocity(s)) {
    return Status::Invalid(
        path + ": topic '" + s.topic + "' is of type " + s.type +
        ", which holds no velocity lostplot reads; expected nav_msgs/Odometry, "
        "geometry_msgs/TwistStamped, PX4 vehicle_odometry or "
        "vehicle_local_position, ArduPilot XKF1 (or a pose type with "
        "--from-poses)");
  }
  if (s.count == 0) {
    return Status::Input(path + ": topic '" + s.topic + "' (" + s.type +
                         ") has no messages");
  }
  return Status::Ok();
}

}  // namespace internal

namespace {

// World velocity is rotated only with an attitude sample at most this far
// away in time, s; samples further from any attitude are dropped.
constexpr double kMaxAttitudeOffsetS = 0.2;

// Indices of `t` sorted by time (stable).
std::vector<std::size_t> TimeOrder(const std::vector<double>& t) {
  std::vector<std::size_t> order(t.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(),
                   [&](std::size_t a, std::size_t b) { return t[a] < t[b]; });
  return order;
}

}  // namespace

namespace {

// The samples of `s` (poses with orientation, in time `order`) as velocity:
// central differences of the world position, rotated into the body frame
// with the orientation of the same pose; the two end poses give no sample.
// Appends to `t` and `v`; `how` says what was done.
void VelocityFromPoses(const Series& s, const std::vector<std::size_t>& order,
                       std::vector<double>* t, std::vector<Vector3>* v, std::string* how) {
  const std::size_t n = s.t_s.size();
  for (std::size_t k = 1; k + 1 < n; ++k) {
    const std::size_t a = order[k - 1], i = order[k], b = order[k + 1];
    const double dt = s.t_s[b] - s.t_s[a];
    if (!(dt > 0.0)) continue;
    const Vector3 vw{(s.p_m[b][0] - s.p_m[a][0]) / dt,
                     (s.p_m[b][1] - s.p_m[a][1]) / dt,
                     (s.p_m[b][2] - s.p_m[a][2]) / dt};
    t->push_back(s.t_s[i]);
    v->push_back(RotateWorldToBody(s.q[i], vw));
  }
  *how = "velocity differentiated from the poses (central differences) and "
         "rotated into the body frame with their orientation";
}

// The attitude series that rotates the world-frame velocity of `s` when it
// carries no orientation of its own: its attitude topic of the same
// instance, else of the primary one; null when there is none.
const Series* AttitudeFor(const LogContents& c, const Series& s) {
  const Series* attitude = nullptr;
  if (s.kind == SeriesKind::kVelocityWorld && s.q.size() != s.t_s.size() &&
      !s.attitude_topic.empty()) {
    attitude = c.Find(s.attitude_topic, s.instance >= 0 ? s.instance : -1);
    if (attitude == nullptr || attitude->q.empty()) attitude = c.Find(s.attitude_topic, 0);
    if (attitude == nullptr) attitude = c.Find(s.attitude_topic, -1);
    if (attitude != nullptr && (attitude->q.empty() || attitude->q.size() != attitude->t_s.size()))
      attitude = nullptr;
  }
  return attitude;
}

void DescribeBodyVelocity(const ReadOptions& o, const Series& s, bool own_q,
                          const Series* attitude, double max_offset_s,
                          std::size_t no_attitude, const std::string& what,
                          std::string* how, std::vector<std::string>* notes);

// The velocity samples of `s` (in time `order`) in the body frame: body
// velocity as it is, world velocity rotated with the attitude of the same
// message or of `attitude` at the nearest time (samples without one within
// kMaxAttitudeOffsetS dropped), or accepted in the world frame when asked.
// Appends to `t` and `v` and to `notes`; `how` says what was done. `what`
// names the file and series in messages.
Status BodyVelocity(const ReadOptions& o, const Series& s, const Series* attitude,
                    const std::vector<std::size_t>& order, const std::string& what,
                    std::vector<double>* t, std::vector<Vector3>* v, std::string* how,
                    std::vector<std::string>* notes) {
  const std::size_t n = s.t_s.size();
  std::vector<std::size_t> att_order;
  if (attitude != nullptr) att_order = TimeOrder(attitude->t_s);
  double max_offset_s = 0.0;
  std::size_t no_attitude = 0;
  for (std::size_t k = 0; k < n; ++k) {
    const std::size_t i = order[k];
    Vector3 vi = s.v_mps[i];
    if (s.kind == SeriesKind::kVelocityWorld) {
      if (s.q.size() == n) {
        vi = RotateWorldToBody(s.q[i], vi);
      } else if (attitude != nullptr) {
        // Nearest attitude sample in time.
        const auto& ta = attitude->t_s;
        auto it = std::lower_bound(att_order.begin(), att_order.end(), s.t_s[i],
                                   [&](std::size_t j, double x) { return ta[j] < x; });
        std::size_t j;
        if (it == att_order.end()) {
          j = att_order.back();
        } else if (it == att_order.begin()) {
          j = *it;
        } else {
          const std::size_t hi = *it, lo = *(it - 1);
          j = (ta[hi] - s.t_s[i]) < (s.t_s[i] - ta[lo]) ? hi : lo;
        }
        const double offset_s = std::fabs(ta[j] - s.t_s[i]);
        if (offset_s > kMaxAttitudeOffsetS) {
          ++no_attitude;
          continue;
        }
        max_offset_s = std::max(max_offset_s, offset_s);
        vi = RotateWorldToBody(attitude->q[j], vi);
      } else if (!o.accept_world_frame) {
        return Status::Input(
            what + ": " + s.frame + " world-frame velocity and no attitude in the "
            "log" + (s.attitude_topic.empty() ? "" : " (looked for '" + s.attitude_topic + "')") +
            " to rotate it into the body frame; pass --frame world to accept "
            "world-frame velocity");
      }
    }
    t->push_back(s.t_s[i]);
    v->push_back(vi);
  }
  DescribeBodyVelocity(o, s, s.q.size() == n, attitude, max_offset_s, no_attitude, what, how,
                       notes);
  return Status::Ok();
}

// The notes and description (`how`) of BodyVelocity: `own_q` when every
// sample of `s` carries its orientation, `attitude` the series that rotated
// it (samples at most `max_offset_s` from their attitude, `no_attitude`
// dropped).
void DescribeBodyVelocity(const ReadOptions& o, const Series& s, bool own_q,
                          const Series* attitude, double max_offset_s,
                          std::size_t no_attitude, const std::string& what,
                          std::string* how, std::vector<std::string>* notes) {
  if (no_attitude > 0) {
    notes->push_back(what + ": " + std::to_string(no_attitude) +
                     " samples dropped: no attitude within " +
                     FormatNumber(kMaxAttitudeOffsetS) + " s of them");
  }
  if (s.kind == SeriesKind::kVelocityBody) {
    *how = "body-frame velocity" + (s.frame.empty() ? std::string() : " (frame " + s.frame + ")") +
           (s.note.empty() ? "" : "; " + s.note);
    if (s.type.find("TwistStamped") != std::string::npos ||
        s.type.find("TwistWithCovarianceStamped") != std::string::npos) {
      *how += "; the twist is taken as expressed in its header.frame_id, "
              "assumed to be the body";
    }
  } else if (own_q) {
    *how = s.frame + " velocity rotated into the body frame with the attitude of "
           "the same message";
  } else if (attitude != nullptr) {
    *how = s.frame + " velocity rotated into the body frame with " +
           SelectionFlags(*attitude).substr(8) + " at the nearest time (at most " +
           FormatNumber(std::round(max_offset_s * 1e4) / 10) + " ms apart)";
  } else {
    *how = "WORLD-FRAME (" + s.frame + ") velocity, not body frame: accepted "
           "with --frame world";
    notes->push_back(what + ": " + *how + "; the detector is calibrated for "
                     "body-frame velocity");
  }
  if (o.accept_world_frame && (s.kind == SeriesKind::kVelocityBody || own_q ||
                               attitude != nullptr)) {
    notes->push_back(what + ": --frame world ignored: the log has the attitude "
                     "to give body-frame velocity");
  }
}

// The physical range (ReadOptions::limits) of the finite sample `i` (time
// `t`, velocity `v`): a diverged estimator's absurd numbers are an input
// error, as in the stream CSV.
Status CheckRange(double t, const Vector3& v, std::size_t i, const InputLimits& limits,
                  const std::string& what) {
  if (!(std::fabs(t) <= limits.max_time_s)) {
    return Status::Input(what + ": sample " + std::to_string(i) + ": time " +
                         ShortNumber(t) + " s is outside the physical range [-" +
                         ShortNumber(limits.max_time_s) + ", " +
                         ShortNumber(limits.max_time_s) + "] s");
  }
  for (int a = 0; a < 3; ++a) {
    if (!(std::fabs(v[a]) <= limits.max_speed_mps)) {
      return Status::Input(what + ": sample " + std::to_string(i) + " (t = " +
                           ShortNumber(t) + " s): v" + "xyz"[a] + " = " +
                           ShortNumber(v[a]) + " m/s is outside the physical "
                           "range [-" + ShortNumber(limits.max_speed_mps) + ", " +
                           ShortNumber(limits.max_speed_mps) + "] m/s (--max-speed)");
    }
  }
  return Status::Ok();
}

void NoteDroppedSamples(const std::string& what, std::size_t repeated,
                        std::size_t non_finite, std::vector<std::string>* notes);

// Fills `stream` with the samples of `t`, `v` that are finite and strictly
// later than the one before; a sample outside `limits` is an error naming it.
// Adds to `notes` how many were dropped.
Status KeepValidSamples(const std::vector<double>& t, const std::vector<Vector3>& v,
                        const InputLimits& limits, const std::string& what,
                        VelocityStream* stream, std::vector<std::string>* notes) {
  stream->source = what;
  stream->t_s.clear();
  stream->vx_mps.clear();
  stream->vy_mps.clear();
  stream->vz_mps.clear();
  // Reserved once (a long log's columns would otherwise grow by doubling).
  for (auto* column : {&stream->t_s, &stream->vx_mps, &stream->vy_mps, &stream->vz_mps}) {
    column->reserve(t.size());
  }
  std::size_t repeated = 0, non_finite = 0;
  for (std::size_t i = 0; i < t.size(); ++i) {
    if (!std::isfinite(t[i]) || !std::isfinite(v[i][0]) || !std::isfinite(v[i][1]) ||
        !std::isfinite(v[i][2])) {
      ++non_finite;
      continue;
    }
    LOSTPLOT_RETURN_IF_ERROR(CheckRange(t[i], v[i], i, limits, what));
    if (!stream->t_s.empty() && !(t[i] > stream->t_s.back())) {
      ++repeated;
      continue;
    }
    stream->Append(t[i], v[i][0], v[i][1], v[i][2]);
  }
  NoteDroppedSamples(what, repeated, non_finite, notes);
  return Status::Ok();
}

// The notes of KeepValidSamples: how many samples were dropped.
void NoteDroppedSamples(const std::string& what, std::size_t repeated,
                        std::size_t non_finite, std::vector<std::string>* notes) {
  if (repeated > 0) {
    notes->push_back(what + ": " + std::to_string(repeated) +
                     " samples with a repeated timestamp dropped");
  }
  if (non_finite > 0) {
    notes->push_back(what + ": " + std::to_string(non_finite) +
                     " samples with non-finite time or velocity dropped");
  }
}

// The first note of the selection: what was read, how many samples, how.
std::string SummaryNote(const std::string& what, std::size_t samples, const std::string& how,
                        const std::string& why) {
  return what + ": " + std::to_string(samples) + " samples; " + how +
         (why.empty() ? "" : " [" + why + "]");
}

}  // namespace

Status SelectVelocity(const LogContents& c, const ReadOptions& o,
                      VelocityStream* stream, std::vector<std::string>* notes) {
  const Series* chosen = nullptr;
  std::string why;
  Status status = internal::ChooseSeries(c, o, &chosen, &why);
  if (!status.ok()) return status;
  const Series& s = *chosen;
  const std::string what = c.path + " " + SelectionFlags(s);
  const std::size_t n = s.t_s.size();
  if (n == 0) {
    std::string first;
    for (const std::string& note : c.notes) {
      if (note.find("could not be decoded") != std::string::npos ||
          note.find("shorter than their fields") != std::string::npos ||
          note.find("unknown velocity_frame") != std::string::npos) {
        first = "; " + note;
      }
    }
    return Status::Input(c.path + ": topic '" + s.topic + "' has " +
                         std::to_string(s.count) +
                         " messages but none could be decoded as " + s.type + first);
  }
  // The samples in the body frame, in time order.
  std::vector<double> t;
  std::vector<Vector3> v;
  t.reserve(n);
  v.reserve(n);
  std::string how;
  const std::vector<std::size_t> order = TimeOrder(s.t_s);
  if (o.from_poses) {
    if (s.p_m.size() != n || s.q.size() != n || n < 3) {
      return Status::Input(what + ": --from-poses needs at least 3 poses with "
                           "orientation; found " + std::to_string(s.p_m.size()));
    }
    VelocityFromPoses(s, order, &t, &v, &how);
  } else {
    if (s.v_mps.size() != n) {
      return Status::Input(what + ": internal: " + std::to_string(s.v_mps.size()) +
                           " velocities for " + std::to_string(n) + " times");
    }
    status = BodyVelocity(o, s, AttitudeFor(c, s), order, what, &t, &v, &how, notes);
    if (!status.ok()) return status;
  }
  // Keep strictly increasing, finite samples.
  status = KeepValidSamples(t, v, o.limits, what, stream, notes);
  if (!status.ok()) return status;
  if (stream->size() == 0) {
    return Status::Input(what + ": no finite samples left");
  }
  stream->comments.push_back(" source: " + what + " (" + s.type + ")");
  stream->comments.push_back(" " + how);
  status = internal::AttachImuChannel(c, o, s, stream, notes);
  if (!status.ok()) return status;
  notes->insert(notes->begin(), SummaryNote(what, stream->size(), how, why));
  return Status::Ok();
}

namespace {

// SelectVelocity of one chosen series as its samples come in chunks from
// pass 2 (StreamVelocity): the time order checked (not sorted), the nearest
// attitude found by a merge of the two series in time order, the samples
// checked and handed on in chunks. What it cannot do as SelectVelocity
// does sets `whole_reason` and stops it.
class VelocityStreamer {
 public:
  VelocityStreamer(const ReadOptions& o, const Series& s, const Series* attitude,
                   std::string what, std::size_t chunk_samples, const VelocityChunkSink& sink)
      : o_(o), s_(s), attitude_(attitude), own_q_(s.kind == SeriesKind::kVelocityWorld &&
                                                  s.q.size() == s.t_s.size()),
        what_(std::move(what)), chunk_samples_(std::max<std::size_t>(1, chunk_samples)),
        sink_(sink) {
    chunk_.source = what_;
  }

  // Whether `series` (of pass 2) is the velocity or the attitude that
  // rotates it.
  bool Wants(const Series& series) const {
    return IsVelocity(series) ||
           (attitude_ != nullptr && series.topic == attitude_->topic &&
            series.instance == attitude_->instance);
  }

  // Takes the samples of `series` (the velocity or its attitude).
  void Take(const Series& series) {
    if (!whole_reason_.empty()) return;
    if (IsVelocity(series)) {
      TakeVelocity(series);
    } else {
      TakeAttitude(series);
    }
    Resolve(false);
  }

  // After the last sample: resolves what is pending and hands on the last
  // chunk.
  void Finish() {
    if (!whole_reason_.empty()) return;
    attitude_done_ = true;
    Resolve(true);
    if (chunk_.size() > 0) Deliver();
    if (kept_ == 0 && whole_reason_.empty()) whole_reason_ = "no finite samples";
  }

  const std::string& whole_reason() const { return whole_reason_; }
  const Status& sink_status() const { return sink_status_; }

  // The notes and description of the selection (as SelectVelocity's).
  void Describe(std::string* how, std::vector<std::string>* notes) const {
    DescribeBodyVelocity(o_, s_, own_q_, attitude_, max_offset_s_, no_attitude_, what_, how,
                         notes);
    NoteDroppedSamples(what_, repeated_, non_finite_, notes);
  }
  std::size_t kept() const { return kept_; }

 private:
  struct Pending {
    double t;
    Vector3 v;
  };

  void Stop(const std::string& reason) {
    if (whole_reason_.empty()) whole_reason_ = reason;
  }

  bool IsVelocity(const Series& series) const {
    return series.topic == s_.topic && series.instance == s_.instance;
  }

  void TakeVelocity(const Series& series) {
    const std::size_t n = series.t_s.size();
    if (series.v_mps.size() != n) return Stop("velocity columns of unequal length");
    const bool q_here = series.q.size() == n;
    if (s_.kind == SeriesKind::kVelocityWorld && q_here != own_q_ && !series.q.empty()) {
      return Stop("orientation on some velocity messages only");
    }
    if (s_.kind == SeriesKind::kVelocityWorld && own_q_ && !q_here) {
      return Stop("orientation on some velocity messages only");
    }
    for (std::size_t i = 0; i < n; ++i) {
      const double t = series.t_s[i];
      // The whole path sorts by time (stably): in order, that is no change.
      if (std::isnan(t) || (any_velocity_ && t < last_velocity_t_)) {
        return Stop("velocity stamps out of time order");
      }
      any_velocity_ = true;
      last_velocity_t_ = t;
      Vector3 v = series.v_mps[i];
      if (own_q_) v = RotateWorldToBody(series.q[i], v);
      pending_.push_back({t, v});
    }
  }

  void TakeAttitude(const Series& series) {
    const std::size_t n = series.t_s.size();
    if (series.q.size() != n) return Stop("attitude columns of unequal length");
    for (std::size_t i = 0; i < n; ++i) {
      const double t = series.t_s[i];
      if (std::isnan(t) || (!att_t_.empty() && t < att_t_.back())) {
        return Stop("attitude stamps out of time order");
      }
      att_t_.push_back(t);
      att_q_.push_back(series.q[i]);
    }
  }

  // Handles the pending velocity samples whose nearest attitude is known
  // (an attitude sample at or after them, or the attitude's end).
  void Resolve(bool end) {
    const bool rotate = s_.kind == SeriesKind::kVelocityWorld && !own_q_ && attitude_ != nullptr;
    while (!pending_.empty() && whole_reason_.empty()) {
      const Pending p = pending_.front();
      Vector3 v = p.v;
      if (rotate) {
        // The first attitude at or after p.t (lower_bound), keeping the
        // one before it.
        while (att_t_.size() >= 2 && att_t_[1] < p.t) {
          att_t_.pop_front();
          att_q_.pop_front();
        }
        const bool found_after = !att_t_.empty() && (att_t_.front() >= p.t ||
                                                     (att_t_.size() >= 2 && att_t_[1] >= p.t));
        if (!found_after && !(end || attitude_done_)) return;
        if (att_t_.empty()) return Stop("no attitude sample");
        std::size_t j;
        if (att_t_.front() >= p.t) {
          j = 0;  // The attitude's first sample (lower_bound at its begin).
        } else if (att_t_.size() >= 2) {
          j = (att_t_[1] - p.t) < (p.t - att_t_[0]) ? 1 : 0;
        } else {
          j = 0;  // Past the attitude's last sample: its last.
        }
        const double offset_s = std::fabs(att_t_[j] - p.t);
        pending_.pop_front();
        if (offset_s > kMaxAttitudeOffsetS) {
          ++no_attitude_;
          continue;
        }
        max_offset_s_ = std::max(max_offset_s_, offset_s);
        v = RotateWorldToBody(att_q_[j], v);
      } else {
        pending_.pop_front();
        if (s_.kind == SeriesKind::kVelocityWorld && !own_q_ && !o_.accept_world_frame) {
          return Stop("world-frame velocity without attitude");
        }
      }
      Keep(p.t, v);
    }
  }

  // KeepValidSamples for one sample (index `index_` in the time-ordered,
  // rotated samples).
  void Keep(double t, const Vector3& v) {
    const std::size_t i = index_++;
    if (!std::isfinite(t) || !std::isfinite(v[0]) || !std::isfinite(v[1]) ||
        !std::isfinite(v[2])) {
      ++non_finite_;
      return;
    }
    if (!CheckRange(t, v, i, o_.limits, what_).ok()) return Stop("a sample out of range");
    if (kept_ > 0 && !(t > last_kept_t_)) {
      ++repeated_;
      return;
    }
    ++kept_;
    last_kept_t_ = t;
    chunk_.Append(t, v[0], v[1], v[2]);
    // The first chunk holds at least two samples (for its median rate).
    if (chunk_.size() >= (delivered_ == 0 ? std::max<std::size_t>(2, chunk_samples_)
                                          : chunk_samples_)) {
      Deliver();
    }
  }

  void Deliver() {
    if (sink_status_.ok()) sink_status_ = sink_(chunk_);
    ++delivered_;
    chunk_.t_s.clear();
    chunk_.vx_mps.clear();
    chunk_.vy_mps.clear();
    chunk_.vz_mps.clear();
  }

  const ReadOptions& o_;
  const Series& s_;
  const Series* attitude_;
  const bool own_q_;
  const std::string what_;
  const std::size_t chunk_samples_;
  const VelocityChunkSink& sink_;
  std::deque<Pending> pending_;
  std::deque<double> att_t_;
  std::deque<Quaternion> att_q_;
  bool any_velocity_ = false, attitude_done_ = false;
  double last_velocity_t_ = 0.0, last_kept_t_ = 0.0, max_offset_s_ = 0.0;
  std::size_t index_ = 0, kept_ = 0, delivered_ = 0;
  std::size_t no_attitude_ = 0, repeated_ = 0, non_finite_ = 0;
  VelocityStream chunk_;
  Status sink_status_;
  std::string whole_reason_;
};

}  // namespace

namespace {

// Empties the sample columns of `s` (a series of a later pass, handed on).
void ClearSamples(Series* s) {
  s->t_s.clear();
  s->v_mps.clear();
  s->q.clear();
  s->p_m.clear();
  s->f_mps2.clear();
  s->w_rps.clear();
}

// A later pass over `input` (after ParseFirstPass opened `source`) keeping
// every sample of the series in `keep` only, handed to `take` in chunks of
// `drain_samples` while the file is read and then what is left at its end,
// the series `velocity` last; the columns are emptied as they are handed
// on. `contents` gets the pass's notes.
Status HandOnPass(const LogInput& input, const ReadOptions& options, internal::ByteSource* source,
                  const std::set<std::pair<std::string, int>>& keep, const Series& velocity,
                  std::size_t drain_samples, const std::function<void(const Series&)>& take,
                  LogContents* contents) {
  internal::SampleFilter filter;
  filter.first_only = true;
  filter.keep_all = keep;
  filter.drain_samples = std::max<std::size_t>(1, drain_samples);
  filter.drain = [&](Series* s) {
    take(*s);
    ClearSamples(s);
  };
  LOSTPLOT_RETURN_IF_ERROR(internal::ParseSecondPass(input, options, filter, source, contents));
  for (bool last : {false, true}) {
    for (Series& s : contents->series) {
      const bool is_velocity = s.topic == velocity.topic && s.instance == velocity.instance;
      if (keep.count({s.topic, s.instance}) && is_velocity == last) {
        take(s);
        ClearSamples(&s);
      }
    }
  }
  return Status::Ok();
}

}  // namespace

Status StreamVelocity(const LogInput& input, const ReadOptions& options,
                      std::size_t chunk_samples, const VelocityChunkSink& sink,
                      std::vector<std::string>* notes, std::string* whole_reason) {
  return StreamVelocity(input, options, chunk_samples, true, sink, notes, whole_reason);
}

Status StreamVelocity(const LogInput& input, const ReadOptions& options,
                      std::size_t chunk_samples, bool imu_columns_used,
                      const VelocityChunkSink& sink, std::vector<std::string>* notes,
                      std::string* whole_reason) {
  whole_reason->clear();
  if (!internal::ReadsForSelectionInBlocks(input)) {
    *whole_reason = "not a ULog, DataFlash, ROS 1 bag or MCAP regular file";
    return Status::Ok();
  }
  if (options.from_poses) {
    *whole_reason = "--from-poses";
    return Status::Ok();
  }
  // Pass 1 decides everything that needs the whole log: the series, its
  // attitude, whether the IMU channel is off.
  std::unique_ptr<internal::ByteSource> source;
  LogContents first;
  Status status = internal::ParseFirstPass(input, options, &source, &first);
  const Series* chosen = nullptr;
  std::string why;
  if (status.ok()) status = internal::ChooseSeries(first, options, &chosen, &why);
  if (!status.ok()) {
    *whole_reason = "the selection fails";
    return Status::Ok();
  }
  ImuChoice choice;
  if (!SelectImu(first, options, *chosen, &choice).ok() || choice.explicit_choice) {
    *whole_reason = choice.off_reason.empty() ? "the IMU channel is on" : "the IMU choice fails";
    return Status::Ok();
  }
  if (chosen->t_s.empty()) {
    *whole_reason = "no decoded velocity";
    return Status::Ok();
  }
  const Series* attitude = AttitudeFor(first, *chosen);
  const std::string what = first.path + " " + SelectionFlags(*chosen);
  std::set<std::pair<std::string, int>> keep = {{chosen->topic, chosen->instance}};
  if (attitude != nullptr) keep.insert({attitude->topic, attitude->instance});
  // With an IMU and an attitude beside the velocity (the default channel
  // may be on), pass 2 summarises the IMU's and the attitude's stamps and
  // finds the kept velocity's ends (the selection run, its samples not
  // kept): enough to tell whether the channel goes off before it needs
  // the attitude at each stamp, and why (ImuChannelSummary). A channel
  // that may be on takes the whole path, but for a reader that does not
  // use its columns (the last pass then checks every interval).
  std::unique_ptr<internal::ImuChannelSummary> imu;
  bool checked = false;
  if (choice.off_reason.empty()) {
    imu = std::make_unique<internal::ImuChannelSummary>(first, *chosen, choice);
    double first_kept_s = 0.0, last_kept_s = 0.0;
    bool any_kept = false;
    const VelocityChunkSink ends = [&](const VelocityStream& chunk) {
      if (!any_kept) first_kept_s = chunk.t_s.front();
      any_kept = true;
      last_kept_s = chunk.t_s.back();
      return Status::Ok();
    };
    VelocityStreamer ends_streamer(options, *chosen, attitude, what, chunk_samples, ends);
    std::set<std::pair<std::string, int>> summary_keep = keep;
    summary_keep.insert({choice.imu->topic, choice.imu->instance});
    if (choice.attitude_series != nullptr) {
      summary_keep.insert({choice.attitude_series->topic, choice.attitude_series->instance});
    }
    LogContents summary_contents;
    status = HandOnPass(
        input, options, source.get(), summary_keep, *chosen, chunk_samples,
        [&](const Series& s) {
          if (ends_streamer.Wants(s)) ends_streamer.Take(s);
          if (imu->IsImu(s)) imu->TakeImu(s);
          if (imu->IsAttitude(s)) imu->TakeAttitude(s);
        },
        &summary_contents);
    if (!status.ok()) {
      *whole_reason = "the second pass fails";
      return Status::Ok();
    }
    ends_streamer.Finish();
    if (!ends_streamer.whole_reason().empty()) {
      *whole_reason = ends_streamer.whole_reason();
      return Status::Ok();
    }
    const std::string reason = imu->Decide(first_kept_s, last_kept_s, ends_streamer.kept());
    // A channel on, for a reader that does not use its columns: the last
    // pass checks every interval too (ImuChannelSummary::CheckImu...).
    checked = reason == "the IMU channel is on" && !imu_columns_used;
    if (!reason.empty() && !checked) {
      *whole_reason = reason;
      return Status::Ok();
    }
    if (checked) keep = summary_keep;
  }
  // The last pass: the velocity and its attitude only, handed on in
  // chunks (counted against the span the IMU channel covers).
  std::size_t below_lo = 0, above_hi = 0;
  const VelocityChunkSink counted = [&](const VelocityStream& chunk) {
    for (std::size_t i = 0; imu != nullptr && i < chunk.size(); ++i) {
      below_lo += chunk.t_s[i] < imu->lo_s();
      above_hi += chunk.t_s[i] > imu->hi_s();
    }
    if (checked) imu->CheckKept(chunk);
    return sink(chunk);
  };
  VelocityStreamer streamer(options, *chosen, attitude, what, chunk_samples, counted);
  LogContents contents;
  status = HandOnPass(input, options, source.get(), keep, *chosen, chunk_samples,
                      [&](const Series& s) {
                        if (streamer.Wants(s)) streamer.Take(s);
                        if (checked && imu->IsImu(s)) imu->CheckImu(s);
                        if (checked && imu->IsAttitude(s)) imu->CheckAttitude(s);
                      },
                      &contents);
  if (!status.ok()) {
    *whole_reason = "the second pass fails";
    return Status::Ok();
  }
  streamer.Finish();
  if (!streamer.whole_reason().empty()) {
    *whole_reason = streamer.whole_reason();
    return Status::Ok();
  }
  if (checked) {
    const std::string reason = imu->FinishCheck();
    if (!reason.empty()) {
      *whole_reason = reason;
      return Status::Ok();
    }
  }
  std::vector<std::string> selection;
  std::string how;
  streamer.Describe(&how, &selection);
  if (imu != nullptr) {
    imu->Notes(streamer.kept(), below_lo, above_hi, &selection);
  } else {
    VelocityStream unused;
    status = internal::AttachImuChannel(first, options, *chosen, &unused, &selection);
    if (!status.ok()) {
      *whole_reason = "the IMU choice fails";
      return Status::Ok();
    }
  }
  notes->push_back(SummaryNote(what, streamer.kept(), how, why));
  notes->insert(notes->end(), contents.notes.begin(), contents.notes.end());
  notes->insert(notes->end(), selection.begin(), selection.end());
  return streamer.sink_status();
}

Status ReadVelocity(const std::string& path, const ReadOptions& options,
                    VelocityStream* stream, std::vector<std::string>* notes) {
  LogInput input;
  LOSTPLOT_RETURN_IF_ERROR(OpenLogInput(path, &input));
  return ReadVelocity(input, options, stream, notes);
}

Status ReadVelocity(const LogInput& input, const ReadOptions& options,
                    VelocityStream* stream, std::vector<std::string>* notes) {
  const std::string& path = input.path;
  if (input.format == LogFormat::kStreamCsv) {
    if (!options.topic.empty() || options.instance >= 0 || options.from_poses ||
        !options.imu_topic.empty() || options.imu_instance >= 0 ||
        !options.attitude_topic.empty()) {
      return Status::Invalid(path + ": a velocity-stream CSV has one source; "
                             "--topic, --instance, --from-poses, --imu-topic, "
                             "--imu-instance and --attitude-topic do not apply");
    }
    return input.buffered ? ParseStreamCsv(input.data, path, stream, options.limits)
                          : ReadStreamCsv(path, stream, options.limits);
  }
  LogContents contents;
  Status status = internal::ReadLogForSelection(input, options, &contents);
  if (!status.ok()) return status;
  notes->insert(notes->end(), contents.notes.begin(), contents.notes.end());
  return SelectVelocity(contents, options, stream, notes);
}

}  // namespace lostplot::readers
