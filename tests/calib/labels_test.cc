// Tests of the consensus of three or more estimators (the labelling rule
// itself: tests/detector/label_rule_test.cc).
#include "lostplot/calib/labels.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

namespace lostplot::calib {
namespace {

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
