// Parsing of one input line of the service: a velocity sample tagged with
// the estimator's name, or a control command.
//
// CSV samples are `name,t,vx,vy,vz` (t in s, v in m/s, body frame), with,
// for the IMU channel, IMU lines `name,imu,t,ax,ay,az,wx,wy,wz` (specific
// force m/s^2, angular rate rad/s, body frame, at the IMU's own rate) and
// attitude lines `name,att,t,qw,qx,qy,qz` (the estimator's attitude, world
// from body, stamped like its velocity; CSV only); JSON
// samples are one flat object {"estimator":"name","t":..,"vx":..,"vy":..,
// "vz":..} (other keys are ignored). Control commands are CSV lines starting
// with '!' (`!status`, `!healthy,NAME|*,on|off`, `!commit,NAME|*`,
// `!reload,NAME,PATH`, `!reset_stats,NAME|*`, `!flight,NAME|*`) or JSON
// objects with a "cmd"
// key ({"cmd":"healthy","estimator":"a","value":true}, {"cmd":"reload",
// "estimator":"a","path":"x.yaml"}). Empty lines and lines starting with '#'
// are skipped.
//
// Parsing allocates nothing: names and paths are views into the line, and a
// failure carries a static message.
#pragma once

#include <cstdint>
#include <string_view>

#include "lostplot/service/service_config.h"

namespace lostplot::service {

enum class CommandVerb : uint8_t {
  kStatus,      // Write a status summary.
  kHealthy,     // Learn (value true) or stop learning (false).
  kCommit,      // Turn the learned statistics into a config and switch to it.
  kReload,      // Load a config from `path` and switch to it.
  kResetStats,  // Forget the learned statistics.
  kFlight,      // Start a new learned flight (while learning).
};

const char* CommandVerbName(CommandVerb verb);

struct InputLine {
  enum class Kind : uint8_t { kSkip, kSample, kCommand, kImu, kAttitude };
  Kind kind = Kind::kSkip;
  // Sample: estimator name (or command target: a name, "*" or empty).
  std::string_view estimator;
  double t_s = 0.0;
  double v_body_mps[3] = {0.0, 0.0, 0.0};
  // kImu: ax, ay, az (m/s^2), wx, wy, wz (rad/s); kAttitude: qw, qx, qy, qz
  // in the first four. All finite.
  double values[6] = {0.0, 0.0, 0.0, 0.0, 0.0, 0.0};
  // Command.
  CommandVerb verb = CommandVerb::kStatus;
  bool value = false;
  std::string_view path;
};

// Parses `line` (without its newline). On failure returns false and sets
// `*error` to a static message. The time must be a finite number; a
// velocity component may be NaN or +-inf ("nan", "inf", "1e400"; JSON null,
// NaN, Infinity), which the service reports as an "invalid" decision.
bool ParseInputLine(std::string_view line, InputFormat format,
                    InputLine* parsed, const char** error) noexcept;

}  // namespace lostplot::service
