// Velocity selection: which series of a log is the velocity (the topic and
// instance asked for, or the default of DESIGN.md and issue 5), and its
// samples brought into the body frame (world-frame velocity rotated with the
// attitude of the same message or the nearest one of another topic, poses
// differentiated when asked), kept finite, in time order and within the
// physical range.
#include <algorithm>
#include <cmath>
#include <numeric>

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
  } else if (s.q.size() == n) {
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
  if (o.accept_world_frame && (s.kind == SeriesKind::kVelocityBody || s.q.size() == n ||
                               attitude != nullptr)) {
    notes->push_back(what + ": --frame world ignored: the log has the attitude "
                     "to give body-frame velocity");
  }
  return Status::Ok();
}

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
  std::size_t repeated = 0, non_finite = 0;
  for (std::size_t i = 0; i < t.size(); ++i) {
    if (!std::isfinite(t[i]) || !std::isfinite(v[i][0]) || !std::isfinite(v[i][1]) ||
        !std::isfinite(v[i][2])) {
      ++non_finite;
      continue;
    }
    // The physical range (ReadOptions::limits): a diverged estimator's
    // absurd numbers are an input error, as in the stream CSV.
    if (!(std::fabs(t[i]) <= limits.max_time_s)) {
      return Status::Input(what + ": sample " + std::to_string(i) + ": time " +
                           ShortNumber(t[i]) + " s is outside the physical range [-" +
                           ShortNumber(limits.max_time_s) + ", " +
                           ShortNumber(limits.max_time_s) + "] s");
    }
    for (int a = 0; a < 3; ++a) {
      if (!(std::fabs(v[i][a]) <= limits.max_speed_mps)) {
        return Status::Input(what + ": sample " + std::to_string(i) + " (t = " +
                             ShortNumber(t[i]) + " s): v" + "xyz"[a] + " = " +
                             ShortNumber(v[i][a]) + " m/s is outside the physical "
                             "range [-" + ShortNumber(limits.max_speed_mps) + ", " +
                             ShortNumber(limits.max_speed_mps) + "] m/s (--max-speed)");
      }
    }
    if (!stream->t_s.empty() && !(t[i] > stream->t_s.back())) {
      ++repeated;
      continue;
    }
    stream->Append(t[i], v[i][0], v[i][1], v[i][2]);
  }
  if (repeated > 0) {
    notes->push_back(what + ": " + std::to_string(repeated) +
                     " samples with a repeated timestamp dropped");
  }
  if (non_finite > 0) {
    notes->push_back(what + ": " + std::to_string(non_finite) +
                     " samples with non-finite time or velocity dropped");
  }
  return Status::Ok();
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
  notes->insert(notes->begin(), what + ": " + std::to_string(stream->size()) +
                " samples; " + how + (why.empty() ? "" : " [" + why + "]"));
  return Status::Ok();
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
