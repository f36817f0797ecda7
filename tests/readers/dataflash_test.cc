// ArduPilot DataFlash reader: FMT-driven decoding of XKF1 per core with the
// rotation by the message's own Roll/Pitch/Yaw, MSG text, and bad input.
#include "log_writers.h"
#include "reader_test_util.h"

namespace lostplot::test {
namespace {

using readers::LogFormat;
using readers::ReadOptions;

// Core 0 yawed 90 degrees flying east at 1 m/s; core 1 rolled 90 degrees
// descending at 2 m/s; both at 10 Hz.
std::string TwoCoreLog(int samples) {
  DataFlashWriter w;
  w.DefineXkf1AndMsg();
  w.Message(DataFlashWriter::kMsg, DataFlashWriter::Msg(500000, "EKF variance"));
  for (int i = 0; i < samples; ++i) {
    const std::uint64_t t = 1000000 + 100000 * i;
    w.Message(DataFlashWriter::kXkf1, DataFlashWriter::Xkf1(t, 0, 0, 0, 90, 0, 1, 0));
    w.Message(DataFlashWriter::kXkf1, DataFlashWriter::Xkf1(t, 1, 90, 0, 0, 0, 0, 2));
  }
  return w.data();
}

TEST(DataFlashReader, PrimaryCoreRotatedWithItsOwnAttitude) {
  VelocityStream s;
  std::vector<std::string> notes;
  readers::LogContents contents;
  ASSERT_TRUE(ReadBuffer(TwoCoreLog(30), LogFormat::kDataFlash, {}, &s, &notes, &contents).ok());
  ASSERT_EQ(s.size(), 30u);
  EXPECT_DOUBLE_EQ(s.t_s[0], 1.0);
  EXPECT_DOUBLE_EQ(s.t_s[29], 3.9);
  EXPECT_NEAR(s.vx_mps[3], 1.0, 1e-6);
  EXPECT_NEAR(s.vy_mps[3], 0.0, 1e-6);
  EXPECT_NEAR(s.vz_mps[3], 0.0, 1e-6);
  ASSERT_EQ(contents.texts.size(), 1u);
  EXPECT_EQ(contents.texts[0].text, "EKF variance");
  EXPECT_DOUBLE_EQ(contents.texts[0].t_s, 0.5);
}

TEST(DataFlashReader, SecondCoreByInstance) {
  VelocityStream s;
  std::vector<std::string> notes;
  ReadOptions o;
  o.topic = "XKF1";
  o.instance = 1;
  ASSERT_TRUE(ReadBuffer(TwoCoreLog(30), LogFormat::kDataFlash, o, &s, &notes).ok());
  // Rolled 90 degrees right: down is body +y.
  EXPECT_NEAR(s.vx_mps[0], 0.0, 1e-6);
  EXPECT_NEAR(s.vy_mps[0], 2.0, 1e-6);
  EXPECT_NEAR(s.vz_mps[0], 0.0, 1e-6);
}

TEST(DataFlashReaderBadInput, NoHeaderIsAnErrorAtOffsetZero) {
  readers::LogContents contents;
  const Status st = readers::ParseLogBuffer("hello world", LogFormat::kDataFlash, "x.bin", {}, &contents);
  ASSERT_FALSE(st.ok());
  EXPECT_NE(st.message().find("x.bin: DataFlash offset 0"), std::string::npos) << st.message();
  EXPECT_NE(st.message().find("A3 95"), std::string::npos);
}

TEST(DataFlashReaderBadInput, GarbageIsSkippedAndReported) {
  std::string log = TwoCoreLog(10);
  const std::size_t at = log.size();
  log += "\x01\x02\x03 not a message";
  log += TwoCoreLog(2).substr(89);  // Whole messages again (FMT of FMT cut).
  VelocityStream s;
  std::vector<std::string> notes;
  ASSERT_TRUE(ReadBuffer(log, LogFormat::kDataFlash, {}, &s, &notes).ok());
  EXPECT_TRUE(AnyContains(notes, "the first at offset " + std::to_string(at)))
      << ::testing::PrintToString(notes);
}

TEST(DataFlashReaderBadInput, TruncatedLastMessageIsReported) {
  const std::string log = TwoCoreLog(10);
  VelocityStream s;
  std::vector<std::string> notes;
  ASSERT_TRUE(ReadBuffer(log.substr(0, log.size() - 7), LogFormat::kDataFlash, {}, &s, &notes).ok());
  EXPECT_EQ(s.size(), 10u);  // The cut message was core 1's.
  EXPECT_TRUE(AnyContains(notes, "truncated last 'XKF1' message")) << ::testing::PrintToString(notes);
}

TEST(DataFlashReaderBadInput, FmtThatDoesNotFitIsCountedNotDecoded) {
  DataFlashWriter w;
  w.Fmt(200, 10, "XKF1", "QBccCfffffffccce",
        "TimeUS,C,Roll,Pitch,Yaw,VN,VE,VD,dPD,PN,PE,PD,GX,GY,GZ,OH");
  w.Message(200, std::string(7, '\0'));
  VelocityStream s;
  std::vector<std::string> notes;
  const Status st = ReadBuffer(w.data(), LogFormat::kDataFlash, {}, &s, &notes);
  ASSERT_FALSE(st.ok());
  EXPECT_TRUE(AnyContains(notes, "does not fit its length 10")) << ::testing::PrintToString(notes);
}

}  // namespace
}  // namespace lostplot::test
