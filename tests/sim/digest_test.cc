#include "lostplot/sim/digest.h"

#include <gtest/gtest.h>

namespace lostplot::sim {
namespace {

TEST(DigestTest, MatchesTheFnv1a64ReferenceValues) {
  // Reference values of 64-bit FNV-1a (Fowler, Noll, Vo test suite).
  EXPECT_EQ(HexDigest(Fnv1a64("")), "cbf29ce484222325");
  EXPECT_EQ(HexDigest(Fnv1a64("a")), "af63dc4c8601ec8c");
  EXPECT_EQ(HexDigest(Fnv1a64("foobar")), "85944171f73967e8");
}

TEST(DigestTest, StreamDigestChangesWithOneValue) {
  VelocityStream stream;
  stream.Append(0.0, 1.0, 2.0, 3.0);
  stream.Append(0.01, 1.0, 2.0, 3.0);
  const std::string before = StreamDigest(stream);
  EXPECT_EQ(before.size(), 16u);
  EXPECT_EQ(before, StreamDigest(stream));
  stream.vz_mps[1] = 3.0000000001;
  EXPECT_NE(before, StreamDigest(stream));
}

TEST(DigestTest, CampaignDigestNamesAMissingIndex) {
  std::string digest;
  const Status status = CampaignDigest("/nonexistent-lostplot-dir", &digest);
  EXPECT_FALSE(status.ok());
  EXPECT_NE(status.message().find("index.csv"), std::string::npos)
      << status.message();
}

}  // namespace
}  // namespace lostplot::sim
