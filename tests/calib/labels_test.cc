// Tests of the labelers: the truth rule, window labels from per-sample
// labels (majority), and the consensus of three or more estimators.
#include "lostplot/calib/labels.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

namespace lostplot::calib {
namespace {

// 100 Hz for `seconds`, vx = 1 m/s; truth off by `error(t)` in vx.
template <typename Error>
VelocityStream WithTruth(double seconds, Error error) {
  VelocityStream s;
  for (int i = 0; i < static_cast<int>(seconds * 100); ++i) {
    const double t = 10.0 + i * 0.01;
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

TEST(LabelsTest, TruthRuleOnTenthSecondWindows) {
  // Error 0.3 m/s during [11.0, 11.3), 0.05 elsewhere.
  const VelocityStream s = WithTruth(2.0, [](double t) {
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

TEST(LabelsTest, WindowLabelFromSampleLabelsByMajority) {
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

// An estimator at `rate_hz` starting at `t0`: vx = sin(t) plus `offset(t)`.
template <typename Offset>
VelocityStream Estimator(double rate_hz, double t0, Offset offset) {
  VelocityStream s;
  for (int i = 0; t0 + i / rate_hz < 30.0; ++i) {
    const double t = t0 + i / rate_hz;
    s.Append(t, std::sin(t) + offset(t), 0.5, 0.0);
  }
  return s;
}

TEST(LabelsTest, ConsensusFindsTheEstimatorThatDisagrees) {
  // Three estimators at 200, 100 and 30 Hz with different start times. B is
  // off by 1 m/s during [10, 12); during [20, 21) all three disagree.
  const auto none = [](double) { return 0.0; };
  const VelocityStream a = Estimator(200.0, 0.0, [](double t) {
    return t >= 20 && t < 21 ? 2.0 : 0.0;
  });
  const VelocityStream b = Estimator(100.0, 0.003, [](double t) {
    return (t >= 10 && t < 12) || (t >= 20 && t < 21) ? 1.0 : 0.0;
  });
  const VelocityStream c = Estimator(30.0, 0.011, none);
  std::vector<std::vector<int8_t>> labels;
  ConsensusSummary summary;
  const Status status = ConsensusLabels({&a, &b, &c}, LabelOptions{}, &labels,
                                        &summary);
  ASSERT_TRUE(status.ok()) << status.message();
  ASSERT_EQ(labels.size(), 3u);
  auto label_at = [](const VelocityStream& s, const std::vector<int8_t>& l,
                     double t) {
    for (std::size_t i = 0; i < s.size(); ++i) {
      if (s.t_s[i] >= t) return l[i];
    }
    return int8_t{-2};
  };
  EXPECT_EQ(label_at(b, labels[1], 11.0), kLabelFaulty);
  EXPECT_EQ(label_at(a, labels[0], 11.0), kLabelHealthy);
  EXPECT_EQ(label_at(c, labels[2], 11.0), kLabelHealthy);
  EXPECT_EQ(label_at(b, labels[1], 5.0), kLabelHealthy);
  EXPECT_EQ(label_at(a, labels[0], 20.5), kLabelUnknown);
  EXPECT_EQ(label_at(b, labels[1], 20.5), kLabelUnknown);
  EXPECT_EQ(label_at(c, labels[2], 20.5), kLabelUnknown);
  // About 20 faulty windows for B (2 s) and 10 unknown (1 s).
  EXPECT_NEAR(summary.faulty[1], 20, 1);
  EXPECT_NEAR(summary.unknown_windows, 10, 1);
  EXPECT_EQ(summary.faulty[0], 0);
  // Samples before the common span (A starts earliest) are unknown.
  EXPECT_EQ(labels[0][0], kLabelUnknown);
}

TEST(LabelsTest, ConsensusNeedsThreeEstimatorsSharingTime) {
  const auto none = [](double) { return 0.0; };
  const VelocityStream a = Estimator(100.0, 0.0, none);
  std::vector<std::vector<int8_t>> labels;
  ConsensusSummary summary;
  Status s = ConsensusLabels({&a, &a}, LabelOptions{}, &labels, &summary);
  EXPECT_NE(s.message().find("three or more"), std::string::npos) << s.message();
  VelocityStream late;
  for (int i = 0; i < 100; ++i) late.Append(100.0 + i * 0.01, 0, 0, 0);
  s = ConsensusLabels({&a, &a, &late}, LabelOptions{}, &labels, &summary);
  EXPECT_EQ(s.code(), StatusCode::kInputError);
  EXPECT_NE(s.message().find("share less than one label window"),
            std::string::npos) << s.message();
}

}  // namespace
}  // namespace lostplot::calib
