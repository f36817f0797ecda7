#include "lostplot/calib/speed_model.h"

#include <algorithm>
#include <cmath>
#include <memory>

#include "lostplot/base/number_format.h"

#ifdef LOSTPLOT_HAVE_CERES
#include <ceres/ceres.h>
#endif

namespace lostplot::calib {

Status CurveFitOptions::Validate() const {
  if (knots < 1 || knots > 50) {
    return Status::Invalid("speed model knots must be in [1, 50], got " +
                           std::to_string(knots));
  }
  if (!(huber_scale > 0.0 && huber_scale <= 1e6)) {
    return Status::Invalid("speed model Huber scale must be in (0, 1e6], got " +
                           FormatNumber(huber_scale));
  }
  if (max_iterations < 1 || max_iterations > 10000) {
    return Status::Invalid("speed model iterations must be in [1, 10000]");
  }
  return Status::Ok();
}

bool SpeedModelAvailable() {
#ifdef LOSTPLOT_HAVE_CERES
  return true;
#else
  return false;
#endif
}

#ifdef LOSTPLOT_HAVE_CERES
namespace {

double Sigmoid(double z) { return 1.0 / (1.0 + std::exp(-z)); }

// r = y(s) - value for one bin. The model is linear in its parameters
// [offset, a_1..a_K], so the Jacobian row is [1, sigmoid_j(s)].
class BinResidual : public ceres::CostFunction {
 public:
  BinResidual(const CurvePoint& point, const std::vector<double>& knots,
              double width)
      : point_(point), basis_(knots.size()) {
    for (std::size_t j = 0; j < knots.size(); ++j) {
      basis_[j] = Sigmoid((point.speed_mps - knots[j]) / width);
    }
    set_num_residuals(1);
    mutable_parameter_block_sizes()->push_back(
        static_cast<int>(knots.size()) + 1);
  }

  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override {
    const double* p = parameters[0];
    double y = p[0];
    for (std::size_t j = 0; j < basis_.size(); ++j) y += p[j + 1] * basis_[j];
    residuals[0] = y - point_.value;
    if (jacobians != nullptr && jacobians[0] != nullptr) {
      jacobians[0][0] = 1.0;
      for (std::size_t j = 0; j < basis_.size(); ++j) {
        jacobians[0][j + 1] = basis_[j];
      }
    }
    return true;
  }

 private:
  CurvePoint point_;
  std::vector<double> basis_;
};

}  // namespace
#endif

namespace {

// Fits a non-decreasing curve to `points` and reports the robust cost.
Status FitNonDecreasing(const std::vector<CurvePoint>& points,
                        const CurveFitOptions& options, MonotoneCurve* curve,
                        double* robust_cost) {
  Status status = options.Validate();
  if (!status.ok()) return status;
  if (points.empty()) {
    return Status::Invalid("the speed model needs at least one populated bin");
  }
  for (const CurvePoint& p : points) {
    if (!std::isfinite(p.speed_mps) || !std::isfinite(p.value) ||
        !(p.weight > 0.0)) {
      return Status::Invalid("speed model point at " + FormatNumber(p.speed_mps) +
                             " m/s is not finite or has no weight");
    }
  }
#ifndef LOSTPLOT_HAVE_CERES
  (void)curve;
  (void)robust_cost;
  return Status::Unavailable(
      "--speed-model needs Ceres, which this build does not have");
#else
  // Knots evenly over the fitted speeds, width = their spacing.
  double lo = points.front().speed_mps, hi = lo;
  for (const CurvePoint& p : points) {
    lo = std::min(lo, p.speed_mps);
    hi = std::max(hi, p.speed_mps);
  }
  const int knots = std::min<int>(options.knots, static_cast<int>(points.size()));
  MonotoneCurve fit;
  if (hi - lo <= 0.0 || knots < 2) {
    // One speed: a constant curve (no steps).
    fit.width_mps = 0.1;
  } else {
    const double spacing = (hi - lo) / (knots - 1);
    fit.width_mps = spacing;
    for (int j = 0; j < knots; ++j) fit.knots_mps.push_back(lo + j * spacing);
    fit.increments.assign(knots, 0.0);
  }
  // Start: offset at the lowest value, steps sharing the value range.
  double y_min = points.front().value, y_max = y_min;
  for (const CurvePoint& p : points) {
    y_min = std::min(y_min, p.value);
    y_max = std::max(y_max, p.value);
  }
  const std::size_t k = fit.knots_mps.size();
  std::vector<double> parameters(k + 1, 0.0);
  parameters[0] = k == 0 ? 0.5 * (y_min + y_max) : y_min;
  for (std::size_t j = 0; j < k; ++j) parameters[j + 1] = (y_max - y_min) / k;

  ceres::Problem problem;
  for (const CurvePoint& p : points) {
    problem.AddResidualBlock(
        new BinResidual(p, fit.knots_mps, fit.width_mps),
        new ceres::ScaledLoss(new ceres::HuberLoss(options.huber_scale),
                              p.weight, ceres::TAKE_OWNERSHIP),
        parameters.data());
  }
  // Non-negative steps keep the curve monotone.
  for (std::size_t j = 0; j < k; ++j) {
    problem.SetParameterLowerBound(parameters.data(), static_cast<int>(j + 1),
                                   0.0);
  }
  ceres::Solver::Options solver;
  solver.linear_solver_type = ceres::DENSE_QR;
  solver.max_num_iterations = options.max_iterations;
  solver.logging_type = ceres::SILENT;
  solver.minimizer_progress_to_stdout = false;
  solver.num_threads = 1;
  ceres::Solver::Summary summary;
  ceres::Solve(solver, &problem, &summary);
  if (!summary.IsSolutionUsable()) {
    return Status::Invalid("the speed model fit failed: " +
                           summary.BriefReport());
  }
  fit.offset = parameters[0];
  for (std::size_t j = 0; j < k; ++j) {
    fit.increments[j] = std::max(0.0, parameters[j + 1]);
  }
  *robust_cost = summary.final_cost;
  *curve = std::move(fit);
  return Status::Ok();
#endif
}

}  // namespace

Status FitMonotoneCurve(const std::vector<CurvePoint>& points,
                        const CurveFitOptions& options, MonotoneCurve* curve,
                        double* weighted_rms) {
  // Non-decreasing first; non-increasing as the fit of the negated values.
  MonotoneCurve up, down;
  double cost_up = 0.0, cost_down = INFINITY;
  Status status = FitNonDecreasing(points, options, &up, &cost_up);
  if (!status.ok()) return status;
  if (options.either_direction) {
    std::vector<CurvePoint> negated = points;
    for (CurvePoint& p : negated) p.value = -p.value;
    status = FitNonDecreasing(negated, options, &down, &cost_down);
    if (!status.ok()) return status;
    down.offset = -down.offset;
    down.direction = -1;
  }
  MonotoneCurve& best = cost_down < cost_up ? down : up;
  double sum = 0.0, weights = 0.0;
  for (const CurvePoint& p : points) {
    const double r = best.Evaluate(p.speed_mps) - p.value;
    sum += p.weight * r * r;
    weights += p.weight;
  }
  *weighted_rms = std::sqrt(sum / weights);
  *curve = std::move(best);
  return Status::Ok();
}

}  // namespace lostplot::calib
