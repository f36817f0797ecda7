#include "lostplot/sim/random.h"

#include <gtest/gtest.h>

#include <cmath>

namespace lostplot::sim {
namespace {

TEST(RngTest, SameSeedGivesSameSequenceAndOtherSeedDiffers) {
  Rng a(42), b(42), c(43);
  bool differs = false;
  for (int i = 0; i < 100; ++i) {
    const std::uint64_t x = a.Next();
    EXPECT_EQ(x, b.Next());
    differs = differs || x != c.Next();
  }
  EXPECT_TRUE(differs);
}

TEST(RngTest, UniformAndNormalHaveTheirMoments) {
  Rng rng(7);
  const int n = 200000;
  double su = 0, sn = 0, sn2 = 0;
  for (int i = 0; i < n; ++i) {
    const double u = rng.Uniform();
    ASSERT_GE(u, 0.0);
    ASSERT_LT(u, 1.0);
    su += u;
    const double z = rng.Normal();
    sn += z;
    sn2 += z * z;
  }
  EXPECT_NEAR(su / n, 0.5, 0.005);
  EXPECT_NEAR(sn / n, 0.0, 0.01);
  EXPECT_NEAR(sn2 / n, 1.0, 0.02);
}

TEST(RngTest, StudentTIsHeavierTailedThanNormal) {
  Rng rng(3);
  int t_outliers = 0, n_outliers = 0;
  for (int i = 0; i < 100000; ++i) {
    t_outliers += std::fabs(rng.StudentT(2.0, 1.0)) > 4.0;
    n_outliers += std::fabs(rng.Normal()) > 4.0;
  }
  // P(|t_2| > 4) = 0.057; P(|z| > 4) = 6e-5.
  EXPECT_GT(t_outliers, 4000);
  EXPECT_LT(n_outliers, 50);
}

TEST(RngTest, DerivedSeedsDependOnStreamAndRunSeed) {
  EXPECT_EQ(DeriveSeed(1, "imu"), DeriveSeed(1, "imu"));
  EXPECT_NE(DeriveSeed(1, "imu"), DeriveSeed(1, "wind"));
  EXPECT_NE(DeriveSeed(1, "imu"), DeriveSeed(2, "imu"));
}

}  // namespace
}  // namespace lostplot::sim
