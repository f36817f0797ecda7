// EuRoC, OpenVINS, VINS-Mono and TUM text logs, format detection, and the
// rotation helpers with known answers.
#include <cmath>

#include "reader_test_util.h"

namespace lostplot::test {
namespace {

using readers::LogFormat;
using readers::ReadOptions;

TEST(Rotation, KnownAnswers) {
  const double s = std::sqrt(0.5);
  // Yaw 90 degrees: world y (east in NED, north in ENU) is body x.
  auto v = readers::RotateWorldToBody({s, 0, 0, s}, {0, 1, 0});
  EXPECT_NEAR(v[0], 1, 1e-12);
  EXPECT_NEAR(v[1], 0, 1e-12);
  // Roll 90 degrees: world z is body y.
  v = readers::RotateWorldToBody({s, s, 0, 0}, {0, 0, 1});
  EXPECT_NEAR(v[1], 1, 1e-12);
  EXPECT_NEAR(v[2], 0, 1e-12);
  // Euler angles give the same quaternions.
  const auto q = readers::QuaternionFromEuler(0, 0, M_PI / 2);
  EXPECT_NEAR(q[0], s, 1e-12);
  EXPECT_NEAR(q[3], s, 1e-12);
  // A general rotation keeps the norm.
  v = readers::RotateWorldToBody(readers::QuaternionFromEuler(0.3, -0.7, 2.1), {1, -2, 3});
  EXPECT_NEAR(std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]), std::sqrt(14.0), 1e-12);
}

TEST(Detection, ByContentNotName) {
  EXPECT_EQ(readers::DetectFormatFromBytes(std::string("ULog\x01\x12\x35\x01", 8), "x.txt"),
            LogFormat::kULog);
  EXPECT_EQ(readers::DetectFormatFromBytes("#ROSBAG V2.0\n", "x"), LogFormat::kRos1Bag);
  EXPECT_EQ(readers::DetectFormatFromBytes(std::string("\x89MCAP0\r\n", 8), "x"), LogFormat::kMcap);
  EXPECT_EQ(readers::DetectFormatFromBytes("# c\nt,vx,vy,vz\n0,1,2,3\n", "x.bin"),
            LogFormat::kStreamCsv);
  EXPECT_EQ(readers::DetectFormatFromBytes("1 2 3 4 5 6 7 1\n", "x"), LogFormat::kTumTrajectory);
  EXPECT_EQ(readers::DetectFormatFromBytes("1,2,3,4,1,0,0,0,1,2,3,\n", "x"),
            LogFormat::kVinsMonoCsv);
  EXPECT_EQ(readers::DetectFormatFromBytes("hello\n", "x.dat"), LogFormat::kUnknown);
  EXPECT_EQ(readers::DetectFormatFromBytes("hello\n", "x.csv"), LogFormat::kStreamCsv);
  EXPECT_EQ(readers::DetectFormatFromBytes("hello\n", "x.ulg"), LogFormat::kULog);
}

constexpr const char* kEurocHeader =
    "#timestamp, p_RS_R_x [m], p_RS_R_y [m], p_RS_R_z [m], q_RS_w [], q_RS_x [], q_RS_y [], "
    "q_RS_z [], v_RS_R_x [m s^-1], v_RS_R_y [m s^-1], v_RS_R_z [m s^-1], b_w_RS_S_x [rad s^-1], "
    "b_w_RS_S_y [rad s^-1], b_w_RS_S_z [rad s^-1], b_a_RS_S_x [m s^-2], b_a_RS_S_y [m s^-2], "
    "b_a_RS_S_z [m s^-2]\n";

TEST(EurocCsv, WorldVelocityRotatedWithTheRowQuaternion) {
  std::string text = kEurocHeader;
  // Yawed 90 degrees, moving along world +y at 1 m/s: body +x.
  text += "1403715524907143168,0,0,0,0.7071067811865476,0,0,0.7071067811865476,0,1,0,0,0,0,0,0,0\n";
  text += "1403715524912143104,0,0.005,0,0.7071067811865476,0,0,0.7071067811865476,0,1,0,0,0,0,0,0,0\n";
  EXPECT_EQ(readers::DetectFormatFromBytes(text, "x.csv"), LogFormat::kEurocCsv);
  VelocityStream s;
  std::vector<std::string> notes;
  ASSERT_TRUE(ReadBuffer(text, LogFormat::kEurocCsv, {}, &s, &notes).ok());
  ASSERT_EQ(s.size(), 2u);
  EXPECT_NEAR(s.t_s[0], 1403715524.907143168, 1e-6);
  // Nanoseconds to seconds: exact up to the double's resolution at 1.4e9 s.
  EXPECT_NEAR(s.t_s[1] - s.t_s[0], 0.004999936, 3e-7);
  EXPECT_NEAR(s.vx_mps[0], 1.0, 1e-12);
  EXPECT_NEAR(s.vy_mps[0], 0.0, 1e-12);
}

TEST(OpenVinsCsv, DetectedByHeader) {
  const std::string text =
      "#time(ns),px,py,pz,qw,qx,qy,qz,vx,vy,vz,bwx,bwy,bwz,bax,bay,baz\n"
      "1000000000,0,0,0,1,0,0,0,0.5,0,0,0,0,0,0,0,0\n"
      "1010000000,0,0,0,1,0,0,0,0.5,0,0,0,0,0,0,0,0\n";
  EXPECT_EQ(readers::DetectFormatFromBytes(text, "x.csv"), LogFormat::kOpenVinsCsv);
  VelocityStream s;
  std::vector<std::string> notes;
  ASSERT_TRUE(ReadBuffer(text, LogFormat::kOpenVinsCsv, {}, &s, &notes).ok());
  EXPECT_DOUBLE_EQ(s.t_s[1], 1.01);
  EXPECT_DOUBLE_EQ(s.vx_mps[1], 0.5);
}

TEST(TumTrajectory, NeedsFromPosesAndThenDifferentiates) {
  std::string text = "# timestamp(s) tx ty tz qx qy qz qw\n";
  for (int i = 0; i < 10; ++i) {
    text += std::to_string(5 + 0.1 * i) + " " + std::to_string(0.3 * 0.1 * i) + " 0 0 0 0 0 1\n";
  }
  VelocityStream s;
  std::vector<std::string> notes;
  Status st = ReadBuffer(text, LogFormat::kTumTrajectory, {}, &s, &notes);
  ASSERT_FALSE(st.ok());
  EXPECT_NE(st.message().find("--from-poses"), std::string::npos) << st.message();
  ReadOptions o;
  o.from_poses = true;
  ASSERT_TRUE(ReadBuffer(text, LogFormat::kTumTrajectory, o, &s, &notes).ok());
  ASSERT_EQ(s.size(), 8u);
  EXPECT_NEAR(s.vx_mps[4], 0.3, 1e-5);
}

TEST(TextLogsBadInput, BadNumberNamesLineAndColumn) {
  std::string text = kEurocHeader;
  text += "1403715524907143168,0,0,0,1,0,0,0,0,1,0,0,0,0,0,0,0\n";
  text += "1403715524912143104,0,0,0,1,0,0,0,oops,1,0,0,0,0,0,0,0\n";
  VelocityStream s;
  std::vector<std::string> notes;
  const Status st = ReadBuffer(text, LogFormat::kEurocCsv, {}, &s, &notes);
  ASSERT_FALSE(st.ok());
  EXPECT_NE(st.message().find("test.log: line 3, column 9: 'oops'"), std::string::npos)
      << st.message();
  text = kEurocHeader;
  text += "1403715524907143168,0,0\n";
  const Status short_row = ReadBuffer(text, LogFormat::kEurocCsv, {}, &s, &notes);
  ASSERT_FALSE(short_row.ok());
  EXPECT_NE(short_row.message().find("line 2: 3 fields; expected at least 11"), std::string::npos)
      << short_row.message();
}

}  // namespace
}  // namespace lostplot::test
