// Baseline detectors that score the same 0.1 s windows as the spectral
// detector, for the "why not just use covariances?" comparison (issue 7).
//
// Each baseline scores the label window (t_end - window_s, t_end] of every
// analysis window from columns the estimator logs beside its velocity:
//   covariance  3 sqrt(var_vx + var_vy + var_vz), the reported 3-sigma
//               velocity uncertainty, max over the window (m/s). Needs
//               var_vx, var_vy, var_vz ((m/s)^2).
//   nis         sum of the NIS of the updates in the window over the 95 %
//               chi-square quantile of their summed degrees of freedom
//               (dimensionless; > 1 means inconsistent at 95 %). An update is
//               a sample where (nis, nis_dof) changes; a window without one
//               is scored with the latest update before it. Needs nis and
//               nis_dof.
//   jump        the largest sample-to-sample change |v_i - v_{i-1}| in the
//               window (m/s): VINS-Mono's and PX4's "impossible velocity"
//               style check. Needs only the velocity.
// Thresholds are set the label-free way, like the spectral detector's: the
// value that fp_rate of healthy windows exceed (ExceedanceThreshold).
#pragma once

#include <string>
#include <vector>

#include "lostplot/base/status.h"
#include "lostplot/detector/stream.h"

namespace lostplot::calib {

enum class BaselineKind { kCovariance, kNis, kJump };

inline constexpr BaselineKind kAllBaselines[] = {
    BaselineKind::kCovariance, BaselineKind::kNis, BaselineKind::kJump};

// "covariance", "nis", "jump".
const char* BaselineName(BaselineKind kind);

// True when `stream` has the columns `kind` needs; otherwise false and
// `missing` names them.
bool BaselineAvailable(const VelocityStream& stream, BaselineKind kind,
                       std::string* missing);

// Scores of the windows ending at `t_end_s` (increasing), each over the
// samples with t in (t_end - window_s, t_end]. A window without a usable
// sample (no update yet for nis) scores NaN. Fails when a needed column is
// missing.
Status BaselineWindowScores(const VelocityStream& stream, BaselineKind kind,
                            const std::vector<double>& t_end_s,
                            double window_s, std::vector<double>* scores);

// The p-quantile of the chi-square distribution with `dof` degrees of
// freedom (Boost.Math). p in (0, 1), dof > 0.
double ChiSquareQuantile(double p, double dof);

}  // namespace lostplot::calib
