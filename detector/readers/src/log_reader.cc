// Format detection, dispatch to the readers, the choice of the velocity
// source and its conversion to the body frame, and the inspect report.
#include "lostplot/readers/log_reader.h"

#include <sys/stat.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <numeric>

#include "lostplot/base/file_io.h"
#include "lostplot/base/number_format.h"
#include "internal.h"

namespace lostplot::readers {

using internal::SeriesBuilder;

const char* FormatName(LogFormat format) {
  switch (format) {
    case LogFormat::kUnknown: return "unknown";
    case LogFormat::kStreamCsv: return "stream-csv";
    case LogFormat::kULog: return "ulog";
    case LogFormat::kDataFlash: return "dataflash";
    case LogFormat::kRos1Bag: return "ros1-bag";
    case LogFormat::kMcap: return "mcap";
    case LogFormat::kRos2Db3: return "ros2-db3";
    case LogFormat::kRos2BagDir: return "ros2-bag-folder";
    case LogFormat::kEurocCsv: return "euroc-csv";
    case LogFormat::kOpenVinsCsv: return "openvins-csv";
    case LogFormat::kVinsMonoCsv: return "vins-mono-csv";
    case LogFormat::kTumTrajectory: return "tum";
  }
  return "unknown";
}

namespace {

bool EndsWith(std::string_view s, std::string_view suffix) {
  if (s.size() < suffix.size()) return false;
  for (std::size_t i = 0; i < suffix.size(); ++i) {
    const char a = s[s.size() - suffix.size() + i];
    const char b = suffix[i];
    if (std::tolower(static_cast<unsigned char>(a)) != b) return false;
  }
  return true;
}

bool AllNumbers(const std::vector<std::string_view>& fields) {
  for (std::string_view f : fields) {
    double v;
    if (!ParseNumber(f, &v)) return false;
  }
  return !fields.empty();
}

std::vector<std::string_view> SplitOn(std::string_view line, bool blanks) {
  std::vector<std::string_view> out;
  std::size_t i = 0;
  if (blanks) {
    while (i < line.size()) {
      while (i < line.size() && (line[i] == ' ' || line[i] == '\t')) ++i;
      std::size_t j = i;
      while (j < line.size() && line[j] != ' ' && line[j] != '\t') ++j;
      if (j > i) out.push_back(line.substr(i, j - i));
      i = j;
    }
    return out;
  }
  while (true) {
    const auto comma = line.find(',', i);
    std::string_view f = line.substr(i, comma == std::string_view::npos ? std::string_view::npos : comma - i);
    while (!f.empty() && (f.front() == ' ')) f.remove_prefix(1);
    while (!f.empty() && (f.back() == ' ' || f.back() == '\r')) f.remove_suffix(1);
    out.push_back(f);
    if (comma == std::string_view::npos) break;
    i = comma + 1;
  }
  return out;
}

LogFormat DetectText(std::string_view head) {
  // The first line, and the first line that is not a comment.
  std::size_t start = 0;
  std::string_view first, data;
  while (start < head.size()) {
    auto end = head.find('\n', start);
    if (end == std::string_view::npos) end = head.size();
    std::string_view line = head.substr(start, end - start);
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    start = end + 1;
    if (line.empty()) continue;
    if (first.empty()) first = line;
    if (line.front() != '#') {
      data = line;
      break;
    }
  }
  if (first.find("p_RS_R_x") != std::string_view::npos) return LogFormat::kEurocCsv;
  if (first.rfind("#time(ns),px,py,pz,qw,qx,qy,qz,vx,vy,vz", 0) == 0)
    return LogFormat::kOpenVinsCsv;
  if (data.empty()) return LogFormat::kUnknown;
  std::vector<std::string_view> comma = SplitOn(data, false);
  for (std::string_view f : comma) {
    if (f == "vx") {
      for (std::string_view g : comma) {
        if (g == "t") return LogFormat::kStreamCsv;
      }
    }
  }
  if (!comma.empty() && comma.back().empty()) comma.pop_back();
  if (comma.size() >= 11 && AllNumbers(comma)) return LogFormat::kVinsMonoCsv;
  const auto blanks = SplitOn(data, true);
  if (blanks.size() == 8 && AllNumbers(blanks)) return LogFormat::kTumTrajectory;
  return LogFormat::kUnknown;
}

}  // namespace

LogFormat DetectFormatFromBytes(std::string_view head, std::string_view name) {
  if (head.size() >= 7 && head.substr(0, 7) == std::string_view("ULog\x01\x12\x35", 7))
    return LogFormat::kULog;
  if (head.rfind("#ROSBAG V", 0) == 0) return LogFormat::kRos1Bag;
  if (head.size() >= 8 && head.substr(0, 8) == std::string_view("\x89MCAP0\r\n", 8))
    return LogFormat::kMcap;
  if (head.rfind(std::string_view("SQLite format 3\0", 16), 0) == 0)
    return LogFormat::kRos2Db3;
  if (head.size() >= 3 && static_cast<unsigned char>(head[0]) == 0xA3 &&
      static_cast<unsigned char>(head[1]) == 0x95)
    return LogFormat::kDataFlash;
  const LogFormat text = DetectText(head);
  if (text != LogFormat::kUnknown) return text;
  // Content did not match: the extension picks the reader, whose error then
  // says what it expected.
  if (EndsWith(name, ".ulg")) return LogFormat::kULog;
  if (EndsWith(name, ".bin")) return LogFormat::kDataFlash;
  if (EndsWith(name, ".bag")) return LogFormat::kRos1Bag;
  if (EndsWith(name, ".mcap")) return LogFormat::kMcap;
  if (EndsWith(name, ".db3")) return LogFormat::kRos2Db3;
  // Any other .csv goes to the stream CSV parser, whose errors name the
  // line and column (a header after a long comment block, a missing column).
  if (EndsWith(name, ".csv")) return LogFormat::kStreamCsv;
  return LogFormat::kUnknown;
}

namespace {

Status UnknownFormat(const std::string& path) {
  return Status::Input(path + ": unknown log format; expected a ULog, "
                       "DataFlash .bin, ROS bag, MCAP, .db3, ROS 2 bag folder, "
                       "EuRoC/OpenVINS/VINS-Mono CSV, TUM trajectory or a "
                       "velocity-stream CSV with columns t,vx,vy,vz");
}

}  // namespace

Status OpenLogInput(const std::string& path, LogInput* input) {
  input->path = path;
  input->buffered = false;
  input->data.clear();
  // "-" is standard input (issue 14), read once like a pipe.
  const bool stdin_input = path == "-";
  struct stat info;
  if (stdin_input || (::stat(path.c_str(), &info) == 0 &&
                      !S_ISREG(info.st_mode) && !S_ISDIR(info.st_mode))) {
    // A pipe or device: read once, detect and parse from memory.
    Status read = ReadFile(stdin_input ? "/dev/stdin" : path, &input->data);
    if (!read.ok()) {
      return stdin_input ? Status::Input("-: standard input: " + read.message())
                         : read;
    }
    input->buffered = true;
    input->format = DetectFormatFromBytes(
        std::string_view(input->data).substr(0, 8192), path);
    if (input->format == LogFormat::kUnknown) return UnknownFormat(path);
    if (input->format == LogFormat::kRos2Db3) {
      return Status::Input(path + ": a ROS 2 .db3 (sqlite3) bag needs seeking "
                           "and cannot be read from a pipe; save it to a file");
    }
    return Status::Ok();
  }
  return DetectFormat(path, &input->format);
}

Status DetectFormat(const std::string& path, LogFormat* format) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) {
    *format = LogFormat::kRos2BagDir;
    return Status::Ok();
  }
  std::FILE* file = std::fopen(path.c_str(), "rb");
  if (file == nullptr) return Status::Input(path + ": cannot open");
  std::string head(8192, '\0');
  head.resize(std::fread(head.data(), 1, head.size(), file));
  std::fclose(file);
  *format = DetectFormatFromBytes(head, path);
  if (*format == LogFormat::kUnknown) return UnknownFormat(path);
  return Status::Ok();
}

namespace internal {

void MoveSeries(std::vector<SeriesBuilder>* builders, LogContents* contents) {
  for (SeriesBuilder& b : *builders) {
    if (!b.has_time) {
      b.series.first_t_s = std::numeric_limits<double>::quiet_NaN();
      b.series.last_t_s = std::numeric_limits<double>::quiet_NaN();
    }
    contents->series.push_back(std::move(b.series));
  }
  builders->clear();
}

}  // namespace internal

const Series* LogContents::Find(std::string_view topic, int instance) const {
  const Series* found = nullptr;
  int matches = 0;
  for (const Series& s : series) {
    if (s.topic != topic) continue;
    if (instance >= 0 && s.instance == instance) return &s;
    if (instance < 0) {
      found = &s;
      ++matches;
    }
  }
  return matches == 1 ? found : nullptr;
}

Status ParseLogBuffer(std::string_view data, LogFormat format,
                      const std::string& name, const ReadOptions& options,
                      LogContents* contents) {
  contents->path = name;
  switch (format) {
    case LogFormat::kULog: return internal::ParseULog(data, name, options, contents);
    case LogFormat::kDataFlash:
      return internal::ParseDataFlash(data, name, options, contents);
    case LogFormat::kRos1Bag:
      return internal::ParseRos1Bag(data, name, options, contents);
    case LogFormat::kMcap: return internal::ParseMcap(data, name, options, contents);
    case LogFormat::kRos2Db3:
      return internal::ParseDb3Buffer(data, name, options, contents);
    case LogFormat::kEurocCsv:
    case LogFormat::kOpenVinsCsv:
    case LogFormat::kVinsMonoCsv:
    case LogFormat::kTumTrajectory:
      return internal::ParseTextLog(data, format, name, options, contents);
    default:
      break;
  }
  return Status::Invalid(name + ": format " + FormatName(format) +
                         " cannot be parsed from memory");
}

Status ReadLog(const std::string& path, const ReadOptions& options,
               LogContents* contents) {
  LogInput input;
  LOSTPLOT_RETURN_IF_ERROR(OpenLogInput(path, &input));
  return ReadLog(input, options, contents);
}

Status ReadLog(const LogInput& input, const ReadOptions& options,
               LogContents* contents) {
  const std::string& path = input.path;
  const LogFormat format = input.format;
  contents->path = path;
  if (format == LogFormat::kRos2BagDir) {
    return internal::ReadRos2BagDir(path, options, contents);
  }
  if (format == LogFormat::kRos2Db3) {
    return internal::ReadRos2Db3(path, options, contents);
  }
  if (format == LogFormat::kStreamCsv) {
    return Status::Invalid(path + ": a velocity-stream CSV; read it with "
                           "ReadStreamCsv");
  }
  if (input.buffered) return ParseLogBuffer(input.data, format, path, options, contents);
  std::string data;
  LOSTPLOT_RETURN_IF_ERROR(ReadFile(path, &data));
  return ParseLogBuffer(data, format, path, options, contents);
}

Vector3 RotateWorldToBody(const Quaternion& q, const Vector3& v) {
  // R(q) for a unit quaternion (w, x, y, z); normalised here so that logged
  // float quaternions with rounding stay rotations.
  double w = q[0], x = q[1], y = q[2], z = q[3];
  const double n = std::sqrt(w * w + x * x + y * y + z * z);
  if (n > 0.0) {
    w /= n; x /= n; y /= n; z /= n;
  }
  const double r00 = 1 - 2 * (y * y + z * z), r01 = 2 * (x * y - w * z),
               r02 = 2 * (x * z + w * y);
  const double r10 = 2 * (x * y + w * z), r11 = 1 - 2 * (x * x + z * z),
               r12 = 2 * (y * z - w * x);
  const double r20 = 2 * (x * z - w * y), r21 = 2 * (y * z + w * x),
               r22 = 1 - 2 * (x * x + y * y);
  // v_body = R^T v_world.
  return {r00 * v[0] + r10 * v[1] + r20 * v[2],
          r01 * v[0] + r11 * v[1] + r21 * v[2],
          r02 * v[0] + r12 * v[1] + r22 * v[2]};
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

// Chooses the series; on success `*chosen` is set and `*why` says how.
static Status ChooseSeries(const LogContents& c, const ReadOptions& o,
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

Status SelectVelocity(const LogContents& c, const ReadOptions& o,
                      VelocityStream* stream, std::vector<std::string>* notes) {
  const Series* chosen = nullptr;
  std::string why;
  Status status = ChooseSeries(c, o, &chosen, &why);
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
  std::vector<double> t;
  std::vector<Vector3> v;
  std::string how;
  const std::vector<std::size_t> order = TimeOrder(s.t_s);
  if (o.from_poses) {
    if (s.p_m.size() != n || s.q.size() != n || n < 3) {
      return Status::Input(what + ": --from-poses needs at least 3 poses with "
                           "orientation; found " + std::to_string(s.p_m.size()));
    }
    // Central differences of the world position, rotated into the body
    // frame with the orientation of the same pose; the two end poses give no
    // sample.
    for (std::size_t k = 1; k + 1 < n; ++k) {
      const std::size_t a = order[k - 1], i = order[k], b = order[k + 1];
      const double dt = s.t_s[b] - s.t_s[a];
      if (!(dt > 0.0)) continue;
      const Vector3 vw{(s.p_m[b][0] - s.p_m[a][0]) / dt,
                       (s.p_m[b][1] - s.p_m[a][1]) / dt,
                       (s.p_m[b][2] - s.p_m[a][2]) / dt};
      t.push_back(s.t_s[i]);
      v.push_back(RotateWorldToBody(s.q[i], vw));
    }
    how = "velocity differentiated from the poses (central differences) and "
          "rotated into the body frame with their orientation";
  } else {
    if (s.v_mps.size() != n) {
      return Status::Input(what + ": internal: " + std::to_string(s.v_mps.size()) +
                           " velocities for " + std::to_string(n) + " times");
    }
    const Series* attitude = nullptr;
    if (s.kind == SeriesKind::kVelocityWorld && s.q.size() != n &&
        !s.attitude_topic.empty()) {
      // The attitude of the same instance, else of the primary one.
      attitude = c.Find(s.attitude_topic, s.instance >= 0 ? s.instance : -1);
      if (attitude == nullptr || attitude->q.empty()) attitude = c.Find(s.attitude_topic, 0);
      if (attitude == nullptr) attitude = c.Find(s.attitude_topic, -1);
      if (attitude != nullptr && (attitude->q.empty() || attitude->q.size() != attitude->t_s.size()))
        attitude = nullptr;
    }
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
      t.push_back(s.t_s[i]);
      v.push_back(vi);
    }
    if (no_attitude > 0) {
      notes->push_back(what + ": " + std::to_string(no_attitude) +
                       " samples dropped: no attitude within " +
                       FormatNumber(kMaxAttitudeOffsetS) + " s of them");
    }
    if (s.kind == SeriesKind::kVelocityBody) {
      how = "body-frame velocity" + (s.frame.empty() ? std::string() : " (frame " + s.frame + ")") +
            (s.note.empty() ? "" : "; " + s.note);
      if (s.type.find("TwistStamped") != std::string::npos ||
          s.type.find("TwistWithCovarianceStamped") != std::string::npos) {
        how += "; the twist is taken as expressed in its header.frame_id, "
               "assumed to be the body";
      }
    } else if (s.q.size() == n) {
      how = s.frame + " velocity rotated into the body frame with the attitude of "
            "the same message";
    } else if (attitude != nullptr) {
      how = s.frame + " velocity rotated into the body frame with " +
            SelectionFlags(*attitude).substr(8) + " at the nearest time (at most " +
            FormatNumber(std::round(max_offset_s * 1e4) / 10) + " ms apart)";
    } else {
      how = "WORLD-FRAME (" + s.frame + ") velocity, not body frame: accepted "
            "with --frame world";
      notes->push_back(what + ": " + how + "; the detector is calibrated for "
                       "body-frame velocity");
    }
    if (o.accept_world_frame && (s.kind == SeriesKind::kVelocityBody || s.q.size() == n ||
                                 attitude != nullptr)) {
      notes->push_back(what + ": --frame world ignored: the log has the attitude "
                       "to give body-frame velocity");
    }
  }
  // Keep strictly increasing, finite samples.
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
    const InputLimits& limits = o.limits;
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
  if (stream->size() == 0) {
    return Status::Input(what + ": no finite samples left");
  }
  stream->comments.push_back(" source: " + what + " (" + s.type + ")");
  stream->comments.push_back(" " + how);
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
    if (!options.topic.empty() || options.instance >= 0 || options.from_poses) {
      return Status::Invalid(path + ": a velocity-stream CSV has one source; "
                             "--topic, --instance and --from-poses do not apply");
    }
    return input.buffered ? ParseStreamCsv(input.data, path, stream, options.limits)
                          : ReadStreamCsv(path, stream, options.limits);
  }
  LogContents contents;
  Status status = ReadLog(input, options, &contents);
  if (!status.ok()) return status;
  notes->insert(notes->end(), contents.notes.begin(), contents.notes.end());
  return SelectVelocity(contents, options, stream, notes);
}

namespace {

const char* KindUse(SeriesKind k) {
  switch (k) {
    case SeriesKind::kVelocityBody: return "velocity (body)";
    case SeriesKind::kVelocityWorld: return "velocity (world)";
    case SeriesKind::kPose: return "poses only (--from-poses)";
    case SeriesKind::kAttitude: return "attitude";
    case SeriesKind::kOther: return "-";
  }
  return "-";
}

std::string Pad(std::string s, std::size_t width) {
  if (s.size() < width) s.append(width - s.size(), ' ');
  return s;
}

std::string Fixed(double v, int decimals) {
  if (!std::isfinite(v)) return "-";
  char buffer[64];
  std::snprintf(buffer, sizeof(buffer), "%.*f", decimals, v);
  return buffer;
}

}  // namespace

std::string FormatInspectReport(const LogContents& c, const ReadOptions& o,
                                bool with_texts) {
  std::string out = "file: " + c.path + "\nformat: " + FormatName(c.format) + "\n";
  double first = std::numeric_limits<double>::infinity(), last = -first;
  for (const Series& s : c.series) {
    if (s.count > 0 && std::isfinite(s.first_t_s)) {
      first = std::min(first, s.first_t_s);
      last = std::max(last, s.last_t_s);
    }
  }
  if (std::isfinite(first)) {
    out += "time: " + Fixed(first, 3) + " .. " + Fixed(last, 3) + " s (" +
           Fixed(last - first, 3) + " s on the log's clock)\n";
  }
  out += "topics: " + std::to_string(c.series.size()) + "\n";
  std::size_t w_topic = 5, w_type = 4;
  for (const Series& s : c.series) {
    w_topic = std::max(w_topic, s.topic.size());
    w_type = std::max(w_type, std::min<std::size_t>(s.type.size(), 48));
  }
  out += "  " + Pad("topic", w_topic) + "  " + Pad("type", w_type) +
         "  inst   count   rate_hz   first_s     last_s  use\n";
  for (const Series& s : c.series) {
    const double span = s.last_t_s - s.first_t_s;
    const double rate = s.count > 1 && span > 0 ? (s.count - 1) / span : NAN;
    std::string type = s.type.size() > 48 ? s.type.substr(0, 45) + "..." : s.type;
    out += "  " + Pad(s.topic, w_topic) + "  " + Pad(type, w_type) + "  " +
           Pad(s.instance >= 0 ? std::to_string(s.instance) : "-", 4) + " " +
           Pad(std::to_string(s.count), 7) + " " + Pad(Fixed(rate, 1), 9) + " " +
           Pad(Fixed(s.first_t_s, 3), 10) + " " + Pad(Fixed(s.last_t_s, 3), 10) +
           " " + KindUse(s.kind);
    if (s.kind == SeriesKind::kVelocityBody || s.kind == SeriesKind::kVelocityWorld ||
        s.kind == SeriesKind::kPose) {
      out += "  [" + SelectionFlags(s) +
             (s.kind == SeriesKind::kPose ? " --from-poses" : "") + "]";
    }
    out += "\n";
  }
  // What the readers would choose by default (or why they would not).
  ReadOptions choice = o;
  const Series* chosen = nullptr;
  std::string why;
  const Status status = ChooseSeries(c, choice, &chosen, &why);
  if (status.ok()) {
    out += "velocity source: " + SelectionFlags(*chosen) +
           (choice.from_poses ? " --from-poses" : "") + " (" + chosen->type + ")" +
           (why.empty() ? "" : "; " + why) + "\n";
    VelocityStream stream;
    std::vector<std::string> notes;
    const Status selected = SelectVelocity(c, choice, &stream, &notes);
    if (selected.ok() && !notes.empty()) {
      // The summary note without the path (said above) or the reason (ditto).
      std::string summary = notes.front().substr(notes.front().find(": ") + 2);
      const auto reason = summary.rfind(" [");
      if (reason != std::string::npos) summary.resize(reason);
      out += "  " + summary + "\n";
      const double rate = MedianSampleRateHz(stream.t_s);
      out += "  median rate " + Fixed(rate, 2) + " Hz\n";
    } else if (!selected.ok()) {
      out += "  cannot be read: " + selected.message() + "\n";
    }
  } else {
    out += "velocity source: none by default: " + status.message() + "\n";
  }
  for (const std::string& note : c.notes) out += "note: " + note + "\n";
  if (with_texts && !c.texts.empty()) {
    out += "messages in the log: " + std::to_string(c.texts.size()) + "\n";
    for (const LogText& t : c.texts) {
      out += "  " + Fixed(t.t_s, 3) + " s  " + t.text + "\n";
    }
  }
  return out;
}

namespace {

std::string JsonString(std::string_view text) {
  std::string out = "\"";
  for (char c : text) {
    const unsigned char u = static_cast<unsigned char>(c);
    if (c == '"' || c == '\\') {
      out += '\\';
      out += c;
    } else if (u < 0x20) {
      char buffer[8];
      std::snprintf(buffer, sizeof(buffer), "\\u%04x", u);
      out += buffer;
    } else {
      out += c;
    }
  }
  return out + "\"";
}

std::string JsonNumber(double v) {
  return std::isfinite(v) ? FormatNumber(v) : std::string("null");
}

const char* KindName(SeriesKind k) {
  switch (k) {
    case SeriesKind::kVelocityBody: return "velocity_body";
    case SeriesKind::kVelocityWorld: return "velocity_world";
    case SeriesKind::kPose: return "pose";
    case SeriesKind::kAttitude: return "attitude";
    case SeriesKind::kOther: return "other";
  }
  return "other";
}

}  // namespace

std::string FormatInspectJson(const LogContents& c, const ReadOptions& o,
                              bool with_texts) {
  std::string out = "{\"file\": " + JsonString(c.path) + ", \"format\": " +
                    JsonString(FormatName(c.format)) + ", \"series\": [";
  for (std::size_t i = 0; i < c.series.size(); ++i) {
    const Series& s = c.series[i];
    const double span = s.last_t_s - s.first_t_s;
    const double rate = s.count > 1 && span > 0 ? (s.count - 1) / span : NAN;
    out += std::string(i ? ", " : "") + "{\"topic\": " + JsonString(s.topic) +
           ", \"type\": " + JsonString(s.type) + ", \"instance\": " +
           (s.instance >= 0 ? std::to_string(s.instance) : "null") +
           ", \"count\": " + std::to_string(s.count) + ", \"rate_hz\": " +
           JsonNumber(rate) + ", \"first_t_s\": " + JsonNumber(s.first_t_s) +
           ", \"last_t_s\": " + JsonNumber(s.last_t_s) + ", \"use\": " +
           JsonString(KindName(s.kind)) + ", \"flags\": " +
           JsonString(SelectionFlags(s)) + "}";
  }
  out += "], \"default\": ";
  const Series* chosen = nullptr;
  std::string why;
  const Status status = ChooseSeries(c, o, &chosen, &why);
  if (status.ok()) {
    out += "{\"flags\": " + JsonString(SelectionFlags(*chosen)) + ", \"reason\": " +
           JsonString(why) + "}";
  } else {
    out += "{\"flags\": null, \"reason\": " + JsonString(status.message()) + "}";
  }
  out += ", \"notes\": [";
  for (std::size_t i = 0; i < c.notes.size(); ++i) {
    out += std::string(i ? ", " : "") + JsonString(c.notes[i]);
  }
  out += "]";
  if (with_texts) {
    out += ", \"texts\": [";
    for (std::size_t i = 0; i < c.texts.size(); ++i) {
      out += std::string(i ? ", " : "") + "{\"t_s\": " + JsonNumber(c.texts[i].t_s) +
             ", \"text\": " + JsonString(c.texts[i].text) + "}";
    }
    out += "]";
  }
  return out + "}\n";
}

std::vector<std::pair<std::string, bool>> OptionalFeatures() {
  return {
#ifdef LOSTPLOT_HAVE_LZ4
      {"lz4", true},
#else
      {"lz4", false},
#endif
#ifdef LOSTPLOT_HAVE_ZSTD
      {"zstd", true},
#else
      {"zstd", false},
#endif
#ifdef LOSTPLOT_HAVE_BZ2
      {"bz2", true},
#else
      {"bz2", false},
#endif
#ifdef LOSTPLOT_HAVE_SQLITE3
      {"sqlite3", true},
#else
      {"sqlite3", false},
#endif
  };
}

}  // namespace lostplot::readers
