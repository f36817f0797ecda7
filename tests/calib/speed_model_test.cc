// Tests of the Ceres speed model: monotone by construction, close to
// monotone data, robust to an outlying bin, weighted by window counts.
#include "lostplot/calib/speed_model.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

namespace lostplot::calib {
namespace {

TEST(SpeedModelTest, FitsMonotoneDataAndStaysMonotone) {
  if (!SpeedModelAvailable()) GTEST_SKIP() << "built without Ceres";
  // A saturating rise 10 -> 30 Hz with a wiggle that is not monotone.
  std::vector<CurvePoint> points;
  for (int b = 0; b < 20; ++b) {
    const double s = 0.05 + 0.1 * b;
    points.push_back({s, 10.0 + 20.0 * (1.0 - std::exp(-s)) +
                             0.3 * std::sin(9.0 * s), 50.0});
  }
  MonotoneCurve curve;
  double rms = 0.0;
  CurveFitOptions options;
  ASSERT_TRUE(FitMonotoneCurve(points, options, &curve, &rms).ok());
  EXPECT_EQ(curve.direction, 1);
  EXPECT_LT(rms, 0.5);
  double previous = -INFINITY;
  for (double s = -1.0; s < 5.0; s += 0.01) {
    const double y = curve.Evaluate(s);
    EXPECT_GE(y, previous - 1e-12) << s;
    previous = y;
  }
  for (double inc : curve.increments) EXPECT_GE(inc, 0.0);
  // Beyond the data it flattens: no runaway extrapolation.
  EXPECT_LT(curve.Evaluate(10.0), 30.0 + 2.0);
}

TEST(SpeedModelTest, FallingDataGetsANonIncreasingCurve) {
  if (!SpeedModelAvailable()) GTEST_SKIP() << "built without Ceres";
  // The relative cut-off of real flights: high at hover, falling with speed.
  std::vector<CurvePoint> points;
  for (int b = 0; b < 15; ++b) {
    const double s = 0.05 + 0.1 * b;
    points.push_back({s, 8.0 + 30.0 * std::exp(-2.0 * s), 100.0});
  }
  MonotoneCurve curve;
  double rms = 0.0;
  ASSERT_TRUE(FitMonotoneCurve(points, CurveFitOptions{}, &curve, &rms).ok());
  EXPECT_EQ(curve.direction, -1);
  EXPECT_LT(rms, 2.0);
  for (double s = 0.0; s < 3.0; s += 0.01) {
    EXPECT_LE(curve.Evaluate(s + 0.01), curve.Evaluate(s) + 1e-12) << s;
  }
  // Rising only: the best non-decreasing curve is flat and fits far worse.
  CurveFitOptions up_only;
  up_only.either_direction = false;
  MonotoneCurve up;
  double up_rms = 0.0;
  ASSERT_TRUE(FitMonotoneCurve(points, up_only, &up, &up_rms).ok());
  EXPECT_EQ(up.direction, 1);
  EXPECT_GT(up_rms, 3.0 * rms);
}

TEST(SpeedModelTest, HuberLossResistsAnOutlyingBin) {
  if (!SpeedModelAvailable()) GTEST_SKIP() << "built without Ceres";
  std::vector<CurvePoint> points;
  for (int b = 0; b < 12; ++b) points.push_back({0.05 + 0.1 * b, 8.0, 100.0});
  points[6].value = 40.0;  // one bin far off
  MonotoneCurve curve;
  double rms = 0.0;
  CurveFitOptions options;
  options.huber_scale = 1.0;
  ASSERT_TRUE(FitMonotoneCurve(points, options, &curve, &rms).ok());
  EXPECT_NEAR(curve.Evaluate(0.15), 8.0, 1.0);
  // A monotone fit cannot drop after the outlier, but the loss keeps the
  // jump small compared with least squares' pull.
  EXPECT_LT(curve.Evaluate(1.0), 16.0);
}

TEST(SpeedModelTest, WeightsByWindowCount) {
  if (!SpeedModelAvailable()) GTEST_SKIP() << "built without Ceres";
  // Two conflicting values at the same speed: the heavy one wins.
  std::vector<CurvePoint> points = {{0.5, 10.0, 1000.0}, {0.5, 20.0, 1.0}};
  MonotoneCurve curve;
  double rms = 0.0;
  ASSERT_TRUE(FitMonotoneCurve(points, CurveFitOptions{}, &curve, &rms).ok());
  EXPECT_NEAR(curve.Evaluate(0.5), 10.0, 0.2);
}

TEST(SpeedModelTest, RejectsBadInput) {
  MonotoneCurve curve;
  double rms = 0.0;
  EXPECT_FALSE(FitMonotoneCurve({}, CurveFitOptions{}, &curve, &rms).ok());
  EXPECT_FALSE(
      FitMonotoneCurve({{0.1, NAN, 1.0}}, CurveFitOptions{}, &curve, &rms).ok());
  CurveFitOptions bad;
  bad.knots = 0;
  EXPECT_FALSE(bad.Validate().ok());
}

}  // namespace
}  // namespace lostplot::calib
