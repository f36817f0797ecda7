// Tests of the labelling rule: which samples a label judges (window labels
// on (t_end - W, t_end], row labels on tiles of a grid), the live labeler
// equal to the whole-stream one, and unknown errors.
#include "lostplot/detector/labels.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <vector>

namespace lostplot {
namespace {

// 100 Hz from t0, vx = 1 m/s; the truth is off by `error(t)` in vx.
template <typename Error>
VelocityStream WithTruth(double t0_s, int samples, Error error) {
  VelocityStream s;
  for (int i = 0; i < samples; ++i) {
    const double t = t0_s + i * 0.01;
    s.t_s.push_back(t);
    s.vx_mps.push_back(1.0);
    s.vy_mps.push_back(0.0);
    s.vz_mps.push_back(0.0);
    s.vx_true_mps.push_back(1.0 - error(t));
    s.vy_true_mps.push_back(0.0);
    s.vz_true_mps.push_back(0.0);
  }
  return s;
}

TEST(LabelRuleTest, ErrorNormAndTheTwoRules) {
  EXPECT_DOUBLE_EQ(VelocityErrorMps(1.0, 2.0, 3.0, 1.0, -2.0, 0.0), 5.0);
  // Majority of a label column; unknown without samples.
  EXPECT_EQ(LabelOfColumn(10, 6, 0), kLabelFaulty);
  EXPECT_EQ(LabelOfColumn(10, 5, 0), kLabelHealthy);
  EXPECT_EQ(LabelOfColumn(10, 2, 6), kLabelUnknown);
  EXPECT_EQ(LabelOfColumn(0, 0, 0), kLabelUnknown);
  // Mean error against 0.2 m/s; unknown without a known sample.
  const LabelOptions options;
  EXPECT_EQ(LabelOfTruth(2.1, 10, options), kLabelFaulty);
  EXPECT_EQ(LabelOfTruth(2.0, 10, options), kLabelHealthy);
  EXPECT_EQ(LabelOfTruth(0.0, 0, options), kLabelUnknown);
  EXPECT_DOUBLE_EQ(LabelTimeEpsilonS(100.0), 1e-4);
  EXPECT_EQ(LabelTimeEpsilonS(0.0), 0.0);
}

TEST(LabelRuleTest, TruthRuleOnTenthSecondWindows) {
  // Error 0.3 m/s during [11.0, 11.3), 0.05 elsewhere.
  const VelocityStream s = WithTruth(10.0, 200, [](double t) {
    return t >= 11.0 - 1e-9 && t < 11.3 - 1e-9 ? 0.3 : 0.05;
  });
  std::vector<int8_t> labels;
  ASSERT_TRUE(TruthLabels(s, LabelOptions{}, &labels).ok());
  ASSERT_EQ(labels.size(), s.size());
  for (std::size_t i = 0; i < s.size(); ++i) {
    const bool faulty = i >= 100 && i < 130;
    EXPECT_EQ(labels[i], faulty ? kLabelFaulty : kLabelHealthy) << i;
  }
  // The analysis-window view: the 0.1 s window ending at t_end.
  const WindowLabeler labeler(s, LabelOptions{});
  EXPECT_EQ(labeler.source(), LabelSource::kTruth);
  EXPECT_EQ(labeler.LabelEnding(s.t_s[109]), kLabelFaulty);   // (10.99, 11.09]
  EXPECT_EQ(labeler.LabelEnding(s.t_s[99]), kLabelHealthy);   // (10.89, 10.99]
  EXPECT_EQ(labeler.LabelEnding(s.t_s[129]), kLabelFaulty);
  EXPECT_EQ(labeler.LabelEnding(s.t_s[139]), kLabelHealthy);
  // Mixed windows go by the mean: 5 x 0.3 + 5 x 0.05 -> 0.175 (healthy),
  // 7 x 0.3 + 3 x 0.05 -> 0.225 (faulty).
  EXPECT_EQ(labeler.LabelEnding(s.t_s[104]), kLabelHealthy);
  EXPECT_EQ(labeler.LabelEnding(s.t_s[106]), kLabelFaulty);
  EXPECT_EQ(labeler.LabelEnding(100.0), kLabelUnknown);       // no sample
  VelocityStream none = s;
  none.vx_true_mps.clear();
  none.vy_true_mps.clear();
  none.vz_true_mps.clear();
  EXPECT_FALSE(TruthLabels(none, LabelOptions{}, &labels).ok());
  EXPECT_EQ(WindowLabeler(none, LabelOptions{}).LabelEnding(11.0), kLabelUnknown);
}

TEST(LabelRuleTest, WindowLabelFromSampleLabelsByMajority) {
  VelocityStream s;
  for (int i = 0; i < 100; ++i) s.Append(i * 0.01, 0.0, 0.0, 0.0);
  s.label.assign(100, kLabelHealthy);
  // Window (0.49, 0.59] = samples 50..59: 6 faulty -> faulty.
  for (int i = 50; i < 56; ++i) s.label[i] = kLabelFaulty;
  // Window (0.69, 0.79] = samples 70..79: 5 faulty, 5 healthy -> healthy.
  for (int i = 70; i < 75; ++i) s.label[i] = kLabelFaulty;
  // Window (0.89, 0.99] = samples 90..99: 6 unknown -> unknown.
  for (int i = 90; i < 96; ++i) s.label[i] = kLabelUnknown;
  const WindowLabeler labeler(s, LabelOptions{});
  EXPECT_EQ(labeler.source(), LabelSource::kColumn);
  EXPECT_EQ(labeler.LabelEnding(0.59), kLabelFaulty);
  EXPECT_EQ(labeler.LabelEnding(0.79), kLabelHealthy);
  EXPECT_EQ(labeler.LabelEnding(0.99), kLabelUnknown);
  EXPECT_EQ(labeler.LabelEnding(0.29), kLabelHealthy);
}

TEST(LabelRuleTest, RowLabelsTileTheClockFromTheGridOrigin) {
  // GIVEN a stream from t = 10.005 with an error of 0.3 m/s in [10.3, 10.5)
  const VelocityStream s = WithTruth(10.005, 100, [](double t) {
    return t >= 10.3 && t < 10.5 ? 0.3 : 0.0;
  });
  // WHEN tiled on multiples of 0.1 s without slack (the simulator's grid)
  LabelGrid grid;
  std::vector<int8_t> labels;
  LabelCounts counts;
  ASSERT_TRUE(RowLabels(s, LabelOptions{}, grid, &labels, &counts).ok());
  // THEN every tile of 0.1 s is one window, two of ten faulty, and every
  // sample takes its tile's label
  EXPECT_EQ(counts.windows, 10u);
  EXPECT_EQ(counts.faulty, 2u);
  for (std::size_t i = 0; i < s.size(); ++i) {
    const double tile = std::floor(s.t_s[i] / 0.1);
    EXPECT_EQ(labels[i], tile == 103.0 || tile == 104.0 ? kLabelFaulty : kLabelHealthy)
        << "t = " << s.t_s[i];
  }
  // AND a row label and the window label of that tile's last sample agree
  const WindowLabeler labeler(s, LabelOptions{});
  EXPECT_EQ(labeler.LabelEnding(10.395), labels[39]);
  EXPECT_EQ(labeler.LabelEnding(10.495), labels[49]);
  EXPECT_EQ(labeler.LabelEnding(10.595), labels[59]);
}

TEST(LabelRuleTest, NonFiniteErrorsAreUnknownSamples) {
  VelocityStream s = WithTruth(0.0, 30, [](double) { return 0.5; });
  for (int i = 10; i < 20; ++i) {
    s.vx_true_mps[i] = std::numeric_limits<double>::quiet_NaN();
  }
  std::vector<int8_t> labels;
  LabelGrid grid;
  grid.epsilon_s = 1e-4;
  ASSERT_TRUE(RowLabels(s, LabelOptions{}, grid, &labels, nullptr).ok());
  EXPECT_EQ(labels[5], kLabelFaulty);
  EXPECT_EQ(labels[15], kLabelUnknown);
  EXPECT_EQ(WindowLabeler(s, LabelOptions{}).LabelEnding(0.19), kLabelUnknown);
}

// The live labeler, fed one row at a time, labels every window ending at a
// sample as the whole-stream labeler does.
TEST(LabelRuleTest, LiveLabelerEqualsWindowLabeler) {
  for (const bool column : {false, true}) {
    VelocityStream s = WithTruth(3.0, 600, [](double t) {
      // No window mean lies on the threshold (whole-stream prefix sums and
      // live sums round differently).
      return std::fmod(t, 0.7) < 0.25 ? 0.33 : 0.04;
    });
    if (column) {
      for (std::size_t i = 0; i < s.size(); ++i) {
        s.label.push_back(i % 7 == 0 ? kLabelUnknown
                                     : (i % 50 < 27 ? kLabelFaulty : kLabelHealthy));
      }
    }
    const WindowLabeler whole(s, LabelOptions{});
    LiveWindowLabeler live(LabelOptions{}, whole.source(), 100.0);
    int faulty = 0;
    for (std::size_t i = 0; i < s.size(); ++i) {
      live.Add(s.t_s[i], column ? s.label[i] : kLabelUnknown,
               VelocityErrorMps(s, i));
      const int8_t expected = whole.LabelEnding(s.t_s[i]);
      ASSERT_EQ(live.LabelEnding(s.t_s[i]), expected) << "t = " << s.t_s[i];
      faulty += expected == kLabelFaulty;
    }
    EXPECT_GT(faulty, 50);  // The comparison saw both labels.
  }
}

TEST(LabelRuleTest, OptionsNameTheirFields) {
  LabelOptions options;
  options.window_s = 0.0;
  EXPECT_EQ(options.Validate().message(), "label window_s must be in (0, 60] s, got 0");
  options = LabelOptions{};
  options.error_threshold_mps = -1.0;
  EXPECT_EQ(options.Validate().message(),
            "label error_threshold_mps must be in (0, 1000] m/s, got -1");
}

}  // namespace
}  // namespace lostplot
