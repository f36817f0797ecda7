// PX4 ULog reader: round trips through ULogWriter with known rotations,
// instances, appended data, dropouts and bad input.
#include <cmath>

#include "log_writers.h"
#include "reader_test_util.h"

namespace lostplot::test {
namespace {

using readers::LogFormat;
using readers::ReadOptions;

constexpr float kS = 0.70710678f;  // sin(45 deg) = cos(45 deg).

// A log with vehicle_local_position (NED velocity east, 1 m/s) at 100 Hz and
// vehicle_attitude yawed 90 degrees (body x points east) at 250 Hz.
std::string EastboundLog(int samples, bool with_attitude = true) {
  ULogWriter w;
  w.Format(ULogWriter::kLocalPosition);
  w.Format(ULogWriter::kAttitude);
  w.Subscribe(0, 1, "vehicle_local_position");
  if (with_attitude) w.Subscribe(0, 2, "vehicle_attitude");
  for (int i = 0; i < samples * 5 / 2 && with_attitude; ++i) {
    w.Data(2, ULogWriter::Attitude(1000000 + 4000 * i, {kS, 0, 0, kS}));
  }
  for (int i = 0; i < samples; ++i) {
    w.Data(1, ULogWriter::LocalPosition(1000000 + 10000 * i, 0.f, 1.f, 0.5f));
  }
  w.Log(1500000, "Takeoff detected");
  return w.data();
}

TEST(ULogReader, RotatesNedVelocityWithNearestAttitude) {
  VelocityStream s;
  std::vector<std::string> notes;
  ASSERT_TRUE(ReadBuffer(EastboundLog(50), LogFormat::kULog, {}, &s, &notes).ok());
  ASSERT_EQ(s.size(), 50u);
  // Time since boot in seconds, exactly the logged microseconds.
  EXPECT_DOUBLE_EQ(s.t_s[0], 1.0);
  EXPECT_DOUBLE_EQ(s.t_s[49], 1.49);
  // East in NED is body forward when yawed 90 degrees; down stays down.
  for (std::size_t i = 0; i < s.size(); ++i) {
    EXPECT_NEAR(s.vx_mps[i], 1.0, 1e-6);
    EXPECT_NEAR(s.vy_mps[i], 0.0, 1e-6);
    EXPECT_NEAR(s.vz_mps[i], 0.5, 1e-6);
  }
  EXPECT_TRUE(AnyContains(notes, "vehicle_attitude"));
}

TEST(ULogReader, RefusesWorldVelocityWithoutAttitudeUnlessFrameWorld) {
  VelocityStream s;
  std::vector<std::string> notes;
  const Status refused = ReadBuffer(EastboundLog(10, false), LogFormat::kULog, {}, &s, &notes);
  ASSERT_FALSE(refused.ok());
  EXPECT_NE(refused.message().find("--frame world"), std::string::npos) << refused.message();
  EXPECT_NE(refused.message().find("vehicle_attitude"), std::string::npos);
  ReadOptions world;
  world.accept_world_frame = true;
  notes.clear();
  ASSERT_TRUE(ReadBuffer(EastboundLog(10, false), LogFormat::kULog, world, &s, &notes).ok());
  EXPECT_NEAR(s.vy_mps[0], 1.0, 1e-6);  // Left in NED.
  EXPECT_TRUE(AnyContains(notes, "WORLD-FRAME"));
}

TEST(ULogReader, OdometryIsPreferredAndHonoursVelocityFrame) {
  ULogWriter w;
  w.Format(ULogWriter::kLocalPosition);
  w.Format(ULogWriter::kOdometry);
  w.Subscribe(0, 1, "vehicle_local_position");
  w.Subscribe(0, 3, "vehicle_odometry");
  for (int i = 0; i < 10; ++i) {
    w.Data(1, ULogWriter::LocalPosition(1000 * i, 9.f, 9.f, 9.f));
    // NED (1): rotated with q (yaw 90); BODY_FRD (3): as it is.
    const std::uint8_t frame = i % 2 == 0 ? 1 : 3;
    w.Data(3, ULogWriter::Odometry(1000 * i + 500, {kS, 0, 0, kS}, {0.f, 2.f, 0.f}, frame));
  }
  VelocityStream s;
  std::vector<std::string> notes;
  ASSERT_TRUE(ReadBuffer(w.data(), LogFormat::kULog, {}, &s, &notes).ok());
  ASSERT_EQ(s.size(), 10u);
  EXPECT_NE(s.source.find("vehicle_odometry"), std::string::npos);
  EXPECT_NEAR(s.vx_mps[0], 2.0, 1e-6);  // NED east -> body forward.
  EXPECT_NEAR(s.vy_mps[0], 0.0, 1e-6);
  EXPECT_NEAR(s.vx_mps[1], 0.0, 1e-6);  // Body: unchanged.
  EXPECT_NEAR(s.vy_mps[1], 2.0, 1e-6);
}

TEST(ULogReader, MultiInstanceDefaultsToPrimaryAndHonoursInstance) {
  ULogWriter w;
  w.Format(ULogWriter::kLocalPosition);
  w.Format(ULogWriter::kAttitude);
  w.Subscribe(0, 1, "vehicle_local_position");
  w.Subscribe(1, 2, "vehicle_local_position");
  w.Subscribe(0, 3, "vehicle_attitude");
  for (int i = 0; i < 20; ++i) {
    w.Data(3, ULogWriter::Attitude(1000 * i, {1, 0, 0, 0}));
    w.Data(1, ULogWriter::LocalPosition(1000 * i, 1.f, 0, 0));
    w.Data(2, ULogWriter::LocalPosition(1000 * i, 2.f, 0, 0));
  }
  VelocityStream s;
  std::vector<std::string> notes;
  ASSERT_TRUE(ReadBuffer(w.data(), LogFormat::kULog, {}, &s, &notes).ok());
  EXPECT_NEAR(s.vx_mps[5], 1.0, 1e-6);
  ReadOptions second;
  second.topic = "vehicle_local_position";
  second.instance = 1;
  ASSERT_TRUE(ReadBuffer(w.data(), LogFormat::kULog, second, &s, &notes).ok());
  EXPECT_NEAR(s.vx_mps[5], 2.0, 1e-6);
  second.instance = 4;
  const Status missing = ReadBuffer(w.data(), LogFormat::kULog, second, &s, &notes);
  ASSERT_FALSE(missing.ok());
  EXPECT_NE(missing.message().find("--topic vehicle_local_position --instance 1"),
            std::string::npos) << missing.message();
}

TEST(ULogReader, AppendedDataAfterACutMessageIsRead) {
  ULogWriter w(true, 0);
  w.Format(ULogWriter::kLocalPosition);
  w.Format(ULogWriter::kAttitude);
  w.Subscribe(0, 1, "vehicle_local_position");
  w.Subscribe(0, 2, "vehicle_attitude");
  for (int i = 0; i < 5; ++i) {
    w.Data(2, ULogWriter::Attitude(1000 * i, {1, 0, 0, 0}));
    w.Data(1, ULogWriter::LocalPosition(1000 * i, 1.f, 0, 0));
  }
  // A message cut short by a crash: its header claims 40 bytes, 6 follow.
  Put<std::uint16_t>(&w.data(), 40);
  w.data().push_back('D');
  w.data().append(6, '\x01');
  const std::uint64_t appended_at = w.data().size();
  std::memcpy(&w.data()[16 + 3 + 16], &appended_at, 8);
  for (int i = 5; i < 8; ++i) {
    w.Data(2, ULogWriter::Attitude(1000 * i, {1, 0, 0, 0}));
    w.Data(1, ULogWriter::LocalPosition(1000 * i, 1.f, 0, 0));
  }
  VelocityStream s;
  std::vector<std::string> notes;
  ASSERT_TRUE(ReadBuffer(w.data(), LogFormat::kULog, {}, &s, &notes).ok());
  EXPECT_EQ(s.size(), 8u);
  EXPECT_TRUE(AnyContains(notes, "appended")) << ::testing::PrintToString(notes);
}

TEST(ULogReader, DropoutsAndLoggedStringsAreReported) {
  ULogWriter w;
  w.Format(ULogWriter::kAttitude);
  w.Subscribe(0, 2, "vehicle_attitude");
  w.Dropout(30);
  w.Log(2000000, "Takeoff detected");
  readers::LogContents contents;
  ASSERT_TRUE(readers::ParseLogBuffer(w.data(), LogFormat::kULog, "a.ulg", {}, &contents).ok());
  EXPECT_TRUE(AnyContains(contents.notes, "1 dropouts, 30 ms"));
  ASSERT_EQ(contents.texts.size(), 1u);
  EXPECT_EQ(contents.texts[0].text, "Takeoff detected");
  EXPECT_DOUBLE_EQ(contents.texts[0].t_s, 2.0);
}

TEST(ULogReaderBadInput, TruncatedHeaderNamesOffsetAndExpectation) {
  readers::LogContents contents;
  const Status s = readers::ParseLogBuffer(EastboundLog(5).substr(0, 10), LogFormat::kULog,
                                           "cut.ulg", {}, &contents);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("cut.ulg"), std::string::npos);
  EXPECT_NE(s.message().find("offset 0"), std::string::npos);
  EXPECT_NE(s.message().find("16-byte ULog header"), std::string::npos) << s.message();
}

TEST(ULogReaderBadInput, TruncatedDefinitionsIsAnError) {
  const std::string log = EastboundLog(5);
  // Cut inside the first format message (after the 16-byte header and the
  // 43-byte flag bits message).
  readers::LogContents contents;
  const Status s = readers::ParseLogBuffer(log.substr(0, 16 + 43 + 20), LogFormat::kULog,
                                           "cut.ulg", {}, &contents);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("offset 59"), std::string::npos) << s.message();
  EXPECT_NE(s.message().find("truncated definitions"), std::string::npos);
}

TEST(ULogReaderBadInput, TruncatedDataKeepsWholeMessagesAndSaysWhere) {
  const std::string log = EastboundLog(20);
  VelocityStream s;
  std::vector<std::string> notes;
  ASSERT_TRUE(ReadBuffer(log.substr(0, log.size() - 30), LogFormat::kULog, {}, &s, &notes).ok());
  EXPECT_TRUE(AnyContains(notes, "truncated last message")) << ::testing::PrintToString(notes);
  EXPECT_TRUE(AnyContains(notes, "offset "));
  EXPECT_GT(s.size(), 10u);
}

TEST(ULogReaderBadInput, CorruptBytesAreSkippedToTheNextSync) {
  ULogWriter w;
  w.Format(ULogWriter::kLocalPosition);
  w.Format(ULogWriter::kAttitude);
  w.Subscribe(0, 1, "vehicle_local_position");
  w.Subscribe(0, 2, "vehicle_attitude");
  w.Data(2, ULogWriter::Attitude(0, {1, 0, 0, 0}));
  w.Data(1, ULogWriter::LocalPosition(0, 1.f, 0, 0));
  const std::size_t corrupt_at = w.data().size();
  w.data().append("\x05\x00\x7f garbage", 11);
  w.Sync();
  w.Data(1, ULogWriter::LocalPosition(1000, 1.f, 0, 0));
  VelocityStream s;
  std::vector<std::string> notes;
  ASSERT_TRUE(ReadBuffer(w.data(), LogFormat::kULog, {}, &s, &notes).ok());
  EXPECT_EQ(s.size(), 2u);
  EXPECT_TRUE(AnyContains(notes, "offset " + std::to_string(corrupt_at) + ": corrupt message"))
      << ::testing::PrintToString(notes);
}

TEST(ULogReaderBadInput, UnknownEmptyAndWrongTopicsAreClearErrors) {
  ULogWriter w;
  w.Format(ULogWriter::kLocalPosition);
  w.Format(ULogWriter::kAttitude);
  w.Subscribe(0, 1, "vehicle_local_position");
  w.Subscribe(0, 2, "vehicle_attitude");
  w.Data(2, ULogWriter::Attitude(0, {1, 0, 0, 0}));
  VelocityStream s;
  std::vector<std::string> notes;
  ReadOptions o;
  o.topic = "vehicle_gps_position";
  Status st = ReadBuffer(w.data(), LogFormat::kULog, o, &s, &notes);
  ASSERT_FALSE(st.ok());
  EXPECT_NE(st.message().find("no topic 'vehicle_gps_position'"), std::string::npos);
  EXPECT_NE(st.message().find("--topic vehicle_attitude --instance 0"), std::string::npos);
  o.topic = "vehicle_local_position";
  st = ReadBuffer(w.data(), LogFormat::kULog, o, &s, &notes);
  ASSERT_FALSE(st.ok());
  EXPECT_NE(st.message().find("has no messages"), std::string::npos) << st.message();
  o.topic = "vehicle_attitude";
  st = ReadBuffer(w.data(), LogFormat::kULog, o, &s, &notes);
  ASSERT_FALSE(st.ok());
  EXPECT_NE(st.message().find("holds no velocity"), std::string::npos) << st.message();
}

TEST(ULogReaderBadInput, BadFormatAndUnknownFlagsAreRejected) {
  ULogWriter w;
  w.Format("broken_format_without_colon");
  readers::LogContents contents;
  Status st = readers::ParseLogBuffer(w.data(), LogFormat::kULog, "f.ulg", {}, &contents);
  ASSERT_FALSE(st.ok());
  EXPECT_NE(st.message().find("offset 59: bad format message"), std::string::npos) << st.message();
  std::string flags = ULogWriter().data();
  flags[16 + 3 + 8] = 0x02;  // An incompatible flag this reader does not know.
  st = readers::ParseLogBuffer(flags, LogFormat::kULog, "f.ulg", {}, &contents);
  ASSERT_FALSE(st.ok());
  EXPECT_NE(st.message().find("incompatible flag"), std::string::npos);
}

}  // namespace
}  // namespace lostplot::test
