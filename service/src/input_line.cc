#include "lostplot/service/input_line.h"

#include <cmath>
#include <cstdlib>
#include <cstring>
#include <limits>

#include "lostplot/base/number_format.h"

namespace lostplot::service {
namespace {

std::string_view Trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t' || s.front() == '\r')) {
    s.remove_prefix(1);
  }
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r')) {
    s.remove_suffix(1);
  }
  return s;
}

// Splits `s` at commas into at most `max` fields; returns the count, or
// max + 1 when there are more.
int SplitCsv(std::string_view s, std::string_view* fields, int max) {
  int n = 0;
  while (true) {
    const auto comma = s.find(',');
    if (n == max) return max + 1;
    fields[n++] = Trim(s.substr(0, comma));
    if (comma == std::string_view::npos) return n;
    s.remove_prefix(comma + 1);
  }
}

bool ParseBoolWord(std::string_view s, bool* value) {
  if (s == "1" || s == "on" || s == "true" || s == "yes") {
    *value = true;
    return true;
  }
  if (s == "0" || s == "off" || s == "false" || s == "no") {
    *value = false;
    return true;
  }
  return false;
}

bool ParseVerb(std::string_view s, CommandVerb* verb) {
  if (s == "status") *verb = CommandVerb::kStatus;
  else if (s == "healthy") *verb = CommandVerb::kHealthy;
  else if (s == "commit") *verb = CommandVerb::kCommit;
  else if (s == "reload") *verb = CommandVerb::kReload;
  else if (s == "reset_stats") *verb = CommandVerb::kResetStats;
  else if (s == "flight") *verb = CommandVerb::kFlight;
  else return false;
  return true;
}

bool FiniteNumber(std::string_view s, double* value) {
  return ParseNumber(s, value) && std::isfinite(*value);
}

// A velocity component: any number, NaN and +-inf included ("nan", "inf",
// and beyond a double's range, "1e400", as +-inf), which the detector gives
// an "invalid" decision. Allocates nothing.
bool VelocityNumber(std::string_view s, double* value) {
  if (ParseNumber(s, value)) return true;
  char text[64];
  if (s.size() >= sizeof(text) || !IsOutOfDoubleRange(s)) return false;
  std::memcpy(text, s.data(), s.size());
  text[s.size()] = 0;
  *value = std::strtod(text, nullptr);
  return std::isinf(*value);  // Underflow (1e-400) is not a velocity.
}

bool ParseCsvLine(std::string_view line, InputLine* out, const char** error) {
  std::string_view f[6];
  if (line.front() == '!') {
    const int n = SplitCsv(line.substr(1), f, 3);
    if (n > 3) return *error = "command: too many fields", false;
    if (!ParseVerb(f[0], &out->verb)) return *error = "command: unknown verb", false;
    out->kind = InputLine::Kind::kCommand;
    out->estimator = n >= 2 ? f[1] : std::string_view();
    switch (out->verb) {
      case CommandVerb::kStatus:
        if (n != 1) return *error = "command: status takes no argument", false;
        return true;
      case CommandVerb::kHealthy:
        if (n != 3) return *error = "command: expected !healthy,NAME|*,on|off", false;
        if (!ParseBoolWord(f[2], &out->value)) {
          return *error = "command: healthy value must be on/off, true/false or 1/0", false;
        }
        return true;
      case CommandVerb::kCommit:
      case CommandVerb::kResetStats:
      case CommandVerb::kFlight:
        if (n != 2) return *error = "command: expected one estimator name or *", false;
        return true;
      case CommandVerb::kReload:
        if (n != 3 || f[2].empty()) return *error = "command: expected !reload,NAME,PATH", false;
        out->path = f[2];
        return true;
    }
    return *error = "command: unknown verb", false;
  }
  std::string_view g[9];
  const int fields = SplitCsv(line, g, 9);
  if (fields >= 2 && (g[1] == "imu" || g[1] == "att")) {
    // IMU and attitude lines: the field named in the error.
    static const char* const kImuErrors[6] = {
        "imu: ax is not a finite number", "imu: ay is not a finite number",
        "imu: az is not a finite number", "imu: wx is not a finite number",
        "imu: wy is not a finite number", "imu: wz is not a finite number"};
    static const char* const kAttErrors[4] = {
        "att: qw is not a finite number", "att: qx is not a finite number",
        "att: qy is not a finite number", "att: qz is not a finite number"};
    const bool imu = g[1] == "imu";
    const int count = imu ? 6 : 4;
    if (fields != count + 3) {
      return *error = imu ? "imu: expected 9 fields name,imu,t,ax,ay,az,wx,wy,wz"
                          : "att: expected 7 fields name,att,t,qw,qx,qy,qz",
             false;
    }
    if (g[0].empty()) return *error = imu ? "imu: empty estimator name" : "att: empty estimator name", false;
    out->estimator = g[0];
    if (!FiniteNumber(g[2], &out->t_s)) {
      return *error = imu ? "imu: t is not a finite number" : "att: t is not a finite number", false;
    }
    for (int k = 0; k < count; ++k) {
      if (!FiniteNumber(g[3 + k], &out->values[k])) {
        return *error = imu ? kImuErrors[k] : kAttErrors[k], false;
      }
    }
    out->kind = imu ? InputLine::Kind::kImu : InputLine::Kind::kAttitude;
    return true;
  }
  const int n = SplitCsv(line, f, 5);
  if (n != 5) return *error = "sample: expected 5 fields name,t,vx,vy,vz", false;
  if (f[0].empty()) return *error = "sample: empty estimator name", false;
  out->estimator = f[0];
  if (!FiniteNumber(f[1], &out->t_s)) return *error = "sample: t is not a finite number", false;
  for (int a = 0; a < 3; ++a) {
    if (!VelocityNumber(f[2 + a], &out->v_body_mps[a])) {
      return *error = "sample: a velocity is not a number", false;
    }
  }
  out->kind = InputLine::Kind::kSample;
  return true;
}

// A minimal reader of one flat JSON object: string, number, true, false and
// null values; no nesting (nested values are an error).
class FlatJson {
 public:
  explicit FlatJson(std::string_view s) : s_(s) {}

  // Calls visit(key, raw_value, is_string) for each member. Strings with
  // escapes are refused (names and paths never need them).
  template <typename Visit>
  bool Walk(Visit visit, const char** error) {
    Skip();
    if (!Eat('{')) return *error = "json: expected an object", false;
    Skip();
    if (Eat('}')) return End(error);
    while (true) {
      std::string_view key;
      if (!String(&key, error)) return false;
      Skip();
      if (!Eat(':')) return *error = "json: expected ':'", false;
      Skip();
      std::string_view value;
      bool is_string = false;
      if (pos_ < s_.size() && s_[pos_] == '"') {
        if (!String(&value, error)) return false;
        is_string = true;
      } else {
        const std::size_t start = pos_;
        while (pos_ < s_.size() && s_[pos_] != ',' && s_[pos_] != '}' &&
               s_[pos_] != ' ' && s_[pos_] != '\t') {
          if (s_[pos_] == '{' || s_[pos_] == '[') {
            return *error = "json: nested values are not accepted", false;
          }
          ++pos_;
        }
        value = s_.substr(start, pos_ - start);
        if (value.empty()) return *error = "json: missing value", false;
      }
      if (!visit(key, value, is_string, error)) return false;
      Skip();
      if (Eat(',')) {
        Skip();
        continue;
      }
      if (Eat('}')) return End(error);
      return *error = "json: expected ',' or '}'", false;
    }
  }

 private:
  bool End(const char** error) {
    Skip();
    if (pos_ != s_.size()) return *error = "json: text after the object", false;
    return true;
  }
  void Skip() {
    while (pos_ < s_.size() && (s_[pos_] == ' ' || s_[pos_] == '\t' || s_[pos_] == '\r')) ++pos_;
  }
  bool Eat(char c) {
    if (pos_ < s_.size() && s_[pos_] == c) {
      ++pos_;
      return true;
    }
    return false;
  }
  bool String(std::string_view* out, const char** error) {
    if (!Eat('"')) return *error = "json: expected a string", false;
    const std::size_t start = pos_;
    while (pos_ < s_.size() && s_[pos_] != '"') {
      if (s_[pos_] == '\\') return *error = "json: escapes in strings are not accepted", false;
      ++pos_;
    }
    if (pos_ == s_.size()) return *error = "json: unterminated string", false;
    *out = s_.substr(start, pos_ - start);
    ++pos_;
    return true;
  }

  std::string_view s_;
  std::size_t pos_ = 0;
};

bool ParseJsonLine(std::string_view line, InputLine* out, const char** error) {
  bool has_cmd = false, has_name = false, has_t = false, has_value = false;
  int has_v = 0;
  std::string_view cmd;
  FlatJson json(line);
  const bool ok = json.Walk(
      [&](std::string_view key, std::string_view value, bool is_string,
          const char** err) {
        if (key == "cmd") {
          if (!is_string) return *err = "json: cmd must be a string", false;
          cmd = value;
          has_cmd = true;
        } else if (key == "estimator") {
          if (!is_string) return *err = "json: estimator must be a string", false;
          out->estimator = value;
          has_name = true;
        } else if (key == "path") {
          if (!is_string) return *err = "json: path must be a string", false;
          out->path = value;
        } else if (key == "value") {
          if (is_string || !ParseBoolWord(value, &out->value)) {
            return *err = "json: value must be true or false", false;
          }
          has_value = true;
        } else if (key == "t") {
          if (is_string || !FiniteNumber(value, &out->t_s)) {
            return *err = "json: t must be a finite number", false;
          }
          has_t = true;
        } else if (key == "vx" || key == "vy" || key == "vz") {
          // null (and NaN, Infinity) is a velocity the estimator did not
          // have: an "invalid" decision.
          double number = std::numeric_limits<double>::quiet_NaN();
          if (is_string || (value != "null" && !VelocityNumber(value, &number))) {
            return *err = "json: vx, vy, vz must be numbers or null", false;
          }
          out->v_body_mps[key[1] - 'x'] = number;
          has_v |= 1 << (key[1] - 'x');
        }
        return true;
      },
      error);
  if (!ok) return false;
  if (has_cmd) {
    if (!ParseVerb(cmd, &out->verb)) return *error = "command: unknown verb", false;
    out->kind = InputLine::Kind::kCommand;
    if (out->verb != CommandVerb::kStatus && !has_name) {
      return *error = "command: missing estimator", false;
    }
    if (out->verb == CommandVerb::kHealthy && !has_value) {
      return *error = "command: healthy needs \"value\": true or false", false;
    }
    if (out->verb == CommandVerb::kReload && out->path.empty()) {
      return *error = "command: reload needs \"path\"", false;
    }
    return true;
  }
  if (!has_name || out->estimator.empty()) return *error = "sample: missing estimator", false;
  if (!has_t || has_v != 7) return *error = "sample: needs t, vx, vy and vz", false;
  out->kind = InputLine::Kind::kSample;
  return true;
}

}  // namespace

const char* CommandVerbName(CommandVerb verb) {
  switch (verb) {
    case CommandVerb::kStatus: return "status";
    case CommandVerb::kHealthy: return "healthy";
    case CommandVerb::kCommit: return "commit";
    case CommandVerb::kReload: return "reload";
    case CommandVerb::kResetStats: return "reset_stats";
    case CommandVerb::kFlight: return "flight";
  }
  return "?";
}

bool ParseInputLine(std::string_view line, InputFormat format,
                    InputLine* parsed, const char** error) noexcept {
  *parsed = InputLine();
  line = Trim(line);
  if (line.empty() || line.front() == '#') return true;
  const bool json = format == InputFormat::kJson ||
                    (format == InputFormat::kAuto && line.front() == '{');
  if (json) {
    if (format == InputFormat::kJson && line.front() != '{') {
      return *error = "json: expected an object", false;
    }
    return ParseJsonLine(line, parsed, error);
  }
  if (format == InputFormat::kCsv && line.front() == '{') {
    return *error = "csv: got a JSON line but the input format is csv", false;
  }
  return ParseCsvLine(line, parsed, error);
}

}  // namespace lostplot::service
