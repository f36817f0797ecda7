// ROS 1 bags (none, bz2, lz4 chunks), MCAP (none, lz4, zstd chunks), ROS 2
// .db3 and bag folders: round trips of Odometry, TwistStamped and poses,
// the default choice, and bad input.
#include <sqlite3.h>

#include <cmath>

#include "log_writers.h"
#include "reader_test_util.h"

namespace lostplot::test {
namespace {

using readers::LogFormat;
using readers::ReadOptions;

RosMessage Odom(int i, double stamp_offset_s = 0.0) {
  RosMessage m;
  const double t = 100.0 + 0.02 * i + stamp_offset_s;
  m.sec = static_cast<std::uint32_t>(t);
  m.nsec = static_cast<std::uint32_t>(std::llround((t - m.sec) * 1e9));
  m.v = {0.5 + 0.01 * i, -0.25, 0.125};
  return m;
}

// A bag with /odom (Odometry) stamped 0.5 s after its record time.
std::string OdomBag(const std::string& compression, int n = 40) {
  BagWriter w(compression);
  const auto odom = w.Connection("/odom", "nav_msgs/Odometry");
  const auto chatter = w.Connection("/chatter", "std_msgs/String");
  for (int i = 0; i < n; ++i) {
    const RosMessage m = Odom(i, 0.5);
    const RosMessage record = Odom(i);
    w.Message(odom, record.sec, record.nsec, Ros1Serialize(m, RosKind::kOdometry));
    w.Message(chatter, record.sec, record.nsec, std::string("\x02\0\0\0hi", 6));
    if (i % 16 == 15) w.FlushChunk();
  }
  return w.Finish();
}

class Ros1BagCompression : public ::testing::TestWithParam<std::string> {};

TEST_P(Ros1BagCompression, OdometryRoundTripOnHeaderStamps) {
  VelocityStream s;
  std::vector<std::string> notes;
  ASSERT_TRUE(ReadBuffer(OdomBag(GetParam()), LogFormat::kRos1Bag, {}, &s, &notes).ok())
      << ::testing::PrintToString(notes);
  ASSERT_EQ(s.size(), 40u);
  for (int i = 0; i < 40; ++i) {
    EXPECT_NEAR(s.t_s[i], 100.5 + 0.02 * i, 1e-9);  // Header stamp, not record time.
    EXPECT_DOUBLE_EQ(s.vx_mps[i], 0.5 + 0.01 * i);  // Twist is body (child frame).
    EXPECT_DOUBLE_EQ(s.vy_mps[i], -0.25);
    EXPECT_DOUBLE_EQ(s.vz_mps[i], 0.125);
  }
}

INSTANTIATE_TEST_SUITE_P(Chunks, Ros1BagCompression,
                         ::testing::Values("none", "bz2", "lz4"));

TEST(Ros1Bag, ZeroStampFallsBackToRecordTime) {
  BagWriter w;
  const auto c = w.Connection("/vel", "geometry_msgs/TwistStamped");
  for (int i = 0; i < 5; ++i) {
    RosMessage m;
    m.v = {1, 2, 3};
    w.Message(c, 7, 100000000u * i, Ros1Serialize(m, RosKind::kTwistStamped));
  }
  VelocityStream s;
  std::vector<std::string> notes;
  ASSERT_TRUE(ReadBuffer(w.Finish(), LogFormat::kRos1Bag, {}, &s, &notes).ok());
  ASSERT_EQ(s.size(), 5u);
  EXPECT_NEAR(s.t_s[3], 7.3, 1e-9);
  EXPECT_DOUBLE_EQ(s.vz_mps[3], 3.0);
}

// Poses moving north-east... in the world at (1, 2, 0) m/s, yawed 90 degrees.
std::string PoseBag() {
  BagWriter w;
  const auto a = w.Connection("/slam", "geometry_msgs/PoseStamped");
  const auto b = w.Connection("/gt", "geometry_msgs/PoseStamped");
  for (int i = 0; i < 30; ++i) {
    RosMessage m;
    const double t = 10 + 0.1 * i;
    m.sec = static_cast<std::uint32_t>(t);
    m.nsec = static_cast<std::uint32_t>(std::llround((t - m.sec) * 1e9));
    m.p = {1.0 * 0.1 * i, 2.0 * 0.1 * i, 0.0};
    m.q_xyzw = {0, 0, std::sqrt(0.5), std::sqrt(0.5)};
    w.Message(a, m.sec, m.nsec, Ros1Serialize(m, RosKind::kPoseStamped));
    w.Message(b, m.sec, m.nsec, Ros1Serialize(m, RosKind::kPoseStamped));
  }
  return w.Finish();
}

TEST(Ros1Bag, PosesOnlyAreRefusedUnlessFromPoses) {
  VelocityStream s;
  std::vector<std::string> notes;
  Status st = ReadBuffer(PoseBag(), LogFormat::kRos1Bag, {}, &s, &notes);
  ASSERT_FALSE(st.ok());
  EXPECT_NE(st.message().find("only poses"), std::string::npos) << st.message();
  EXPECT_NE(st.message().find("--topic /slam"), std::string::npos);
  EXPECT_NE(st.message().find("--from-poses"), std::string::npos);
  ReadOptions o;
  o.from_poses = true;
  st = ReadBuffer(PoseBag(), LogFormat::kRos1Bag, o, &s, &notes);
  ASSERT_FALSE(st.ok());  // Two pose topics: choose one.
  EXPECT_NE(st.message().find("--topic /gt"), std::string::npos) << st.message();
  o.topic = "/gt";
  ASSERT_TRUE(ReadBuffer(PoseBag(), LogFormat::kRos1Bag, o, &s, &notes).ok());
  ASSERT_EQ(s.size(), 28u);  // The two end poses give no sample.
  // World (1, 2, 0) with body x along world y: body (2, -1, 0).
  EXPECT_NEAR(s.vx_mps[10], 2.0, 1e-6);
  EXPECT_NEAR(s.vy_mps[10], -1.0, 1e-6);
  EXPECT_NEAR(s.vz_mps[10], 0.0, 1e-9);
}

TEST(Ros1Bag, TwoVelocityTopicsListTheFlags) {
  BagWriter w;
  const auto a = w.Connection("/odom", "nav_msgs/Odometry");
  const auto b = w.Connection("/vel", "geometry_msgs/TwistStamped");
  w.Message(a, 1, 0, Ros1Serialize(Odom(0), RosKind::kOdometry));
  w.Message(b, 1, 0, Ros1Serialize(Odom(0), RosKind::kTwistStamped));
  VelocityStream s;
  std::vector<std::string> notes;
  const Status st = ReadBuffer(w.Finish(), LogFormat::kRos1Bag, {}, &s, &notes);
  ASSERT_FALSE(st.ok());
  EXPECT_NE(st.message().find("2 topics hold velocity"), std::string::npos);
  EXPECT_NE(st.message().find("--topic /odom"), std::string::npos);
  EXPECT_NE(st.message().find("--topic /vel"), std::string::npos);
}

TEST(Ros1BagBadInput, CorruptBz2ChunkNamesTheChunkOffset) {
  std::string bag = OdomBag("bz2");
  // The first chunk record starts right after the 4096-byte header record;
  // its compressed data after a header of about 60 bytes.
  const std::size_t chunk_at = 13 + 4096;
  for (std::size_t i = chunk_at + 200; i < chunk_at + 264; ++i) bag[i] ^= 0x5a;
  readers::LogContents contents;
  const Status st = readers::ParseLogBuffer(bag, LogFormat::kRos1Bag, "b.bag", {}, &contents);
  ASSERT_FALSE(st.ok());
  EXPECT_NE(st.message().find("b.bag"), std::string::npos);
  EXPECT_NE(st.message().find("chunk at offset 4109: corrupt bz2"), std::string::npos)
      << st.message();
}

TEST(Ros1BagBadInput, TruncatedBagNamesTheRecordOffset) {
  const std::string bag = OdomBag("none");
  readers::LogContents contents;
  const Status st = readers::ParseLogBuffer(bag.substr(0, 13 + 4096 + 100), LogFormat::kRos1Bag,
                                            "t.bag", {}, &contents);
  ASSERT_FALSE(st.ok());
  EXPECT_NE(st.message().find("t.bag: ROS bag offset 4109: truncated record"), std::string::npos)
      << st.message();
}

TEST(Ros1BagBadInput, WrongTypeAndUndecodableMessages) {
  VelocityStream s;
  std::vector<std::string> notes;
  ReadOptions o;
  o.topic = "/chatter";
  Status st = ReadBuffer(OdomBag("none"), LogFormat::kRos1Bag, o, &s, &notes);
  ASSERT_FALSE(st.ok());
  EXPECT_NE(st.message().find("std_msgs/String, which holds no velocity"), std::string::npos)
      << st.message();
  // An "Odometry" topic whose messages are too short for the type.
  BagWriter w;
  const auto c = w.Connection("/odom", "nav_msgs/Odometry");
  w.Message(c, 1, 0, std::string(20, '\0'));
  notes.clear();
  st = ReadBuffer(w.Finish(), LogFormat::kRos1Bag, {}, &s, &notes);
  ASSERT_FALSE(st.ok());
  EXPECT_NE(st.message().find("none could be decoded"), std::string::npos) << st.message();
  EXPECT_NE(st.message().find("message ends inside"), std::string::npos);
}

// ------------------------------------------------------------------ MCAP --
std::string OdomMcap(const std::string& compression, int n = 50) {
  McapWriter w(compression);
  const auto odom = w.Channel("/odom", "nav_msgs/msg/Odometry");
  const auto tf = w.Channel("/tf", "tf2_msgs/msg/TFMessage");
  for (int i = 0; i < n; ++i) {
    const RosMessage m = Odom(i, 0.25);
    w.Message(odom, 100000000000ull + 20000000ull * i, CdrSerialize(m, RosKind::kOdometry));
    w.Message(tf, 100000000000ull + 20000000ull * i, std::string(8, '\0'));
    if (i % 20 == 19) w.FlushChunk();
  }
  return w.Finish();
}

class McapCompression : public ::testing::TestWithParam<std::string> {};

TEST_P(McapCompression, CdrOdometryRoundTrip) {
  VelocityStream s;
  std::vector<std::string> notes;
  ASSERT_TRUE(ReadBuffer(OdomMcap(GetParam()), LogFormat::kMcap, {}, &s, &notes).ok());
  ASSERT_EQ(s.size(), 50u);
  EXPECT_NEAR(s.t_s[7], 100.25 + 0.02 * 7, 1e-9);
  EXPECT_DOUBLE_EQ(s.vx_mps[7], 0.5 + 0.07);
  EXPECT_DOUBLE_EQ(s.vy_mps[7], -0.25);
  EXPECT_DOUBLE_EQ(s.vz_mps[7], 0.125);
}

INSTANTIATE_TEST_SUITE_P(Chunks, McapCompression, ::testing::Values("", "lz4", "zstd"));

TEST(McapBadInput, CorruptZstdChunkIsAnError) {
  std::string mcap = OdomMcap("zstd");
  const std::size_t mid = mcap.size() / 2;
  for (std::size_t i = mid; i < mid + 40; ++i) mcap[i] ^= 0x33;
  readers::LogContents contents;
  const Status st = readers::ParseLogBuffer(mcap, LogFormat::kMcap, "c.mcap", {}, &contents);
  ASSERT_FALSE(st.ok());
  EXPECT_NE(st.message().find("c.mcap"), std::string::npos);
  EXPECT_NE(st.message().find("offset"), std::string::npos) << st.message();
  EXPECT_NE(st.message().find("corrupt"), std::string::npos) << st.message();
}

TEST(McapBadInput, TruncatedFileNamesOffset) {
  const std::string mcap = OdomMcap("");
  readers::LogContents contents;
  const Status st = readers::ParseLogBuffer(mcap.substr(0, mcap.size() / 2), LogFormat::kMcap,
                                            "t.mcap", {}, &contents);
  ASSERT_FALSE(st.ok());
  EXPECT_NE(st.message().find("t.mcap: MCAP offset "), std::string::npos) << st.message();
  EXPECT_NE(st.message().find("truncated record"), std::string::npos);
}

TEST(McapBadInput, UnknownTopicListsWhatIsThere) {
  VelocityStream s;
  std::vector<std::string> notes;
  ReadOptions o;
  o.topic = "/odometry/filtered";
  const Status st = ReadBuffer(OdomMcap(""), LogFormat::kMcap, o, &s, &notes);
  ASSERT_FALSE(st.ok());
  EXPECT_NE(st.message().find("no topic '/odometry/filtered'"), std::string::npos);
  EXPECT_NE(st.message().find("--topic /odom"), std::string::npos);
  EXPECT_NE(st.message().find("--topic /tf"), std::string::npos);
}

// ------------------------------------------------------------ ROS 2 db3 --
void WriteDb3(const std::string& path, int first, int n, bool empty_topic = false) {
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open(path.c_str(), &db), SQLITE_OK);
  ASSERT_EQ(sqlite3_exec(db,
                         "CREATE TABLE topics(id INTEGER PRIMARY KEY, name TEXT, type TEXT,"
                         " serialization_format TEXT, offered_qos_profiles TEXT);"
                         "CREATE TABLE messages(id INTEGER PRIMARY KEY, topic_id INTEGER,"
                         " timestamp INTEGER, data BLOB);"
                         "INSERT INTO topics VALUES(1, '/cmd_vel_stamped',"
                         " 'geometry_msgs/msg/TwistStamped', 'cdr', '');"
                         "INSERT INTO topics VALUES(2, '/empty', 'nav_msgs/msg/Odometry', 'cdr', '');",
                         nullptr, nullptr, nullptr),
            SQLITE_OK);
  sqlite3_stmt* stmt = nullptr;
  sqlite3_prepare_v2(db, "INSERT INTO messages(topic_id, timestamp, data) VALUES(1, ?, ?)", -1,
                     &stmt, nullptr);
  for (int i = first; i < first + n && !empty_topic; ++i) {
    const RosMessage m = Odom(i);
    const std::string data = CdrSerialize(m, RosKind::kTwistStamped);
    sqlite3_bind_int64(stmt, 1, 100000000000ll + 20000000ll * i);
    sqlite3_bind_blob(stmt, 2, data.data(), static_cast<int>(data.size()), SQLITE_TRANSIENT);
    ASSERT_EQ(sqlite3_step(stmt), SQLITE_DONE);
    sqlite3_reset(stmt);
  }
  sqlite3_finalize(stmt);
  sqlite3_close(db);
}

TEST(Ros2Db3, TwistStampedRoundTripFromFileAndFolder) {
  TempDir dir;
  const std::string one = dir.path() + "/bag_0.db3";
  const std::string two = dir.path() + "/bag_1.db3";
  WriteDb3(one, 0, 30);
  WriteDb3(two, 30, 20);
  VelocityStream s;
  std::vector<std::string> notes;
  ReadOptions o;
  o.topic = "/cmd_vel_stamped";
  ASSERT_TRUE(readers::ReadVelocity(one, o, &s, &notes).ok());
  ASSERT_EQ(s.size(), 30u);
  EXPECT_NEAR(s.t_s[3], 100.06, 1e-9);
  EXPECT_DOUBLE_EQ(s.vx_mps[3], 0.53);
  // The folder: metadata.yaml lists both files.
  dir.File("metadata.yaml",
           "rosbag2_bagfile_information:\n  version: 5\n  storage_identifier: sqlite3\n"
           "  relative_file_paths:\n    - bag_0.db3\n    - bag_1.db3\n");
  ASSERT_TRUE(readers::ReadVelocity(dir.path(), o, &s, &notes).ok());
  ASSERT_EQ(s.size(), 50u);
  EXPECT_DOUBLE_EQ(s.vx_mps[45], 0.5 + 0.45);
  readers::LogFormat format;
  ASSERT_TRUE(readers::DetectFormat(dir.path(), &format).ok());
  EXPECT_EQ(format, readers::LogFormat::kRos2BagDir);
}

TEST(Ros2Db3, FolderWithMcapFile) {
  TempDir dir;
  dir.File("run_0.mcap", OdomMcap("zstd"));
  dir.File("metadata.yaml",
           "rosbag2_bagfile_information:\n  storage_identifier: mcap\n"
           "  relative_file_paths: [run_0.mcap]\n");
  VelocityStream s;
  std::vector<std::string> notes;
  ASSERT_TRUE(readers::ReadVelocity(dir.path(), {}, &s, &notes).ok());
  EXPECT_EQ(s.size(), 50u);
}

TEST(Ros2Db3BadInput, EmptyTopicAndMissingFile) {
  TempDir dir;
  const std::string path = dir.path() + "/empty.db3";
  WriteDb3(path, 0, 0, true);
  VelocityStream s;
  std::vector<std::string> notes;
  ReadOptions o;
  o.topic = "/empty";
  Status st = readers::ReadVelocity(path, o, &s, &notes);
  ASSERT_FALSE(st.ok());
  EXPECT_NE(st.message().find("'/empty' (nav_msgs/msg/Odometry) has no messages"),
            std::string::npos) << st.message();
  dir.File("metadata.yaml", "rosbag2_bagfile_information:\n  relative_file_paths: [gone.db3]\n");
  st = readers::ReadVelocity(dir.path(), {}, &s, &notes);
  ASSERT_FALSE(st.ok());
  EXPECT_NE(st.message().find("gone.db3: listed in metadata.yaml but missing"), std::string::npos)
      << st.message();
  const std::string not_db = dir.File("junk.db3", std::string("SQLite format 3\0garbage", 23));
  st = readers::ReadVelocity(not_db, {}, &s, &notes);
  ASSERT_FALSE(st.ok());
  EXPECT_NE(st.message().find("junk.db3"), std::string::npos) << st.message();
}

}  // namespace
}  // namespace lostplot::test

namespace lostplot::test {
namespace {

bool Built(const std::string& feature) {
  for (const auto& [name, built] : readers::OptionalFeatures()) {
    if (name == feature) return built;
  }
  return false;
}

// An optional decoder either works or says, as Status::Unavailable (exit code
// 6 in the executable), which package the build lacked.
TEST(OptionalFeatures, ZstdChunksReadOrSayUnavailable) {
  VelocityStream s;
  std::vector<std::string> notes;
  const Status st = ReadBuffer(OdomMcap("zstd"), readers::LogFormat::kMcap, {}, &s, &notes);
  if (Built("zstd")) {
    EXPECT_TRUE(st.ok()) << st.message();
  } else {
    EXPECT_EQ(st.code(), StatusCode::kUnavailable);
    EXPECT_NE(st.message().find("libzstd-dev"), std::string::npos) << st.message();
  }
}

TEST(OptionalFeatures, Bz2AndLz4BagChunksReadOrSayUnavailable) {
  for (const char* method : {"bz2", "lz4"}) {
    VelocityStream s;
    std::vector<std::string> notes;
    const Status st = ReadBuffer(OdomBag(method), readers::LogFormat::kRos1Bag, {}, &s, &notes);
    if (Built(method)) {
      EXPECT_TRUE(st.ok()) << st.message();
    } else {
      EXPECT_EQ(st.code(), StatusCode::kUnavailable) << method;
    }
  }
}

// A bag folder whose file is compressed whole (rosbag2 compression_mode FILE).
TEST(Ros2Db3, FolderWithZstdCompressedMcapFile) {
  TempDir dir;
  dir.File("run_0.mcap.zstd", Compress(OdomMcap(""), "zstd"));
  dir.File("metadata.yaml",
           "rosbag2_bagfile_information:\n  compression_mode: FILE\n"
           "  compression_format: zstd\n  relative_file_paths: [run_0.mcap.zstd]\n");
  VelocityStream s;
  std::vector<std::string> notes;
  const Status st = readers::ReadVelocity(dir.path(), {}, &s, &notes);
  ASSERT_TRUE(st.ok()) << st.message();
  EXPECT_EQ(s.size(), 50u);
}

}  // namespace
}  // namespace lostplot::test
