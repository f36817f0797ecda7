// The node's generated types against a real ROS 2 recording: every /odom
// message of evo's nav2 turtlebot MCAP decodes, with the IDL of apps/ros2
// and CycloneDDS's CDR code, to the values lostplot's own MCAP reader gives,
// and encodes back to the recorded bytes. Truncated or corrupted payloads
// are refused, never a crash.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <string>

#include "lostplot/readers/log_reader.h"
#include "mcap_messages.h"
#include "nav_msgs.h"
#include "ros2_cdr.h"
#include "std_srvs.h"
#include "test_util.h"

namespace lostplot::ros2 {
namespace {

const char kMcap[] = "evo_testdata/nav2_turtlebot.mcap";

class Ros2CdrTest : public ::testing::Test {
 protected:
  void SetUp() override {
    path_ = lostplot::testing::SharedDataPath(kMcap);
    if (!lostplot::testing::FileExists(path_)) GTEST_SKIP() << path_ << " absent: skipped";
  }
  std::string path_;
};

TEST_F(Ros2CdrTest, EveryOdomMessageDecodesToTheMcapReadersValues) {
  // GIVEN the recording's /odom payloads and the reader's decoded series.
  const std::vector<ros2_test::McapMessage> messages = ros2_test::ReadMcapTopic(path_, "/odom");
  readers::LogContents contents;
  ASSERT_TRUE(readers::ReadLog(path_, readers::ReadOptions(), &contents).ok());
  const readers::Series* odom = contents.Find("/odom", -1);
  ASSERT_NE(odom, nullptr);
  ASSERT_GT(messages.size(), 100u);
  ASSERT_EQ(messages.size(), odom->count);
  ASSERT_EQ(messages.size(), odom->t_s.size());
  // WHEN each payload is decoded with the generated Odometry type, THEN
  // stamp, twist (child frame) and orientation equal the reader's, and the
  // sample encodes to the same bytes.
  for (std::size_t i = 0; i < messages.size(); ++i) {
    nav_msgs_msg_dds__Odometry_ m;
    std::memset(&m, 0, sizeof(m));
    const Status status = DecodeCdr(messages[i].data, nav_msgs_msg_dds__Odometry__desc,
                                    "message " + std::to_string(i), &m);
    ASSERT_TRUE(status.ok()) << status.message();
    ASSERT_TRUE(m.header.stamp.sec != 0 || m.header.stamp.nanosec != 0) << i;
    const double t_s = static_cast<double>(m.header.stamp.sec) + m.header.stamp.nanosec * 1e-9;
    EXPECT_EQ(t_s, odom->t_s[i]) << i;
    EXPECT_EQ(m.twist.twist.linear.x, odom->v_mps[i][0]) << i;
    EXPECT_EQ(m.twist.twist.linear.y, odom->v_mps[i][1]) << i;
    EXPECT_EQ(m.twist.twist.linear.z, odom->v_mps[i][2]) << i;
    if (!odom->p_m.empty()) {
      EXPECT_EQ(m.pose.pose.position.x, odom->p_m[i][0]) << i;
      EXPECT_EQ(m.pose.pose.position.y, odom->p_m[i][1]) << i;
      EXPECT_EQ(m.pose.pose.position.z, odom->p_m[i][2]) << i;
    }
    if (!odom->q.empty()) {
      EXPECT_EQ(m.pose.pose.orientation.w, odom->q[i][0]) << i;
      EXPECT_EQ(m.pose.pose.orientation.x, odom->q[i][1]) << i;
      EXPECT_EQ(m.pose.pose.orientation.y, odom->q[i][2]) << i;
      EXPECT_EQ(m.pose.pose.orientation.z, odom->q[i][3]) << i;
    }
    EXPECT_EQ(std::string(m.child_frame_id), odom->frame) << i;
    const std::string encoded = EncodeCdr(nav_msgs_msg_dds__Odometry__desc, &m);
    ASSERT_LE(encoded.size(), messages[i].data.size());
    EXPECT_EQ(encoded, messages[i].data.substr(0, encoded.size())) << i;
    // Anything after the sample is the writer's padding to 4 bytes.
    EXPECT_LT(messages[i].data.size() - encoded.size(), 4u);
    FreeSample(nav_msgs_msg_dds__Odometry__desc, &m);
  }
}

TEST_F(Ros2CdrTest, TruncatedOrCorruptedPayloadsAreRefused) {
  const std::vector<ros2_test::McapMessage> messages = ros2_test::ReadMcapTopic(path_, "/odom");
  ASSERT_FALSE(messages.empty());
  const std::string& good = messages.front().data;
  nav_msgs_msg_dds__Odometry_ m;
  std::memset(&m, 0, sizeof(m));
  // Every proper prefix is refused.
  for (std::size_t n = 0; n + 3 < good.size(); ++n) {
    EXPECT_FALSE(DecodeCdr(good.substr(0, n), nav_msgs_msg_dds__Odometry__desc, "prefix", &m).ok())
        << n;
  }
  // A frame_id length (offset 4 + 8: after the stamp) beyond the end.
  std::string bad = good;
  const std::uint32_t huge = 0x7fffffff;
  std::memcpy(&bad[12], &huge, 4);
  const Status status = DecodeCdr(bad, nav_msgs_msg_dds__Odometry__desc, "corrupt", &m);
  EXPECT_FALSE(status.ok());
  EXPECT_NE(status.message().find("corrupt"), std::string::npos) << status.message();
  // An unknown encapsulation.
  bad = good;
  bad[1] = 7;
  EXPECT_FALSE(DecodeCdr(bad, nav_msgs_msg_dds__Odometry__desc, "encapsulation", &m).ok());
}

// The service types carry rmw_cyclonedds' request header (uint64 guid,
// int64 sequence number) before the fields, at offsets 4 and 12 of the
// serialised sample; the bool follows at 20.
TEST(Ros2ServiceTypes, RequestHeaderPrecedesTheFields) {
  std_srvs_srv_dds__SetBool_Request_ rq;
  rq.client_guid = 0x0102030405060708ull;
  rq.sequence_number = 42;
  rq.data = true;
  const std::string bytes = EncodeCdr(std_srvs_srv_dds__SetBool_Request__desc, &rq);
  ASSERT_EQ(bytes.size(), 4u + 8u + 8u + 1u);
  EXPECT_EQ(bytes.substr(0, 4), std::string("\x00\x01\x00\x00", 4));
  std::uint64_t guid = 0;
  std::int64_t sequence = 0;
  std::memcpy(&guid, bytes.data() + 4, 8);
  std::memcpy(&sequence, bytes.data() + 12, 8);
  EXPECT_EQ(guid, rq.client_guid);
  EXPECT_EQ(sequence, 42);
  EXPECT_EQ(bytes[20], 1);
}

}  // namespace
}  // namespace lostplot::ros2
