#include "lostplot/sim/labels.h"

#include <gtest/gtest.h>

#include <cmath>

namespace lostplot::sim {
namespace {

// A 100 Hz stream whose estimate is off by `error(t)` along x.
VelocityStream StreamWithError(double (*error)(double)) {
  VelocityStream s;
  for (int i = 0; i < 100; ++i) {
    const double t = 0.005 + i * 0.01;  // 10 samples per 0.1 s window
    s.t_s.push_back(t);
    s.vx_true_mps.push_back(1.0);
    s.vy_true_mps.push_back(0.0);
    s.vz_true_mps.push_back(0.0);
    s.vx_mps.push_back(1.0 + error(t));
    s.vy_mps.push_back(0.0);
    s.vz_mps.push_back(0.0);
  }
  return s;
}

TEST(LabelsTest, WindowIsFaultyWhenMeanErrorExceedsThreshold) {
  // GIVEN an error of 0.3 m/s in [0.3, 0.5) s and 0.1 m/s elsewhere
  VelocityStream s =
      StreamWithError([](double t) { return t >= 0.3 && t < 0.5 ? 0.3 : 0.1; });
  // WHEN labelled
  const LabelCounts counts = LabelStream(&s);
  // THEN exactly windows 3 and 4 of 10 are faulty, every sample labelled
  EXPECT_EQ(counts.windows, 10u);
  EXPECT_EQ(counts.faulty, 2u);
  for (std::size_t i = 0; i < s.size(); ++i) {
    EXPECT_EQ(s.label[i],
              s.t_s[i] >= 0.3 && s.t_s[i] < 0.5 ? kLabelFaulty : kLabelHealthy)
        << "t = " << s.t_s[i];
  }
}

TEST(LabelsTest, MeanNotMaximumDecides) {
  // GIVEN one sample in each window off by 1 m/s (mean 0.1 m/s)
  VelocityStream s = StreamWithError(
      [](double t) { return static_cast<int>(t * 100) % 10 == 0 ? 1.0 : 0.0; });
  // WHEN labelled THEN no window is faulty
  EXPECT_EQ(LabelStream(&s).faulty, 0u);
  // AND the RMSE sees the errors: sqrt(0.1 * 1^2)
  EXPECT_NEAR(VelocityRmse(s), std::sqrt(0.1), 1e-12);
}

}  // namespace
}  // namespace lostplot::sim
