// ImuDelayLine, the live form of ShiftImuColumns: row by row it gives the
// same IMU columns, bit for bit, for latencies of either sign, larger and
// smaller than the sample interval, on jittered stamps.
#include "lostplot/detector/imu_delay_line.h"

#include <gtest/gtest.h>

#include "alloc_counter.h"

#include <cmath>
#include <random>
#include <vector>

#include "lostplot/detector/imu_consistency.h"
#include "lostplot/detector/stream.h"

namespace lostplot {
namespace {

// A stream of n rows at about rate_hz (jittered by up to 20 % of a period)
// with random IMU columns and a unit attitude.
VelocityStream RandomStream(int n, double rate_hz, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> jitter(-0.2, 0.2), value(-3.0, 3.0);
  VelocityStream s;
  s.source = "made.csv";
  double t = 12.5;
  for (int i = 0; i < n; ++i) {
    s.Append(t, value(rng), value(rng), value(rng));
    t += (1.0 + jitter(rng)) / rate_hz;
  }
  for (int k = 0; k < 4; ++k) {
    s.extra_names.push_back(kAttitudeColumns[k]);
    s.extra_columns.emplace_back(n, k == 0 ? 1.0 : 0.0);
  }
  for (int k = 0; k < 6; ++k) {
    s.extra_names.push_back(kImuColumns[k]);
    s.extra_columns.emplace_back(n);
    for (double& x : s.extra_columns.back()) x = value(rng);
  }
  return s;
}

// The stream's IMU columns after the delay line, row by row.
std::vector<std::vector<double>> Delayed(const VelocityStream& s, double latency_s,
                                         std::size_t* most_waiting, double rate_hz = 100.0,
                                         int* grown = nullptr) {
  ImuDelayLine line(latency_s, rate_hz);
  std::vector<std::vector<double>> out(6);
  *most_waiting = 0;
  auto drain = [&] {
    double x[6];
    while (line.ready() > 0) {
      line.Pop(x);
      for (int k = 0; k < 6; ++k) out[k].push_back(x[k]);
    }
  };
  for (std::size_t i = 0; i < s.size(); ++i) {
    double x[6];
    for (int k = 0; k < 6; ++k) x[k] = s.extra_columns[4 + k][i];
    line.Push(s.t_s[i], x);
    *most_waiting = std::max(*most_waiting, line.waiting());
    drain();
  }
  line.Finish();
  drain();
  if (grown != nullptr) *grown = line.grown();
  return out;
}

TEST(ImuDelayLine, EqualsShiftImuColumnsRowByRow) {
  for (double rate_hz : {10.0, 100.0}) {
    for (double latency_s : {0.0, 0.003, 0.05, 0.37, 1.0, -0.004, -0.05, -0.6}) {
      SCOPED_TRACE("rate " + std::to_string(rate_hz) + " Hz, latency " +
                   std::to_string(latency_s) + " s");
      const VelocityStream s = RandomStream(400, rate_hz, 7);
      VelocityStream shifted = s;
      ASSERT_TRUE(ShiftImuColumns(latency_s, &shifted).ok());
      std::size_t most_waiting = 0;
      int grown = -1;
      const auto out = Delayed(s, latency_s, &most_waiting, rate_hz, &grown);
      // Sized for the rate: the rings never had to grow.
      EXPECT_EQ(grown, 0);
      for (int k = 0; k < 6; ++k) {
        ASSERT_EQ(out[k].size(), s.size());
        for (std::size_t i = 0; i < s.size(); ++i) {
          ASSERT_EQ(out[k][i], shifted.extra_columns[4 + k][i]) << "column " << k << " row " << i;
        }
      }
      // A row waits about L of stream time (L > 0): no more rows than that.
      const double waits = latency_s > 0 ? latency_s * rate_hz * 1.25 + 2 : 1;
      if (-latency_s * rate_hz < s.size() / 2.0) {
        EXPECT_LE(static_cast<double>(most_waiting),
                  std::max(waits, -latency_s * rate_hz * 1.25 + 2));
      }
    }
  }
}

// Rows wait L of stream time: with L = 0.05 s at 100 Hz a row leaves when
// the row 5 intervals later arrives.
TEST(ImuDelayLine, APositiveLatencyHoldsRowsBackByIt) {
  ImuDelayLine line(0.05);
  const double x[6] = {1, 2, 3, 4, 5, 6};
  int popped = 0;
  for (int i = 0; i < 20; ++i) {
    line.Push(0.01 * i, x);
    if (i < 5) {
      EXPECT_EQ(line.ready(), 0u) << i;
    }
    while (line.ready() > 0) {
      double y[6];
      line.Pop(y);
      EXPECT_EQ(y[2], 3.0);
      ++popped;
    }
  }
  EXPECT_GE(popped, 14);
  EXPECT_LE(popped, 15);
  line.Finish();
  EXPECT_EQ(line.ready(), static_cast<std::size_t>(20 - popped));
}

// GIVEN a line sized for the stream's rate, warmed up
// WHEN 20000 more rows pass (jittered stamps, either sign of latency)
// THEN Push, Pop and Finish allocate nothing.
// A stream the shifted IMU covers nowhere (a latency longer than the
// stream, either way): at Finish every row leaves, in order, with NaN (on
// which ShiftImuColumns fails), the leading ones (L < 0) as the others.
TEST(ImuDelayLine, NoRowCoveredLeavesEveryRowNaN) {
  const VelocityStream s = RandomStream(30, 100.0, 7);
  for (double latency_s : {0.9, -0.9}) {
    ImuDelayLine line(latency_s, 100.0);
    for (std::size_t i = 0; i < s.size(); ++i) {
      double x[6];
      for (int k = 0; k < 6; ++k) x[k] = s.extra_columns[4 + k][i];
      line.Push(s.t_s[i], x);
    }
    EXPECT_EQ(line.ready(), 0u) << latency_s;
    EXPECT_EQ(line.waiting(), s.size()) << latency_s;
    line.Finish();
    ASSERT_EQ(line.ready(), s.size()) << latency_s;
    for (std::size_t i = 0; i < s.size(); ++i) {
      double x[6];
      line.Pop(x);
      for (int k = 0; k < 6; ++k) EXPECT_TRUE(std::isnan(x[k])) << latency_s << " row " << i;
    }
    EXPECT_EQ(line.waiting(), 0u);
  }
}

TEST(ImuDelayLine, AllocatesNothingAfterCreation) {
  for (double latency_s : {0.0, 0.05, 0.37, -0.05, -0.6, 1.0}) {
    SCOPED_TRACE("latency " + std::to_string(latency_s) + " s");
    const VelocityStream s = RandomStream(21000, 100.0, 11);
    std::vector<double> columns(6 * s.size());
    for (std::size_t i = 0; i < s.size(); ++i) {
      for (int k = 0; k < 6; ++k) columns[6 * i + k] = s.extra_columns[4 + k][i];
    }
    ImuDelayLine line(latency_s, 100.0);
    double sum = 0.0;
    std::size_t popped = 0;
    auto push = [&](std::size_t i) {
      line.Push(s.t_s[i], &columns[6 * i]);
      double x[6];
      while (line.ready() > 0) {
        line.Pop(x);
        sum += x[0];
        ++popped;
      }
    };
    for (std::size_t i = 0; i < 1000; ++i) push(i);
    const long before = testing::AllocationCount();
    for (std::size_t i = 1000; i < s.size(); ++i) push(i);
    line.Finish();
    double x[6];
    while (line.ready() > 0) {
      line.Pop(x);
      ++popped;
    }
    EXPECT_EQ(testing::AllocationCount() - before, 0);
    EXPECT_EQ(popped, s.size());
    EXPECT_EQ(line.grown(), 0);
    EXPECT_TRUE(std::isfinite(sum));
  }
}

// GIVEN a line sized for 10 Hz
// WHEN the rows come at 100 Hz with a 0.37 s latency (about 37 rows wait,
// past its 16)
// THEN it grows (grown() says so) and still gives ShiftImuColumns' values
// for every row: nothing is lost.
TEST(ImuDelayLine, RowsBeyondItsCapacityAreKeptAndCounted) {
  const double latency_s = 0.37;
  EXPECT_EQ(ImuDelayLine::CapacityFor(latency_s, 10.0), 16u);
  EXPECT_EQ(ImuDelayLine::CapacityFor(-latency_s, 100.0), 82u);
  EXPECT_EQ(ImuDelayLine::CapacityFor(0.0, 100.0), 8u);
  const VelocityStream s = RandomStream(400, 100.0, 5);
  VelocityStream shifted = s;
  ASSERT_TRUE(ShiftImuColumns(latency_s, &shifted).ok());
  std::size_t most_waiting = 0;
  int grown = 0;
  const auto out = Delayed(s, latency_s, &most_waiting, 10.0, &grown);
  EXPECT_GE(grown, 1);
  EXPECT_GT(most_waiting, 16u);
  for (int k = 0; k < 6; ++k) {
    ASSERT_EQ(out[k].size(), s.size());
    for (std::size_t i = 0; i < s.size(); ++i) {
      ASSERT_EQ(out[k][i], shifted.extra_columns[4 + k][i]) << "column " << k << " row " << i;
    }
  }
}

}  // namespace
}  // namespace lostplot
