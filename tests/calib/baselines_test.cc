#include "lostplot/calib/baselines.h"

#include <gtest/gtest.h>

#include <cmath>

#include "lostplot/calib/comparison.h"

namespace lostplot::calib {
namespace {

// A 100 Hz stream of 2 s at rest with covariance and NIS columns.
VelocityStream QuietStream() {
  VelocityStream s;
  s.source = "quiet.csv";
  s.extra_names = {"var_vx", "var_vy", "var_vz", "nis", "nis_dof"};
  s.extra_columns.assign(5, {});
  for (int i = 0; i < 200; ++i) {
    s.Append(i * 0.01, 0.5, 0.0, 0.0);
    s.extra_columns[0].push_back(1e-4);
    s.extra_columns[1].push_back(1e-4);
    s.extra_columns[2].push_back(2e-4);
    // An update every 5 samples, NIS 2, 3 + i/5 ... (changes each update).
    s.extra_columns[3].push_back(2.0 + (i / 5) % 2);
    s.extra_columns[4].push_back(3.0);
  }
  return s;
}

TEST(BaselinesTest, ChiSquareQuantileMatchesScipy) {
  // scipy.stats.chi2.ppf(0.95, dof)
  EXPECT_NEAR(ChiSquareQuantile(0.95, 3), 7.814727903251179, 1e-12);
  EXPECT_NEAR(ChiSquareQuantile(0.95, 6), 12.591587243743977, 1e-12);
  EXPECT_NEAR(ChiSquareQuantile(0.95, 18), 28.869299430392623, 1e-11);
}

TEST(BaselinesTest, CovarianceIsTheWindowMaxOfThreeSigma) {
  VelocityStream s = QuietStream();
  s.extra_columns[2][150] = 0.0398;  // one sample with sigma^2 sum 0.04
  std::vector<double> scores;
  ASSERT_TRUE(BaselineWindowScores(s, BaselineKind::kCovariance,
                                   {1.0, 1.49, 1.55, 1.7}, 0.1, &scores).ok());
  EXPECT_NEAR(scores[0], 3.0 * std::sqrt(4e-4), 1e-12);
  EXPECT_NEAR(scores[1], 3.0 * std::sqrt(4e-4), 1e-12);  // (1.39, 1.49]
  EXPECT_NEAR(scores[2], 3.0 * std::sqrt(0.04), 1e-9);   // (1.45, 1.55]
  EXPECT_NEAR(scores[3], 3.0 * std::sqrt(4e-4), 1e-12);  // (1.6, 1.7]
}

TEST(BaselinesTest, NisSumsTheWindowsUpdatesOverTheirChiSquareQuantile) {
  const VelocityStream s = QuietStream();
  std::vector<double> scores;
  // (0.995, 1.095] holds samples 100..109: updates at 100 (NIS 2) and 105
  // (NIS 3), 6 degrees of freedom in all.
  ASSERT_TRUE(BaselineWindowScores(s, BaselineKind::kNis, {1.095}, 0.1,
                                   &scores).ok());
  EXPECT_NEAR(scores[0], 5.0 / 12.591587243743977, 1e-12);
  // A window of one sample without an update takes the latest before it.
  ASSERT_TRUE(BaselineWindowScores(s, BaselineKind::kNis, {1.02}, 0.005,
                                   &scores).ok());
  EXPECT_NEAR(scores[0], 2.0 / 7.814727903251179, 1e-12);
}

TEST(BaselinesTest, JumpIsTheLargestSampleToSampleChange) {
  VelocityStream s = QuietStream();
  s.vx_mps[120] = 0.5 + 0.3;
  s.vy_mps[120] = 0.4;  // |(0.3, 0.4, 0)| = 0.5 in and out
  std::vector<double> scores;
  ASSERT_TRUE(BaselineWindowScores(s, BaselineKind::kJump, {1.1, 1.25}, 0.1,
                                   &scores).ok());
  EXPECT_NEAR(scores[0], 0.0, 1e-15);
  EXPECT_NEAR(scores[1], 0.5, 1e-12);
}

TEST(BaselinesTest, MissingColumnsAreNamed) {
  VelocityStream s;
  s.source = "real.ulg";
  s.Append(0, 0, 0, 0);
  std::string missing;
  EXPECT_FALSE(BaselineAvailable(s, BaselineKind::kCovariance, &missing));
  EXPECT_EQ(missing, "var_vx,var_vy,var_vz");
  EXPECT_FALSE(BaselineAvailable(s, BaselineKind::kNis, &missing));
  EXPECT_EQ(missing, "nis,nis_dof");
  EXPECT_TRUE(BaselineAvailable(s, BaselineKind::kJump, &missing));
  std::vector<double> scores;
  const Status status =
      BaselineWindowScores(s, BaselineKind::kNis, {0.0}, 0.1, &scores);
  ASSERT_FALSE(status.ok());
  EXPECT_NE(status.message().find("real.ulg"), std::string::npos);
  EXPECT_NE(status.message().find("nis,nis_dof"), std::string::npos);
}

TEST(ComparisonTest, ByFaultGivesEachDetectorsRecallAndLatency) {
  // Two inputs; windows every 0.1 s. Input 0 has a 'spikes' event of 4
  // windows, input 1 a 'drift' event of 3 windows.
  ComparisonWindows w;
  auto add = [&](int input, double t, int8_t label, const char* fault) {
    w.input.push_back(input);
    w.t_end_s.push_back(t);
    w.label.push_back(label);
    w.fault.push_back(fault);
    w.spectral_score.push_back(0);
    w.spectral_threshold.push_back(1);
    w.spectral_flagged.push_back(0);
  };
  for (int i = 1; i <= 10; ++i) {
    const bool faulty = i >= 4 && i <= 7;
    add(0, i * 0.1, faulty ? kLabelFaulty : kLabelHealthy, faulty ? "spikes" : "");
  }
  for (int i = 1; i <= 10; ++i) {
    const bool faulty = i >= 2 && i <= 4;
    add(1, i * 0.1, faulty ? kLabelFaulty : kLabelHealthy, faulty ? "drift" : "");
  }
  DetectorScores a{"a", 0.5, std::vector<double>(20, 0.0), std::vector<uint8_t>(20, 0)};
  // a flags the 2nd and 3rd spikes windows and nothing of the drift.
  a.flagged[4] = a.flagged[5] = 1;
  DetectorScores b{"b", 0.5, std::vector<double>(20, 0.0), std::vector<uint8_t>(20, 0)};
  b.flagged[11] = 1;  // the first drift window
  const auto rows = BreakDownByFault(w, {a, b}, EventOptions{});
  ASSERT_EQ(rows.size(), 2u);
  EXPECT_EQ(rows[0].fault, "drift");
  EXPECT_EQ(rows[0].faulty_windows, 3);
  EXPECT_DOUBLE_EQ(rows[0].recall[0], 0.0);
  EXPECT_DOUBLE_EQ(rows[0].recall[1], 1.0 / 3.0);
  EXPECT_EQ(rows[0].detected[1], 1);
  EXPECT_NEAR(rows[0].median_latency_s[1], 0.1, 1e-9);
  EXPECT_TRUE(std::isnan(rows[0].median_latency_s[0]));
  EXPECT_EQ(rows[1].fault, "spikes");
  EXPECT_DOUBLE_EQ(rows[1].recall[0], 0.5);
  EXPECT_EQ(rows[1].events[0], 1);
  EXPECT_NEAR(rows[1].median_latency_s[0], 0.2, 1e-9);
  const auto summaries = SummarizeDetectors(w, {a, b}, EventOptions{});
  EXPECT_EQ(summaries[0].events.count, 2);
  EXPECT_EQ(summaries[0].events.detected, 1);
  EXPECT_NEAR(summaries[0].metrics.recall, 2.0 / 7.0, 1e-12);
}

}  // namespace
}  // namespace lostplot::calib
