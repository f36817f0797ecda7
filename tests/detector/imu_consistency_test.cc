#include "lostplot/detector/imu_consistency.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>

#include "alloc_counter.h"
#include "lostplot/detector/stream.h"
#include "test_util.h"

namespace lostplot {
namespace {

constexpr double kG = 9.80665;

ImuSeries ReadImu(const std::string& path) {
  const testing::CsvTable table = testing::ReadCsvTable(path);
  ImuSeries imu;
  imu.source = path;
  std::vector<double>* columns[7] = {&imu.t_s,    &imu.ax_mps2, &imu.ay_mps2,
                                     &imu.az_mps2, &imu.wx_rps, &imu.wy_rps,
                                     &imu.wz_rps};
  for (const auto& row : table.rows) {
    for (int k = 0; k < 7; ++k) columns[k]->push_back(row[k]);
  }
  return imu;
}

class ImuGoldenTest : public ::testing::TestWithParam<const char*> {};

// GIVEN numpy's residual of a rotating flight with IMU bias at another rate
// WHEN the C++ resamples the IMU and computes the residual and window scores
// THEN every interval mean, residual and score agrees to 1e-9.
TEST_P(ImuGoldenTest, EqualsNumpyOnEverySample) {
  const std::string name = GetParam();
  const std::string base = testing::TestDataPath("golden/imu_" + name);
  VelocityStream stream;
  Status status = ReadStreamCsv(base + "_stream.csv", &stream);
  ASSERT_TRUE(status.ok()) << status.message();
  const ImuSeries imu = ReadImu(base + "_imu.csv");
  ASSERT_GT(imu.size(), 10u);
  status = ResampleImuToStamps(imu, 2.5, &stream);
  ASSERT_TRUE(status.ok()) << status.message();
  ASSERT_TRUE(HasImuColumns(stream, nullptr));
  std::vector<double> r[3], power;
  status = ComputeImuResidual(stream, ImuResidualOptions(), 2.5, r, &power);
  ASSERT_TRUE(status.ok()) << status.message();

  const testing::CsvTable expected = testing::ReadCsvTable(base + "_expected.csv");
  ASSERT_EQ(expected.rows.size(), stream.size());
  for (std::size_t i = 0; i < stream.size(); ++i) {
    for (int k = 0; k < 6; ++k) {
      const double got = (*stream.FindExtra(kImuColumns[k]))[i];
      EXPECT_NEAR(got, expected.rows[i][1 + k], 1e-9 * (1 + std::fabs(got)))
          << name << " row " << i << " " << kImuColumns[k];
    }
    for (int k = 0; k < 3; ++k) {
      const double want = expected.rows[i][7 + k];
      if (i == 0) {
        EXPECT_TRUE(std::isnan(r[k][i]));
        continue;
      }
      EXPECT_NEAR(r[k][i], want, 1e-9 * (1 + std::fabs(want)))
          << name << " row " << i << " r" << k;
    }
    // The sampling power from the rows i - 2 .. i (none before row 3).
    const double want_power = expected.rows[i][10];
    if (i < 3) {
      EXPECT_TRUE(std::isnan(power[i])) << name << " row " << i;
    } else {
      EXPECT_NEAR(power[i], want_power, 1e-9 * (1e-6 + want_power))
          << name << " row " << i << " power";
    }
  }
  const testing::CsvTable scores = testing::ReadCsvTable(base + "_scores.csv");
  ASSERT_FALSE(scores.rows.empty());
  const double fs = MedianSampleRateHz(stream.t_s);
  const int n = static_cast<int>(std::lround(fs));
  // The generator's bias horizon is 3 s (K = 3 blocks).
  const int baseline = static_cast<int>(std::lround(3.0 * fs));
  ASSERT_EQ(ImuBaselineBlocks(n, baseline), 3);
  // Columns: end_index, score, its sampling floor F.
  for (const auto& row : scores.rows) {
    const auto end = static_cast<std::int64_t>(row[0]);
    const double got = ImuWindowScore(r, end, n, baseline);
    EXPECT_NEAR(got, row[1], 1e-9 * std::fabs(row[1])) << name << " end " << row[0];
    EXPECT_NEAR(ImuWindowFloor(power, end, n, baseline), row[2],
                1e-9 * std::fabs(row[2]) + 1e-24)
        << name << " end " << row[0];
  }
  // The streaming scorer gives the same scores.
  ImuWindowScorer scorer(n, baseline);
  std::size_t next = 0;
  for (std::size_t i = 0; i < stream.size() && next < scores.rows.size(); ++i) {
    const double ri[3] = {r[0][i], r[1][i], r[2][i]};
    scorer.Push(ri);
    if (static_cast<double>(i) == scores.rows[next][0]) {
      EXPECT_NEAR(scorer.Score(), scores.rows[next][1],
                  1e-9 * std::fabs(scores.rows[next][1]));
      ++next;
    }
  }
  EXPECT_EQ(next, scores.rows.size());
}

INSTANTIATE_TEST_SUITE_P(Cases, ImuGoldenTest,
                         ::testing::Values("r100_i400", "r30_i200", "r200_i200",
                                           "r10_i25_vibration"));

// A flight sampled from closed forms: hover-like circle with a constant yaw
// rate and a tilt, consistent IMU at the same stamps (interval means computed
// by fine quadrature), optional velocity offset step at t_step.
VelocityStream ConsistentCircle(double fs, double duration_s, double step_mps,
                                double bias_mps2) {
  VelocityStream s;
  s.source = "circle";
  s.extra_names = {"qw", "qx", "qy", "qz", "ax", "ay", "az", "wx", "wy", "wz"};
  s.extra_columns.assign(10, {});
  const double radius = 3.0, omega = 0.8, yaw_rate = omega;
  // World velocity and acceleration of the circle; body yaw = omega t, so in
  // the body frame v is constant (0, radius omega, 0) and the centripetal
  // acceleration points to -x body.
  const int n = static_cast<int>(duration_s * fs);
  for (int i = 0; i < n; ++i) {
    const double t = i / fs;
    const double yaw = yaw_rate * t;
    double vb[3] = {0.0, radius * omega, 0.0};
    if (t >= 0.6 * duration_s) vb[0] += step_mps;
    s.t_s.push_back(t);
    s.vx_mps.push_back(vb[0]);
    s.vy_mps.push_back(vb[1]);
    s.vz_mps.push_back(vb[2]);
    const double q[4] = {std::cos(yaw / 2), 0.0, 0.0, std::sin(yaw / 2)};
    for (int k = 0; k < 4; ++k) s.extra_columns[k].push_back(q[k]);
    // Specific force: centripetal (-r w^2 along body x) minus gravity.
    const double f[3] = {-radius * omega * omega + bias_mps2, 0.0, kG};
    for (int k = 0; k < 3; ++k) s.extra_columns[4 + k].push_back(f[k]);
    const double w[3] = {0.0, 0.0, yaw_rate};
    for (int k = 0; k < 3; ++k) s.extra_columns[7 + k].push_back(w[k]);
  }
  return s;
}

// GIVEN a consistent synthetic flight (a turning circle) with an IMU bias
// THEN the residual is the constant bias and every window scores ~ 0 (its
// mean equals the bias before it); an injected velocity step makes the
// window that holds it score as the square of the step.
TEST(ImuResidualTest, ZeroForConsistentFlightAndGrowsWithInconsistency) {
  const double fs = 100.0;
  VelocityStream good = ConsistentCircle(fs, 20.0, 0.0, 0.25);
  std::vector<double> r[3], power;
  Status status = ComputeImuResidual(good, ImuResidualOptions(), 2.5, r, &power);
  ASSERT_TRUE(status.ok()) << status.message();
  for (std::size_t i = 1; i < good.size(); ++i) {
    // w x v with v = (0, 2.4, 0), w = (0, 0, 0.8) gives -1.92 along x, which
    // the centripetal specific force explains; the bias is left.
    EXPECT_NEAR(r[0][i], -0.25, 1e-9) << i;
    EXPECT_NEAR(r[1][i], 0.0, 1e-9) << i;
    EXPECT_NEAR(r[2][i], 0.0, 1e-9) << i;
  }
  const int n = 100;
  for (std::int64_t end = n - 1; end < static_cast<std::int64_t>(good.size()); end += 10) {
    const double score = ImuWindowScore(r, end, n, 10 * n);
    // The window and its K = 10 baseline blocks of n - 1 intervals.
    if (end < 11 * (n - 1)) {
      EXPECT_TRUE(std::isnan(score)) << end;  // the baseline is not full
    } else {
      EXPECT_LT(score, 1e-20) << end;
    }
  }
  // Steps of growing size: the window holding the step scores its mean
  // against the baseline before it (the bias cancels): one interval of
  // step fs along x, and w x step along y on the 50.5 intervals after it.
  double previous = 0.0;
  for (double step : {0.01, 0.03, 0.1}) {
    VelocityStream bad = ConsistentCircle(fs, 20.0, step, 0.25);
    ASSERT_TRUE(ComputeImuResidual(bad, ImuResidualOptions(), 2.5, r, &power).ok());
    // A constant IMU: no sampling floor.
    EXPECT_EQ(ImuWindowFloor(power, 12 * 100 + 50, n, 10 * n), 0.0);
    const double score = ImuWindowScore(r, 12 * 100 + 50, n, 10 * n);
    const double mean_x = step * fs / (n - 1);
    const double mean_y = 0.8 * step * 50.5 / (n - 1);
    const double want = mean_x * mean_x + mean_y * mean_y;
    EXPECT_NEAR(score, want, 1e-9 * want);
    EXPECT_GT(score, previous);
    previous = score;
  }
}

// A 10 Hz estimator flying a circle (constant body-frame velocity, yaw
// rate and specific force) whose velocity carries its own healthy
// corrections (an Ornstein-Uhlenbeck error, 0.02 m/s, 1 s), beside a 25 Hz
// IMU log of it with white vibration of `vibration_mps2` on the specific
// force (a third of it in rad/s on the rate) that the estimator did not
// see, and a velocity step of step_mps along body x from t = 150 s.
VelocityStream VibratingCircle(double vibration_mps2, double step_mps) {
  const double fs = 10.0, imu_hz = 25.0, duration_s = 300.0;
  const double radius = 3.0, omega = 0.8;
  VelocityStream s;
  s.source = "vibrating circle";
  s.extra_names = {"qw", "qx", "qy", "qz"};
  s.extra_columns.assign(4, {});
  std::mt19937 rng(20261225);
  std::normal_distribution<double> normal(0.0, 1.0);
  const double a = std::exp(-1.0 / fs), sigma = 0.02;
  double e[3] = {0.0, 0.0, 0.0};
  const int n = static_cast<int>(duration_s * fs);
  for (int i = 0; i < n; ++i) {
    const double t = i / fs;
    for (double& x : e) x = a * x + std::sqrt(1.0 - a * a) * sigma * normal(rng);
    const double step = t >= 150.0 ? step_mps : 0.0;
    s.Append(t, e[0] + step, radius * omega + e[1], e[2]);
    const double yaw = omega * t;
    const double q[4] = {std::cos(yaw / 2), 0.0, 0.0, std::sin(yaw / 2)};
    for (int k = 0; k < 4; ++k) s.extra_columns[k].push_back(q[k]);
  }
  // The IMU: its own rate, starting before the estimator; the vibration
  // has its own generator so that every flight gets the same velocity.
  std::mt19937 shake(7);
  ImuSeries imu;
  imu.source = "vibrating imu";
  for (int j = 0; j < static_cast<int>((duration_s + 0.2) * imu_hz); ++j) {
    imu.t_s.push_back(-0.1 + 0.004 + j / imu_hz);
    const double f[3] = {-radius * omega * omega, 0.0, kG};
    const double w[3] = {0.0, 0.0, omega};
    std::vector<double>* fc[3] = {&imu.ax_mps2, &imu.ay_mps2, &imu.az_mps2};
    std::vector<double>* wc[3] = {&imu.wx_rps, &imu.wy_rps, &imu.wz_rps};
    for (int k = 0; k < 3; ++k) {
      fc[k]->push_back(f[k] + vibration_mps2 * normal(shake));
      wc[k]->push_back(w[k] + vibration_mps2 / 3.0 * normal(shake));
    }
  }
  EXPECT_TRUE(ResampleImuToStamps(imu, 2.5, &s).ok());
  return s;
}

// The window scores (every sample) and their sampling floors.
struct FlightScores {
  std::vector<double> score, floor;
  double Mean(const std::vector<double>& x) const {
    double sum = 0.0;
    for (double v : x) sum += v;
    return sum / x.size();
  }
};

FlightScores ScoreFlight(const VelocityStream& s) {
  std::vector<double> r[3], power;
  EXPECT_TRUE(ComputeImuResidual(s, ImuResidualOptions(), 2.5, r, &power).ok());
  FlightScores out;
  for (std::int64_t end = 9; end < static_cast<std::int64_t>(s.size()); ++end) {
    const double score = ImuWindowScore(r, end, 10, 100);
    if (!std::isfinite(score)) continue;
    out.score.push_back(score);
    out.floor.push_back(ImuWindowFloor(power, end, 10, 100));
  }
  return out;
}

// GIVEN a consistent flight and the same flight whose logged IMU vibrates
// (samples that do not represent the motion between them)
// WHEN both are scored
// THEN the vibration raises the mean score by more than 60 % and the floor
// is that added power within 30 % (measured: x1.87, the floor 79 % of it:
// the held IMU samples straddle the intervals, so neighbouring intervals'
// errors correlate and the white model counts less than is there); the
// clean IMU has no floor; a 0.3 m/s velocity step moves the score, not the
// floor.
TEST(ImuSamplingFloorTest, FloorIsWhatVibrationAddsNotAnInconsistency) {
  const FlightScores clean = ScoreFlight(VibratingCircle(0.0, 0.0));
  const FlightScores shaken = ScoreFlight(VibratingCircle(0.1, 0.0));
  ASSERT_GT(clean.score.size(), 2500u);
  ASSERT_EQ(clean.score.size(), shaken.score.size());
  EXPECT_LT(clean.Mean(clean.floor), 1e-20);
  EXPECT_GT(shaken.Mean(shaken.score), 1.6 * clean.Mean(clean.score));
  const double added = shaken.Mean(shaken.score) - clean.Mean(clean.score);
  EXPECT_NEAR(shaken.Mean(shaken.floor), added, 0.3 * added);
  const FlightScores stepped = ScoreFlight(VibratingCircle(0.1, 0.3));
  const double peak = *std::max_element(stepped.score.begin(), stepped.score.end());
  EXPECT_GT(peak, 30.0 * shaken.Mean(shaken.floor));
  EXPECT_NEAR(stepped.Mean(stepped.floor), shaken.Mean(shaken.floor),
              0.01 * shaken.Mean(shaken.floor));
}

// A tilted, rotated hover: the gravity term goes through the attitude.
TEST(ImuResidualTest, GravityThroughAttitude) {
  ImuResidualInput in{};
  in.t0_s = 0.0;
  in.t1_s = 0.01;
  // 30 deg roll about x.
  const double a = 30.0 * M_PI / 180.0;
  const double q[4] = {std::cos(a / 2), std::sin(a / 2), 0.0, 0.0};
  for (int k = 0; k < 4; ++k) in.q0[k] = in.q1[k] = q[k];
  // A resting IMU reads -R^T g_world = R^T (0, 0, g).
  in.f_body_mps2[0] = 0.0;
  in.f_body_mps2[1] = kG * std::sin(a);
  in.f_body_mps2[2] = kG * std::cos(a);
  double r[3];
  ImuResidual(in, kG, r);
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(r[k], 0.0, 1e-12);
  // The same quaternion negated is the same attitude.
  for (int k = 0; k < 4; ++k) in.q1[k] = -q[k];
  ImuResidual(in, kG, r);
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(r[k], 0.0, 1e-12);
  // An attitude error of 0.01 rad in roll shows as |r| = 2 g sin(0.005).
  const double b = a + 0.01;
  const double qb[4] = {std::cos(b / 2), std::sin(b / 2), 0.0, 0.0};
  for (int k = 0; k < 4; ++k) in.q0[k] = in.q1[k] = qb[k];
  ImuResidual(in, kG, r);
  EXPECT_NEAR(std::hypot(r[0], r[1], r[2]), 2 * kG * std::sin(0.005), 1e-12);
  EXPECT_NEAR(r[0], 0.0, 1e-12);
}

// Errors: missing attitude, non-finite IMU, IMU out of order, gaps, slower.
TEST(ImuResidualTest, ErrorsNameFileRowAndColumn) {
  VelocityStream s = ConsistentCircle(100.0, 2.0, 0.0, 0.0);
  std::vector<double> r[3];
  {
    VelocityStream no_q = s;
    no_q.extra_names.erase(no_q.extra_names.begin());
    no_q.extra_columns.erase(no_q.extra_columns.begin());
    const Status status = ComputeImuResidual(no_q, ImuResidualOptions(), 2.5, r);
    ASSERT_FALSE(status.ok());
    EXPECT_NE(status.message().find("circle"), std::string::npos) << status.message();
    EXPECT_NE(status.message().find("qw"), std::string::npos) << status.message();
  }
  {
    VelocityStream hole = s;
    hole.extra_columns[5][17] = std::nan("");
    const Status status = ComputeImuResidual(hole, ImuResidualOptions(), 2.5, r);
    ASSERT_FALSE(status.ok());
    EXPECT_NE(status.message().find("row 17"), std::string::npos) << status.message();
    EXPECT_NE(status.message().find("column ay"), std::string::npos) << status.message();
  }
  {
    VelocityStream zero_q = s;
    for (int k = 0; k < 4; ++k) zero_q.extra_columns[k][3] = 0.0;
    const Status status = ComputeImuResidual(zero_q, ImuResidualOptions(), 2.5, r);
    ASSERT_FALSE(status.ok());
    EXPECT_NE(status.message().find("row 3"), std::string::npos) << status.message();
  }
  // An IMU at its own rate.
  VelocityStream v;
  v.source = "v.csv";
  for (int i = 0; i < 100; ++i) v.Append(i / 100.0, 0, 0, 0);
  auto make_imu = [](double rate_hz, int count) {
    ImuSeries imu;
    imu.source = "imu.csv";
    for (int j = 0; j < count; ++j) {
      imu.t_s.push_back(-0.02 + j / rate_hz);
      for (auto* c : {&imu.ax_mps2, &imu.ay_mps2, &imu.az_mps2, &imu.wx_rps,
                      &imu.wy_rps, &imu.wz_rps})
        c->push_back(0.0);
    }
    return imu;
  };
  {
    ImuSeries imu = make_imu(200.0, 250);
    std::swap(imu.t_s[40], imu.t_s[41]);
    const Status status = ResampleImuToStamps(imu, 2.5, &v);
    ASSERT_FALSE(status.ok());
    EXPECT_NE(status.message().find("imu.csv: IMU sample 41"), std::string::npos)
        << status.message();
    EXPECT_NE(status.message().find("out of order"), std::string::npos);
  }
  {
    ImuSeries imu = make_imu(200.0, 250);
    for (std::size_t j = 60; j < imu.size(); ++j) imu.t_s[j] += 0.05;
    const Status status = ResampleImuToStamps(imu, 2.5, &v);
    ASSERT_FALSE(status.ok());
    EXPECT_NE(status.message().find("gap"), std::string::npos) << status.message();
    EXPECT_NE(status.message().find("sample 60"), std::string::npos) << status.message();
  }
  {
    const Status status = ResampleImuToStamps(make_imu(50.0, 60), 2.5, &v);
    ASSERT_FALSE(status.ok());
    EXPECT_NE(status.message().find("slower than the velocity"), std::string::npos)
        << status.message();
  }
  {
    const Status status = ResampleImuToStamps(make_imu(200.0, 150), 2.5, &v);
    ASSERT_FALSE(status.ok());
    EXPECT_NE(status.message().find("the IMU ends at"), std::string::npos)
        << status.message();
  }
  EXPECT_TRUE(ResampleImuToStamps(make_imu(200.0, 250), 2.5, &v).ok());
}

// GIVEN residuals that are the bias everywhere but in some baseline blocks
// (a fault that ended) THEN the window's score ignores them while fewer than
// half of the K blocks hold them (the per-axis median of the block means),
// and the streaming scorer agrees; with an even K the median is the mean of
// the two middle block means (numpy's).
TEST(ImuResidualTest, BaselineIsTheMedianOfBlockMeans) {
  const int n = 11;                 // 10 intervals per window and block
  const int blocks = 4;             // B = 40 intervals: K = 4 (even)
  ASSERT_EQ(ImuBaselineBlocks(n, 40), blocks);
  ASSERT_EQ(ImuBaselineBlocks(n, 49), blocks);  // floor(49 / 10)
  const int end = 10 * (1 + blocks);            // intervals 1..50
  std::vector<double> r[3];
  for (int k = 0; k < 3; ++k) r[k].assign(end + 1, 0.2 * (k + 1));
  for (int k = 0; k < 3; ++k) r[k][0] = std::nan("");
  // Block means of axis 0 (oldest first): bias + {3, 0, 0, 1} m/s^2; the
  // window (the last 10 intervals) is the bias.
  for (int i = 1; i <= 10; ++i) r[0][i] += 3.0;
  for (int i = 31; i <= 40; ++i) r[0][i] += 1.0;
  // Median of {3, 0, 0, 1} + bias = 0.5 + bias: the score is 0.5^2.
  EXPECT_NEAR(ImuWindowScore(r, end, n, 40), 0.25, 1e-12);
  ImuWindowScorer scorer(n, 40);
  for (int i = 0; i <= end; ++i) {
    const double ri[3] = {r[0][i], r[1][i], r[2][i]};
    scorer.Push(ri);
    if (i < end) {
      EXPECT_TRUE(std::isnan(scorer.Score())) << i;
    }
  }
  EXPECT_NEAR(scorer.Score(), 0.25, 1e-12);
  // An odd K = 3 (B = 30) over the last three blocks {0, 0, 1}: median 0.
  EXPECT_NEAR(ImuWindowScore(r, end, n, 30), 0.0, 1e-12);
  // A mean baseline would have given (4 / 4)^2 = 1 and (1 / 3)^2.
}

// The online parts allocate nothing per sample.
TEST(ImuResidualTest, StreamingScorerAllocatesNothing) {
  VelocityStream s = ConsistentCircle(200.0, 15.0, 0.05, 0.1);
  std::vector<double> r[3];
  ASSERT_TRUE(ComputeImuResidual(s, ImuResidualOptions(), 2.5, r).ok());
  ImuWindowScorer scorer(200, 2000);
  double sum = 0.0;
  int scored = 0;
  const long before = testing::AllocationCount();
  for (std::size_t i = 0; i < s.size(); ++i) {
    ImuResidualInput in{};
    in.q0[0] = in.q1[0] = 1.0;
    if (i > 0) {
      in.t0_s = s.t_s[i - 1];
      in.t1_s = s.t_s[i];
      double rr[3];
      ImuResidual(in, kG, rr);
      sum += rr[0];
    }
    const double ri[3] = {r[0][i], r[1][i], r[2][i]};
    scorer.Push(ri);
    const double score = scorer.Score();
    if (std::isfinite(score)) sum += score, ++scored;
  }
  EXPECT_EQ(testing::AllocationCount() - before, 0);
  EXPECT_GT(scored, 500);  // the median of the blocks ran
  EXPECT_TRUE(std::isfinite(sum));
}

}  // namespace
}  // namespace lostplot
