// Text trajectory formats: EuRoC ground truth, OpenVINS ground truth,
// VINS-Mono output and TUM trajectories.
//
// EuRoC state_groundtruth_estimate0/data.csv: header "#timestamp, p_RS_R_x
// [m], ..." and columns t [ns], p_RS_R (3), q_RS (w, x, y, z), v_RS_R (3),
// biases. v is in the world frame R and q rotates the body (sensor S) into
// R, so v_body = R(q)^T v. OpenVINS ground truth ("#time(ns),px,py,pz,qw,qx,
// qy,qz,vx,vy,vz,...") follows the same layout and convention. VINS-Mono's
// CSV has no header: t [ns], p (3), q (w, x, y, z), v (3) in the world frame
// and a trailing comma. TUM: "t x y z qx qy qz qw" separated by blanks, t in
// seconds, poses only.
#include <algorithm>
#include <charconv>

#include "lostplot/base/number_format.h"
#include "internal.h"

namespace lostplot::readers::internal {
namespace {

std::string_view Trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r'))
    s.remove_suffix(1);
  return s;
}

// Splits on commas, or on runs of blanks when `blanks` is set.
void Split(std::string_view line, bool blanks, std::vector<std::string_view>* out) {
  out->clear();
  if (blanks) {
    std::size_t i = 0;
    while (i < line.size()) {
      while (i < line.size() && (line[i] == ' ' || line[i] == '\t')) ++i;
      if (i >= line.size()) break;
      std::size_t j = i;
      while (j < line.size() && line[j] != ' ' && line[j] != '\t') ++j;
      out->push_back(line.substr(i, j - i));
      i = j;
    }
    return;
  }
  std::size_t start = 0;
  while (true) {
    const auto comma = line.find(',', start);
    out->push_back(Trim(line.substr(start, comma == std::string_view::npos
                                               ? std::string_view::npos
                                               : comma - start)));
    if (comma == std::string_view::npos) break;
    start = comma + 1;
  }
}

// Seconds from an integer count of nanoseconds (exact), or from a decimal.
bool ParseTime(std::string_view text, bool nanoseconds, double* t_s) {
  if (nanoseconds) {
    std::int64_t ns;
    const auto r = std::from_chars(text.data(), text.data() + text.size(), ns);
    if (r.ec == std::errc() && r.ptr == text.data() + text.size()) {
      *t_s = static_cast<double>(ns / 1000000000) +
             static_cast<double>(ns % 1000000000) * 1e-9;
      return true;
    }
    double value;
    if (!ParseNumber(text, &value) || !std::isfinite(value)) return false;
    *t_s = value * 1e-9;
    return true;
  }
  return ParseNumber(text, t_s) && std::isfinite(*t_s);
}

}  // namespace

Status ParseTextLog(std::string_view data, LogFormat format,
                    const std::string& name, const ReadOptions& options,
                    LogContents* contents) {
  contents->format = format;
  const bool tum = format == LogFormat::kTumTrajectory;
  const bool nanoseconds = !tum;
  // Column of t, p, q (and its order), v; -1 where absent.
  const int kPos = 1;
  const int q_col = tum ? 4 : 4;
  const bool q_xyzw = tum;
  const int v_col = tum ? -1 : 8;
  const std::size_t min_fields = tum ? 8 : 11;
  SeriesBuilder b;
  Series& s = b.series;
  s.topic = FormatName(format);
  s.type = tum ? "TUM trajectory (t x y z qx qy qz qw)"
               : format == LogFormat::kEurocCsv ? "EuRoC ground truth"
               : format == LogFormat::kOpenVinsCsv ? "OpenVINS ground truth"
                                                   : "VINS-Mono output";
  s.kind = tum ? SeriesKind::kPose : SeriesKind::kVelocityWorld;
  s.frame = "world";
  if (!tum) s.note = "world velocity rotated with the quaternion of the same row";
  std::vector<std::string_view> fields;
  std::size_t line_number = 0, start = 0;
  while (start < data.size()) {
    auto end = data.find('\n', start);
    if (end == std::string_view::npos) end = data.size();
    const std::string_view line = Trim(data.substr(start, end - start));
    start = end + 1;
    ++line_number;
    if (line.empty() || line.front() == '#') continue;
    const std::string where = name + ": line " + std::to_string(line_number);
    Split(line, tum, &fields);
    if (!tum && !fields.empty() && fields.back().empty()) fields.pop_back();
    if (fields.size() < min_fields) {
      return Status::Input(where + ": " + std::to_string(fields.size()) +
                           " fields; expected at least " + std::to_string(min_fields) +
                           " for " + s.type);
    }
    double t_s;
    if (!ParseTime(fields[0], nanoseconds, &t_s)) {
      return Status::Input(where + ", column 1: '" + std::string(fields[0]) +
                           "' is not a time" + (nanoseconds ? " in ns" : " in s"));
    }
    double x[10];
    const std::size_t n = tum ? 7 : 10;
    for (std::size_t i = 0; i < n; ++i) {
      if (!ParseNumber(fields[1 + i], &x[i]) || !std::isfinite(x[i])) {
        return Status::Input(where + ", column " + std::to_string(i + 2) + ": '" +
                             std::string(fields[1 + i]) + "' is not a finite number");
      }
    }
    b.Count(t_s);
    if (!options.decode) continue;
    s.t_s.push_back(t_s);
    s.p_m.push_back({x[kPos - 1], x[kPos], x[kPos + 1]});
    const double* q = x + q_col - 1;
    s.q.push_back(q_xyzw ? Quaternion{q[3], q[0], q[1], q[2]}
                         : Quaternion{q[0], q[1], q[2], q[3]});
    if (v_col > 0) s.v_mps.push_back({x[v_col - 1], x[v_col], x[v_col + 1]});
  }
  std::vector<SeriesBuilder> builders;
  builders.push_back(std::move(b));
  MoveSeries(&builders, contents);
  return Status::Ok();
}

}  // namespace lostplot::readers::internal
