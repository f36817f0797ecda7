// The speed model: a smooth, monotone fit of a per-bin value (cut-off in Hz,
// or log10 of the threshold) against window speed, used for speed bins the
// healthy data covers too thinly (calibrate --speed-model).
//
// Model (MonotoneCurve in detector_config.h):
//   y(s) = offset + d sum_j a_j sigmoid((s - c_j) / w),  a_j >= 0, d = +-1,
// with K knots c_j evenly spread over the fitted speeds and w their spacing.
// It is smooth, monotone by construction and flattens beyond the data (a
// cautious extrapolation). The fit minimises
//   sum_b n_b huber_delta(y(s_b) - y_b)
// (weights = the bins' window counts, a Huber loss against outlying bins)
// with Ceres, the a_j bounded below by 0, once for each direction d; the
// direction with the lower cost wins. (On real flights the relative cut-off
// falls with speed: at low speed the motion power is small and 0.5 % of it
// lies deep in the noise floor. A model forced to rise would flatten to a
// mean there.)
#pragma once

#include <vector>

#include "lostplot/detector/detector_config.h"
#include "lostplot/base/status.h"

namespace lostplot::calib {

struct CurvePoint {
  double speed_mps = 0.0;  // Bin centre, m/s.
  double value = 0.0;      // The bin's measured value.
  double weight = 1.0;     // The bin's healthy window count, > 0.
};

struct CurveFitOptions {
  // Number of sigmoid knots, at most the number of points. Range [1, 50].
  int knots = 6;
  // Huber loss scale in units of the value (residuals beyond it count
  // linearly). Range (0, 1e6].
  double huber_scale = 1.0;
  // Solver iterations. Range [1, 10000].
  int max_iterations = 200;
  // Fit a non-increasing curve too and keep the better one; false allows
  // only non-decreasing curves.
  bool either_direction = true;

  Status Validate() const;
};

// True when this build has Ceres (otherwise FitMonotoneCurve returns
// kUnavailable).
bool SpeedModelAvailable();

// Fits `curve` to `points` (at least one). `weighted_rms` gets
// sqrt(sum n_b r_b^2 / sum n_b) of the chosen curve.
Status FitMonotoneCurve(const std::vector<CurvePoint>& points,
                        const CurveFitOptions& options, MonotoneCurve* curve,
                        double* weighted_rms);

}  // namespace lostplot::calib
