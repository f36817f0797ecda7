#include "lostplot/calib/baselines.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <boost/math/distributions/chi_squared.hpp>

namespace lostplot::calib {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// Index range [first, last) of the samples with t in (t_end - w, t_end],
// advancing from `first` (windows come in increasing t_end).
void WindowRange(const std::vector<double>& t, double t_end_s, double window_s,
                 std::size_t* first, std::size_t* last) {
  const double start = t_end_s - window_s;
  while (*first < t.size() && t[*first] <= start) ++*first;
  *last = std::max(*last, *first);
  while (*last < t.size() && t[*last] <= t_end_s) ++*last;
}

}  // namespace

const char* BaselineName(BaselineKind kind) {
  switch (kind) {
    case BaselineKind::kCovariance: return "covariance";
    case BaselineKind::kNis: return "nis";
    case BaselineKind::kJump: return "jump";
  }
  return "?";
}

bool BaselineAvailable(const VelocityStream& stream, BaselineKind kind,
                       std::string* missing) {
  std::vector<const char*> needed;
  if (kind == BaselineKind::kCovariance) needed = {"var_vx", "var_vy", "var_vz"};
  if (kind == BaselineKind::kNis) needed = {"nis", "nis_dof"};
  std::string absent;
  for (const char* name : needed) {
    if (stream.FindExtra(name) == nullptr) {
      absent += (absent.empty() ? "" : ",") + std::string(name);
    }
  }
  if (missing != nullptr) *missing = absent;
  return absent.empty();
}

double ChiSquareQuantile(double p, double dof) {
  return boost::math::quantile(boost::math::chi_squared(dof), p);
}

Status BaselineWindowScores(const VelocityStream& stream, BaselineKind kind,
                            const std::vector<double>& t_end_s,
                            double window_s, std::vector<double>* scores) {
  std::string missing;
  if (!BaselineAvailable(stream, kind, &missing)) {
    return Status::Input(stream.source + ": baseline '" + BaselineName(kind) +
                         "' needs the column(s) " + missing);
  }
  scores->assign(t_end_s.size(), kNaN);
  const std::vector<double>& t = stream.t_s;
  std::size_t first = 0, last = 0;
  switch (kind) {
    case BaselineKind::kCovariance: {
      const auto& vx = *stream.FindExtra("var_vx");
      const auto& vy = *stream.FindExtra("var_vy");
      const auto& vz = *stream.FindExtra("var_vz");
      for (std::size_t w = 0; w < t_end_s.size(); ++w) {
        WindowRange(t, t_end_s[w], window_s, &first, &last);
        double worst = kNaN;
        for (std::size_t i = first; i < last; ++i) {
          const double sigma3 = 3.0 * std::sqrt(vx[i] + vy[i] + vz[i]);
          if (std::isfinite(sigma3) && !(sigma3 <= worst)) worst = sigma3;
        }
        (*scores)[w] = worst;
      }
      break;
    }
    case BaselineKind::kNis: {
      const auto& nis = *stream.FindExtra("nis");
      const auto& dof = *stream.FindExtra("nis_dof");
      auto is_update = [&](std::size_t i) {
        if (!(dof[i] > 0.0) || !std::isfinite(nis[i])) return false;
        return i == 0 || nis[i] != nis[i - 1] || dof[i] != dof[i - 1];
      };
      // The latest update at or before each sample, for empty windows.
      std::size_t latest = t.size();
      std::size_t scan = 0;
      for (std::size_t w = 0; w < t_end_s.size(); ++w) {
        WindowRange(t, t_end_s[w], window_s, &first, &last);
        for (; scan < first; ++scan) {
          if (is_update(scan)) latest = scan;
        }
        double nis_sum = 0.0, dof_sum = 0.0;
        for (std::size_t i = first; i < last; ++i) {
          if (!is_update(i)) continue;
          nis_sum += nis[i];
          dof_sum += dof[i];
        }
        if (dof_sum == 0.0 && latest < t.size()) {
          nis_sum = nis[latest];
          dof_sum = dof[latest];
        }
        if (dof_sum > 0.0) {
          (*scores)[w] = nis_sum / ChiSquareQuantile(0.95, dof_sum);
        }
      }
      break;
    }
    case BaselineKind::kJump: {
      for (std::size_t w = 0; w < t_end_s.size(); ++w) {
        WindowRange(t, t_end_s[w], window_s, &first, &last);
        double worst = kNaN;
        for (std::size_t i = std::max<std::size_t>(first, 1); i < last; ++i) {
          const double dx = stream.vx_mps[i] - stream.vx_mps[i - 1];
          const double dy = stream.vy_mps[i] - stream.vy_mps[i - 1];
          const double dz = stream.vz_mps[i] - stream.vz_mps[i - 1];
          const double jump = std::sqrt(dx * dx + dy * dy + dz * dz);
          if (!(jump <= worst)) worst = jump;
        }
        (*scores)[w] = worst;
      }
      break;
    }
  }
  return Status::Ok();
}

}  // namespace lostplot::calib
