// Tests of the evaluator: PR-AUC against sklearn's golden values (ties and
// edge cases included), the PR curve, binary metrics, best F1 and events.
#include "lostplot/calib/evaluator.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <string>
#include <vector>

#include "lostplot/detector/stream.h"
#include "test_util.h"

namespace lostplot::calib {
namespace {

struct Case {
  std::vector<double> scores;
  std::vector<int8_t> labels;
};

Case ReadCase(int n) {
  const testing::CsvTable t = testing::ReadCsvTable(
      testing::TestDataPath("golden/prauc_case" + std::to_string(n) + ".csv"));
  Case c;
  for (const auto& row : t.rows) {
    c.scores.push_back(row[t.Column("score")]);
    c.labels.push_back(static_cast<int8_t>(row[t.Column("label")]));
  }
  return c;
}

TEST(EvaluatorTest, AveragePrecisionEqualsSklearnOnGoldenCases) {
  const testing::CsvTable expected =
      testing::ReadCsvTable(testing::TestDataPath("golden/prauc_expected.csv"));
  ASSERT_EQ(expected.rows.size(), 8u);
  for (const auto& row : expected.rows) {
    const int n = static_cast<int>(row[expected.Column("case")]);
    const Case c = ReadCase(n);
    ASSERT_EQ(c.scores.size(), row[expected.Column("windows")]) << n;
    const double ap = AveragePrecision(c.scores, c.labels);
    EXPECT_NEAR(ap, row[expected.Column("average_precision")], 1e-12)
        << "case " << n;
  }
}

TEST(EvaluatorTest, PrCurveEqualsSklearnWithTies) {
  const Case c = ReadCase(2);
  const PrCurve curve = PrecisionRecallCurve(c.scores, c.labels);
  const testing::CsvTable golden =
      testing::ReadCsvTable(testing::TestDataPath("golden/prauc_case2_curve.csv"));
  ASSERT_EQ(curve.precision.size(), golden.rows.size());
  ASSERT_EQ(curve.threshold.size() + 1, golden.rows.size());
  for (std::size_t i = 0; i < golden.rows.size(); ++i) {
    if (i < curve.threshold.size()) {
      EXPECT_EQ(curve.threshold[i], golden.rows[i][0]) << i;
    }
    EXPECT_NEAR(curve.precision[i], golden.rows[i][1], 1e-15) << i;
    EXPECT_NEAR(curve.recall[i], golden.rows[i][2], 1e-15) << i;
  }
}

TEST(EvaluatorTest, PerfectAndRandomClassifiers) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<double> perfect, random;
  std::vector<int8_t> labels;
  int positives = 0;
  for (int i = 0; i < 20000; ++i) {
    const bool faulty = u(rng) < 0.2;
    positives += faulty;
    labels.push_back(faulty ? kLabelFaulty : kLabelHealthy);
    perfect.push_back(faulty ? 1.0 + u(rng) : u(rng));
    random.push_back(u(rng));
  }
  EXPECT_NEAR(AveragePrecision(perfect, labels), 1.0, 1e-12);
  // A random score's AP is about the positive fraction.
  EXPECT_NEAR(AveragePrecision(random, labels), positives / 20000.0, 0.01);
  // Unknown labels and NaN scores are left out.
  labels.push_back(kLabelUnknown);
  perfect.push_back(-5.0);
  labels.push_back(kLabelHealthy);
  perfect.push_back(NAN);
  EXPECT_NEAR(AveragePrecision(perfect, labels), 1.0, 1e-12);
  EXPECT_TRUE(std::isnan(AveragePrecision({}, {})));
}

TEST(EvaluatorTest, BinaryMetricsAndBestF1) {
  // 4 faulty, 6 healthy; flagged: 3 true positives, 1 false positive.
  const std::vector<int8_t> labels = {1, 1, 1, 1, 0, 0, 0, 0, 0, 0, -1};
  const std::vector<uint8_t> flagged = {1, 1, 1, 0, 1, 0, 0, 0, 0, 0, 1};
  const BinaryMetrics m = ComputeBinaryMetrics(labels, flagged);
  EXPECT_EQ(m.windows, 10);
  EXPECT_EQ(m.positives, 4);
  EXPECT_EQ(m.true_positives, 3);
  EXPECT_EQ(m.false_positives, 1);
  EXPECT_DOUBLE_EQ(m.precision, 0.75);
  EXPECT_DOUBLE_EQ(m.recall, 0.75);
  EXPECT_DOUBLE_EQ(m.f1, 0.75);
  EXPECT_DOUBLE_EQ(m.false_positive_rate, 1.0 / 6.0);
  // Scores: positives 0.9, 0.8, 0.3; negatives 0.85, 0.1, 0.2.
  const std::vector<double> scores = {0.9, 0.8, 0.3, 0.85, 0.1, 0.2};
  const std::vector<int8_t> l2 = {1, 1, 1, 0, 0, 0};
  const BestF1 best = BestF1Point(PrecisionRecallCurve(scores, l2));
  // At >= 0.3: 3 TP, 1 FP -> P 0.75, R 1, F1 6/7 (the best).
  EXPECT_EQ(best.threshold, 0.3);
  EXPECT_DOUBLE_EQ(best.precision, 0.75);
  EXPECT_DOUBLE_EQ(best.recall, 1.0);
  EXPECT_NEAR(best.f1, 6.0 / 7.0, 1e-15);
  // No positive: no operating point.
  EXPECT_TRUE(std::isnan(BestF1Point(PrecisionRecallCurve({0.1}, {0})).threshold));
}

TEST(EvaluatorTest, EventsLatencyAndGrace) {
  // Windows every 0.1 s from t = 1.0 s; events at windows 5-9 and 20-21 and
  // 40; flags at window 7 (latency 0.3 s from the onset 1.4 s) and at window
  // 31 (more than 1 s after the second event's end 3.1 s: not detected);
  // the third event is detected by a flag 0.5 s after its end.
  std::vector<double> t;
  std::vector<int8_t> labels;
  std::vector<uint8_t> flagged;
  for (int i = 0; i < 50; ++i) {
    t.push_back(1.0 + 0.1 * i);
    const bool faulty = (i >= 5 && i <= 9) || i == 20 || i == 21 || i == 40;
    labels.push_back(faulty ? kLabelFaulty : kLabelHealthy);
    flagged.push_back(i == 7 || i == 33 || i == 45);
  }
  const EventMetrics e = ComputeEventMetrics(t, labels, flagged, EventOptions{});
  ASSERT_EQ(e.count, 3);
  EXPECT_EQ(e.detected, 2);
  EXPECT_NEAR(e.events[0].onset_s, 1.4, 1e-12);
  EXPECT_NEAR(e.events[0].end_s, 1.9, 1e-12);
  EXPECT_NEAR(e.events[0].latency_s, 0.3, 1e-12);
  EXPECT_FALSE(e.events[1].detected);
  EXPECT_TRUE(e.events[2].detected);
  EXPECT_NEAR(e.events[2].latency_s, 0.6, 1e-12);
  EXPECT_NEAR(e.median_latency_s, 0.45, 1e-12);
  EXPECT_NEAR(e.p90_latency_s, 0.3 + 0.9 * 0.3, 1e-12);
  // An unknown window or a time gap splits a run.
  labels[7] = kLabelUnknown;
  EXPECT_EQ(ComputeEventMetrics(t, labels, flagged, EventOptions{}).count, 4);
}

TEST(EvaluatorTest, PercentileInterpolatesLikeNumpy) {
  EXPECT_DOUBLE_EQ(Percentile({3.0, 1.0, 2.0, 4.0}, 50.0), 2.5);
  EXPECT_DOUBLE_EQ(Percentile({1.0, 2.0, 3.0, 4.0, 5.0}, 90.0), 4.6);
  EXPECT_TRUE(std::isnan(Percentile({}, 50.0)));
}

}  // namespace
}  // namespace lostplot::calib
