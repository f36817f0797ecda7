// Synthetic velocity streams for the service tests: smooth body-frame motion
// whose speed sweeps through several 0.1 m/s bins, a white-noise floor, and
// an optional fault segment of strong high-frequency noise (labelled 1).
#pragma once

#include <cmath>
#include <random>
#include <string>

#include "lostplot/base/number_format.h"
#include "lostplot/detector/stream.h"

namespace lostplot::testing {

struct SyntheticSpec {
  double rate_hz = 100.0;
  double duration_s = 60.0;
  double t0_s = 0.0;
  unsigned seed = 1;
  double noise_mps = 0.01;          // White-noise floor, m/s per axis.
  double fault_start_s = -1.0;      // Fault segment [start, end), s; none if < 0.
  double fault_end_s = -1.0;
  double fault_noise_mps = 0.15;    // Extra noise in the fault, m/s per axis.
};

inline VelocityStream MakeSyntheticStream(const SyntheticSpec& spec) {
  VelocityStream s;
  s.source = "synthetic";
  std::mt19937 rng(spec.seed);
  std::normal_distribution<double> normal(0.0, 1.0);
  const long n = std::lround(spec.duration_s * spec.rate_hz);
  const bool faulted = spec.fault_start_s >= 0.0;
  for (long i = 0; i < n; ++i) {
    const double t = spec.t0_s + i / spec.rate_hz;
    const double speed = 0.9 + 0.7 * std::sin(2.0 * M_PI * t / 23.0 + spec.seed);
    const double heading = 0.3 * std::sin(2.0 * M_PI * t / 11.0);
    const bool in_fault = faulted && t >= spec.fault_start_s && t < spec.fault_end_s;
    const double sigma = spec.noise_mps + (in_fault ? spec.fault_noise_mps : 0.0);
    s.t_s.push_back(t);
    s.vx_mps.push_back(speed * std::cos(heading) + sigma * normal(rng));
    s.vy_mps.push_back(speed * std::sin(heading) + sigma * normal(rng));
    s.vz_mps.push_back(0.05 * std::sin(2.0 * M_PI * t / 7.0) + sigma * normal(rng));
    if (faulted) s.label.push_back(in_fault ? 1 : 0);
  }
  return s;
}

// The stream CSV (t,vx,vy,vz[,label]).
inline std::string StreamCsv(const VelocityStream& s) {
  std::string out = s.has_label() ? "t,vx,vy,vz,label\n" : "t,vx,vy,vz\n";
  for (std::size_t i = 0; i < s.size(); ++i) {
    AppendNumber(s.t_s[i], &out);
    for (double v : {s.vx_mps[i], s.vy_mps[i], s.vz_mps[i]}) {
      out += ',';
      AppendNumber(v, &out);
    }
    if (s.has_label()) out += s.label[i] ? ",1" : ",0";
    out += '\n';
  }
  return out;
}

// One service input line for sample i: name,t,vx,vy,vz.
inline std::string ServiceLine(const std::string& name, const VelocityStream& s, std::size_t i) {
  std::string out = name;
  for (double v : {s.t_s[i], s.vx_mps[i], s.vy_mps[i], s.vz_mps[i]}) {
    out += ',';
    AppendNumber(v, &out);
  }
  out += '\n';
  return out;
}

}  // namespace lostplot::testing
