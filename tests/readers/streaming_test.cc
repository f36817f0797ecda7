// Binary logs read from a file in blocks (issue 17): ReadLog and
// ReadVelocity of a ULog, DataFlash, ROS 1 bag or MCAP file (ByteSource,
// two passes for the selection)
// give exactly what the whole-file parse of the same bytes gives, on the
// shared real logs at several block sizes and on a synthetic log cut at
// every byte; errors name the same offsets.
#include <array>
#include <cstdio>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <limits>

#include "log_writers.h"
#include "reader_test_util.h"

namespace lostplot::test {
namespace {

using readers::LogContents;
using readers::LogFormat;
using readers::ReadOptions;

constexpr float kSqrtHalf = 0.70710678f;  // cos(45 deg) = sin(45 deg).

// Bitwise equality of doubles (NaN times of empty series compare equal).
bool Same(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

template <typename T>
bool SameArrays(const std::vector<T>& a, const std::vector<T>& b) {
  return a.size() == b.size() &&
         (a.empty() || std::memcmp(a.data(), b.data(), a.size() * sizeof(T)) == 0);
}

void ExpectSameContents(const LogContents& a, const LogContents& b, const std::string& what) {
  EXPECT_EQ(a.format, b.format) << what;
  EXPECT_EQ(a.notes, b.notes) << what;
  ASSERT_EQ(a.texts.size(), b.texts.size()) << what;
  for (std::size_t i = 0; i < a.texts.size(); ++i) {
    EXPECT_TRUE(Same(a.texts[i].t_s, b.texts[i].t_s)) << what;
    EXPECT_EQ(a.texts[i].text, b.texts[i].text) << what;
  }
  ASSERT_EQ(a.series.size(), b.series.size()) << what;
  for (std::size_t i = 0; i < a.series.size(); ++i) {
    const readers::Series& x = a.series[i];
    const readers::Series& y = b.series[i];
    const std::string at = what + " series " + x.topic;
    EXPECT_EQ(x.topic, y.topic) << at;
    EXPECT_EQ(x.type, y.type) << at;
    EXPECT_EQ(x.instance, y.instance) << at;
    EXPECT_EQ(x.count, y.count) << at;
    EXPECT_TRUE(Same(x.first_t_s, y.first_t_s)) << at;
    EXPECT_TRUE(Same(x.last_t_s, y.last_t_s)) << at;
    EXPECT_EQ(x.kind, y.kind) << at;
    EXPECT_EQ(x.frame, y.frame) << at;
    EXPECT_EQ(x.note, y.note) << at;
    EXPECT_EQ(x.attitude_topic, y.attitude_topic) << at;
    EXPECT_TRUE(SameArrays(x.t_s, y.t_s)) << at;
    EXPECT_TRUE(SameArrays(x.v_mps, y.v_mps)) << at;
    EXPECT_TRUE(SameArrays(x.q, y.q)) << at;
    EXPECT_TRUE(SameArrays(x.p_m, y.p_m)) << at;
    EXPECT_TRUE(SameArrays(x.f_mps2, y.f_mps2)) << at;
    EXPECT_TRUE(SameArrays(x.w_rps, y.w_rps)) << at;
  }
}

void ExpectSameStreams(const VelocityStream& a, const VelocityStream& b, const std::string& what) {
  EXPECT_EQ(a.source, b.source) << what;
  EXPECT_TRUE(SameArrays(a.t_s, b.t_s)) << what;
  EXPECT_TRUE(SameArrays(a.vx_mps, b.vx_mps)) << what;
  EXPECT_TRUE(SameArrays(a.vy_mps, b.vy_mps)) << what;
  EXPECT_TRUE(SameArrays(a.vz_mps, b.vz_mps)) << what;
  EXPECT_EQ(a.extra_names, b.extra_names) << what;
  ASSERT_EQ(a.extra_columns.size(), b.extra_columns.size()) << what;
  for (std::size_t k = 0; k < a.extra_columns.size(); ++k) {
    EXPECT_TRUE(SameArrays(a.extra_columns[k], b.extra_columns[k])) << what << " " << a.extra_names[k];
  }
  EXPECT_EQ(a.comments, b.comments) << what;
}

// The whole-file path: the bytes in memory, parsed, then the selection.
Status WholeFile(const std::string& data, LogFormat format, const std::string& name,
                 const ReadOptions& options, LogContents* contents, VelocityStream* stream,
                 std::vector<std::string>* notes) {
  Status status = readers::ParseLogBuffer(data, format, name, options, contents);
  if (!status.ok()) return status;
  notes->insert(notes->end(), contents->notes.begin(), contents->notes.end());
  return readers::SelectVelocity(*contents, options, stream, notes);
}

// How many StreamVelocity runs streamed (the rest fell back to the whole
// path), so that tests can tell that both happened.
std::size_t streamed_runs = 0, whole_runs = 0;
// Of the streamed runs, those where the whole path has the IMU channel on
// (the IMU columns unused).
std::size_t streamed_on_runs = 0;

// StreamVelocity of `path` (holding `data`) at chunks of 1, 3 and 4096
// samples, for a reader that uses the IMU columns and for one that does
// not: when it streams, its chunks joined and its notes are exactly the
// whole-file selection's (which must succeed; with the columns used, with
// the IMU channel off); else it says why.
void ExpectStreamedSelectionEqualsWhole(const std::string& path, const std::string& data,
                                        LogFormat format, const ReadOptions& options,
                                        const std::vector<std::size_t>& chunks_of = {1, 3,
                                                                                     4096}) {
  LogContents whole;
  VelocityStream whole_stream;
  std::vector<std::string> whole_notes;
  const Status whole_status =
      WholeFile(data, format, path, options, &whole, &whole_stream, &whole_notes);
  for (const bool imu_columns_used : {true, false})
  for (std::size_t chunk : chunks_of) {
    const std::string what = path + " streamed in chunks of " + std::to_string(chunk) +
                             (imu_columns_used ? "" : ", the IMU columns unused");
    readers::LogInput input;
    ASSERT_TRUE(readers::OpenLogInput(path, &input).ok()) << what;
    VelocityStream joined;
    joined.source = whole_stream.source;
    std::size_t chunks = 0;
    bool sizes_ok = true;
    std::vector<std::string> notes;
    std::string whole_reason;
    const Status status = readers::StreamVelocity(
        input, options, chunk, imu_columns_used,
        [&](const VelocityStream& c) {
          // Every chunk but the last is full; the first holds two at least.
          if (c.size() == 0 || c.size() > std::max<std::size_t>(2, chunk)) sizes_ok = false;
          if (c.source != whole_stream.source) sizes_ok = false;
          for (std::size_t i = 0; i < c.size(); ++i) {
            joined.Append(c.t_s[i], c.vx_mps[i], c.vy_mps[i], c.vz_mps[i]);
          }
          ++chunks;
          return Status::Ok();
        },
        &notes, &whole_reason);
    ASSERT_TRUE(status.ok()) << what << ": " << status.message();
    if (!whole_reason.empty()) {
      ++whole_runs;
      EXPECT_TRUE(notes.empty()) << what;
      continue;
    }
    ++streamed_runs;
    ASSERT_TRUE(whole_status.ok()) << what << " streamed where the whole path fails: "
                                   << whole_status.message();
    if (imu_columns_used) {
      EXPECT_TRUE(whole_stream.extra_columns.empty()) << what << ": streamed with the IMU channel";
    } else if (!whole_stream.extra_columns.empty()) {
      ++streamed_on_runs;
    }
    EXPECT_TRUE(sizes_ok) << what;
    const std::size_t n = whole_stream.size();
    EXPECT_EQ(chunks, chunk >= 2 ? (n + chunk - 1) / chunk : (n >= 2 ? n - 1 : n)) << what;
    EXPECT_TRUE(SameArrays(joined.t_s, whole_stream.t_s)) << what;
    EXPECT_TRUE(SameArrays(joined.vx_mps, whole_stream.vx_mps)) << what;
    EXPECT_TRUE(SameArrays(joined.vy_mps, whole_stream.vy_mps)) << what;
    EXPECT_TRUE(SameArrays(joined.vz_mps, whole_stream.vz_mps)) << what;
    EXPECT_EQ(notes, whole_notes) << what;
  }
}

// Reads `path` (holding `data`) both ways with `options` at each block
// size and expects the same contents, stream, notes and errors; and the
// streamed selection (with the IMU channel as asked, and off) the same.
void ExpectStreamingEqualsWholeFile(const std::string& path, const std::string& data,
                                    LogFormat format, ReadOptions options,
                                    const std::vector<std::size_t>& blocks) {
  LogContents whole;  // Only for the selection's notes and stream.
  VelocityStream whole_stream;
  std::vector<std::string> whole_notes;
  const Status whole_status = WholeFile(data, format, path, options, &whole, &whole_stream, &whole_notes);
  for (std::size_t block : blocks) {
    options.block_bytes = block;
    const std::string what = path + " at " + std::to_string(block) + "-byte blocks";
    LogContents read;
    const Status read_status = readers::ReadLog(path, options, &read);
    // ReadLog fails exactly when the parse does.
    LogContents memory;
    const Status parse_status =
        readers::ParseLogBuffer(data, format, path, options, &memory);
    EXPECT_EQ(read_status.code(), parse_status.code()) << what;
    EXPECT_EQ(read_status.message(), parse_status.message()) << what;
    if (read_status.ok()) ExpectSameContents(read, memory, what);
    VelocityStream stream;
    std::vector<std::string> notes;
    const Status status = readers::ReadVelocity(path, options, &stream, &notes);
    EXPECT_EQ(status.code(), whole_status.code()) << what;
    EXPECT_EQ(status.message(), whole_status.message()) << what;
    EXPECT_EQ(notes, whole_notes) << what;
    if (status.ok()) ExpectSameStreams(stream, whole_stream, what);
  }
  options.block_bytes = blocks.empty() ? 0 : blocks.back();
  // A real log at chunks of 1, 3 and 4096 samples; a synthetic one (cut at
  // every byte, so called once per cut) at one chunk size of 1 to 4 that
  // changes from cut to cut.
  const std::vector<std::size_t> chunks =
      data.size() > 65536 ? std::vector<std::size_t>{1, 3, 4096}
                          : std::vector<std::size_t>{1 + data.size() % 4};
  ExpectStreamedSelectionEqualsWhole(path, data, format, options, chunks);
  if (options.imu_topic.empty()) {
    options.imu_topic = "none";
    ExpectStreamedSelectionEqualsWhole(path, data, format, options, chunks);
  }
}

// Writes `bytes` to `path` plainly (no fsync: these files are read once).
std::string WriteBytes(const std::string& path, const std::string& bytes) {
  std::FILE* f = std::fopen(path.c_str(), "wb");
  EXPECT_NE(f, nullptr) << path;
  if (f == nullptr) return path;
  EXPECT_EQ(std::fwrite(bytes.data(), 1, bytes.size(), f), bytes.size());
  std::fclose(f);
  return path;
}

TEST(ULogStreaming, SharedLogsEqualTheWholeFileParseAtEveryBlockSize) {
  if (!std::filesystem::exists(LOSTPLOT_SHARED_DATA_DIR)) {
    GTEST_SKIP() << "shared data folder " << LOSTPLOT_SHARED_DATA_DIR
                 << " is absent: real-log streaming test skipped";
  }
  const char* files[] = {"px4_ulog_pyulog/sample_log_small.ulg",
                         "px4_ulog_pyulog/sample_logging_tagged_and_default_params.ulg",
                         "px4_ulog_pyulog/sample_px4_events.ulg", "px4_ulog_roboto/test.ulg",
                         "ardupilot_sitl_gps_spoof/00000001.BIN",
                         "ardupilot_sitl_gps_spoof/00000002.BIN",
                         "ardupilot_sitl_gps_spoof/00000231.BIN",
                         "ardupilot_sitl_gps_spoof/00000235.BIN",
                         "ardupilot_sitl_gps_spoof/00000393.BIN",
                         "ardupilot_dronekit_la/log171.bin"};
  for (const char* file : files) {
    const bool ulog = std::string(file).find(".ulg") != std::string::npos;
    const LogFormat format = ulog ? LogFormat::kULog : LogFormat::kDataFlash;
    SCOPED_TRACE(file);
    const std::string path = std::string(LOSTPLOT_SHARED_DATA_DIR) + "/" + file;
    std::string data;
    ASSERT_TRUE(ReadFile(path, &data).ok()) << path;
    // The default choice, a named topic with a named IMU (the IMU channel
    // on), and an IMU that is not there (an error after pass 2).
    ReadOptions named;
    named.topic = ulog ? "vehicle_local_position" : "XKF1";
    named.instance = ulog ? -1 : 1;
    named.imu_topic = ulog ? "sensor_combined" : "IMU";
    ReadOptions missing;
    missing.imu_topic = "no_such_imu";
    ExpectStreamingEqualsWholeFile(path, data, format, {}, {1, 7, 4096, 0});
    ExpectStreamingEqualsWholeFile(path, data, format, named, {13, 0});
    ExpectStreamingEqualsWholeFile(path, data, format, missing, {0});
  }
}

// A small log with most of what a ULog holds: flag bits with appended
// data, two velocity topics, an attitude and an IMU, a logged string, a
// dropout, corrupt bytes before a sync marker and a message cut by the
// appended data.
std::string MixedLog() {
  ULogWriter w(true, 0);
  w.Format(ULogWriter::kLocalPosition);
  w.Format(ULogWriter::kAttitude);
  w.Format("sensor_combined:uint64_t timestamp;float[3] gyro_rad;"
           "float[3] accelerometer_m_s2;");
  w.Subscribe(0, 1, "vehicle_local_position");
  w.Subscribe(0, 2, "vehicle_attitude");
  w.Subscribe(0, 3, "sensor_combined");
  auto imu = [](std::uint64_t t_us, float x) {
    std::string p;
    Put(&p, t_us);
    for (float v : {x, 0.f, 0.f, 0.f, 0.f, -9.8f}) Put(&p, v);
    return p;
  };
  for (int i = 0; i < 30; ++i) {
    w.Data(3, imu(1000000 + 5000 * i, 0.01f * i));
    if (i % 2 == 0) w.Data(2, ULogWriter::Attitude(1000000 + 5000 * i, {kSqrtHalf, 0, 0, kSqrtHalf}));
    if (i % 2 == 1) w.Data(1, ULogWriter::LocalPosition(1000000 + 5000 * i, 0.f, 1.f, 0.1f * i));
    if (i == 10) w.Log(1050000, "Takeoff detected");
    if (i == 12) w.Dropout(20);
    if (i == 15) {
      w.data().append("\x05\x00\x7f garbage", 11);
      w.Sync();
    }
  }
  Put<std::uint16_t>(&w.data(), 40);
  w.data().push_back('D');
  w.data().append(6, '\x01');
  const std::uint64_t appended_at = w.data().size();
  std::memcpy(&w.data()[16 + 3 + 16], &appended_at, 8);
  for (int i = 30; i < 40; ++i) {
    w.Data(3, imu(1000000 + 5000 * i, 0.3f));
    if (i % 2 == 0) w.Data(2, ULogWriter::Attitude(1000000 + 5000 * i, {kSqrtHalf, 0, 0, kSqrtHalf}));
    if (i % 2 == 1) w.Data(1, ULogWriter::LocalPosition(1000000 + 5000 * i, 0.f, 1.f, 0.5f));
  }
  return w.data();
}

TEST(ULogStreaming, AFileCutAtEveryByteReadsAsItsBytesParseInMemory) {
  const std::string log = MixedLog();
  TempDir dir;
  ReadOptions with_imu;
  with_imu.imu_topic = "sensor_combined";
  std::size_t ok = 0, errors = 0;
  for (std::size_t cut = 0; cut <= log.size(); ++cut) {
    const std::string bytes = log.substr(0, cut);
    const std::string path = WriteBytes(dir.path() + "/cut.ulg", bytes);
    ExpectStreamingEqualsWholeFile(path, bytes, LogFormat::kULog, {}, {5});
    // The IMU channel on, at every 5th cut (each cut costs a few parses).
    if (cut % 5 == 0) {
      ExpectStreamingEqualsWholeFile(path, bytes, LogFormat::kULog, with_imu, {64});
    }
    LogContents contents;
    (readers::ReadLog(path, {}, &contents).ok() ? ok : errors) += 1;
    if (HasFailure()) {
      ADD_FAILURE() << "first difference at a cut after " << cut << " bytes";
      break;
    }
  }
  // Both outcomes were exercised: short cuts fail (header, definitions),
  // longer ones give the whole messages before the cut.
  EXPECT_GT(ok, log.size() / 2);
  EXPECT_GT(errors, 50u);
}

// A DataFlash log with two EKF cores, an attitude, an IMU, a text message
// and garbage to resynchronise over.
std::string MixedDataFlash() {
  DataFlashWriter w;
  w.DefineXkf1AndMsg();
  w.Fmt(202, 3 + 8 + 12, "ATT", "Qfff", "TimeUS,Roll,Pitch,Yaw");
  w.Fmt(203, 3 + 8 + 1 + 24, "IMU", "QBffffff", "TimeUS,I,GyrX,GyrY,GyrZ,AccX,AccY,AccZ");
  w.Message(DataFlashWriter::kMsg, DataFlashWriter::Msg(500000, "EKF variance"));
  for (int i = 0; i < 20; ++i) {
    const std::uint64_t t = 1000000 + 20000 * i;
    std::string imu;
    Put(&imu, t);
    Put<std::uint8_t>(&imu, 0);
    for (float v : {0.01f * i, 0.f, 0.f, 0.f, 0.f, -9.8f}) Put(&imu, v);
    w.Message(203, imu);
    std::string att;
    Put(&att, t);
    for (float v : {0.f, 0.f, 90.f}) Put(&att, v);
    w.Message(202, att);
    w.Message(DataFlashWriter::kXkf1, DataFlashWriter::Xkf1(t, 0, 0, 0, 90, 0, 1, 0.1f * i));
    w.Message(DataFlashWriter::kXkf1, DataFlashWriter::Xkf1(t, 1, 90, 0, 0, 0, 0, 2));
    if (i == 7) w.data().append("\xA3\x95\x07junk\xA3", 8);
  }
  return w.data();
}

TEST(DataFlashStreaming, AFileCutAtEveryByteReadsAsItsBytesParseInMemory) {
  const std::string log = MixedDataFlash();
  TempDir dir;
  ReadOptions with_imu;
  with_imu.imu_topic = "IMU";
  std::size_t ok = 0;
  for (std::size_t cut = 0; cut <= log.size(); ++cut) {
    const std::string bytes = log.substr(0, cut);
    const std::string path = WriteBytes(dir.path() + "/cut.bin", bytes);
    ExpectStreamingEqualsWholeFile(path, bytes, LogFormat::kDataFlash, {}, {3});
    // The IMU channel on, at every 5th cut (each cut costs a few parses).
    if (cut % 5 == 0) {
      ExpectStreamingEqualsWholeFile(path, bytes, LogFormat::kDataFlash, with_imu, {100});
    }
    VelocityStream stream;
    std::vector<std::string> notes;
    ok += readers::ReadVelocity(path, {}, &stream, &notes).ok();
    if (HasFailure()) {
      ADD_FAILURE() << "first difference at a cut after " << cut << " bytes";
      break;
    }
  }
  EXPECT_GT(ok, log.size() / 2);
}

// StreamVelocity's reason for the whole path on `path` (empty: streamed).
std::string WholeReason(const std::string& path, const ReadOptions& options) {
  readers::LogInput input;
  EXPECT_TRUE(readers::OpenLogInput(path, &input).ok()) << path;
  std::vector<std::string> notes;
  std::string reason;
  EXPECT_TRUE(readers::StreamVelocity(input, options, 16,
                                      [](const VelocityStream&) { return Status::Ok(); },
                                      &notes, &reason)
                  .ok());
  return reason;
}

// World-frame velocity (vehicle_local_position) and the attitude beside it
// at other times and rates, so that the nearest attitude changes from one
// sample to the next, some too far away (dropped), a repeated stamp and a
// NaN velocity; `backwards` puts one velocity stamp before the one before.
std::string MergeLog(bool backwards) {
  ULogWriter w(false, 0);
  w.Format(ULogWriter::kLocalPosition);
  w.Format(ULogWriter::kAttitude);
  w.Subscribe(0, 1, "vehicle_local_position");
  w.Subscribe(0, 2, "vehicle_attitude");
  for (int i = 0; i < 60; ++i) {
    const std::uint64_t t_us = 1000000 + 20000 * i;
    const float yaw = 0.05f * i;
    if (i < 15 || i > 45) {  // An attitude gap: velocity in it is dropped.
      w.Data(2, ULogWriter::Attitude(t_us + 1500, {std::cos(yaw), 0, 0, std::sin(yaw)}));
    }
    if (i % 3 != 2) {
      std::uint64_t tv_us = 1000000 + 25000 * (i - i / 3) + 333;
      if (i == 19) tv_us -= 25000;  // The stamp of the sample before: repeated.
      if (backwards && i == 40) tv_us -= 75000;
      const float vz = i == 25 ? std::nanf("") : 0.1f * i;
      w.Data(1, ULogWriter::LocalPosition(tv_us, 1.f, -0.5f * (i % 4), vz));
    }
  }
  return w.data();
}

TEST(SelectionStreaming, TheAttitudeMergeStreamsAsTheWholeSeriesAtEveryChunkSize) {
  TempDir dir;
  const std::string log = MergeLog(false);
  const std::string path = WriteBytes(dir.path() + "/merge.ulg", log);
  ASSERT_EQ(WholeReason(path, {}), "");
  std::vector<std::size_t> every;
  for (std::size_t c = 1; c <= 45; ++c) every.push_back(c);
  const std::size_t before = streamed_runs;
  ExpectStreamedSelectionEqualsWhole(path, log, LogFormat::kULog, {}, every);
  EXPECT_EQ(streamed_runs - before, 2 * every.size());  // The IMU columns used and not.
  // The whole path dropped, rotated and noted what the streamed one did.
  VelocityStream stream;
  std::vector<std::string> notes;
  ASSERT_TRUE(readers::ReadVelocity(path, {}, &stream, &notes).ok());
  EXPECT_TRUE(AnyContains(notes, "no attitude within")) << ::testing::PrintToString(notes);
  EXPECT_TRUE(AnyContains(notes, "repeated timestamp")) << ::testing::PrintToString(notes);
  EXPECT_TRUE(AnyContains(notes, "non-finite")) << ::testing::PrintToString(notes);
  EXPECT_TRUE(AnyContains(notes, "at the nearest time")) << ::testing::PrintToString(notes);
}

TEST(SelectionStreaming, StampsOutOfOrderTheIMUChannelAndPosesTakeTheWholePath) {
  TempDir dir;
  const std::string back = MergeLog(true);
  const std::string path = WriteBytes(dir.path() + "/back.ulg", back);
  EXPECT_EQ(WholeReason(path, {}), "velocity stamps out of time order");
  ExpectStreamedSelectionEqualsWhole(path, back, LogFormat::kULog, {});
  // The IMU channel on (MixedLog has sensor_combined and an attitude).
  const std::string mixed = MixedLog();
  const std::string imu_path = WriteBytes(dir.path() + "/mixed.ulg", mixed);
  ReadOptions imu;
  imu.imu_topic = "sensor_combined";
  EXPECT_EQ(WholeReason(imu_path, imu), "the IMU channel is on");
  EXPECT_EQ(WholeReason(imu_path, {}), "the IMU channel is on");
  ReadOptions none;
  none.imu_topic = "none";
  EXPECT_EQ(WholeReason(imu_path, none), "");
  ReadOptions poses;
  poses.from_poses = true;
  EXPECT_EQ(WholeReason(imu_path, poses), "--from-poses");
  ReadOptions no_topic;
  no_topic.topic = "no_such_topic";
  EXPECT_EQ(WholeReason(imu_path, no_topic), "the selection fails");
}

// A world-frame velocity (50 Hz, 1 s .. `end_s`) with its attitude (100 Hz
// over the same span) and an IMU (200 Hz) whose span is `imu_from_s` ..
// `imu_to_s`, with `gap_s` of silence after its second sample (a gap
// within 2 s of its start: cut off) and `imu_samples` at most.
std::string ImuSpanLog(double imu_from_s, double imu_to_s, double gap_s = 0.0,
                       int imu_samples = 1 << 20, double end_s = 2.0) {
  ULogWriter w(false, 0);
  w.Format(ULogWriter::kLocalPosition);
  w.Format(ULogWriter::kAttitude);
  w.Format("sensor_combined:uint64_t timestamp;float[3] gyro_rad;"
           "float[3] accelerometer_m_s2;");
  w.Subscribe(0, 1, "vehicle_local_position");
  w.Subscribe(0, 2, "vehicle_attitude");
  w.Subscribe(0, 3, "sensor_combined");
  int written = 0;
  const auto end_us = static_cast<std::uint64_t>(std::llround(end_s * 1e6));
  for (std::uint64_t t_us = 1000000; t_us <= end_us; t_us += 5000) {
    const double t_s = 1e-6 * static_cast<double>(t_us);
    const double imu_t_s = t_s + (written >= 2 ? gap_s : 0.0);
    if (imu_t_s >= imu_from_s - 1e-9 && imu_t_s <= imu_to_s + 1e-9 && written < imu_samples) {
      std::string p;
      Put(&p, static_cast<std::uint64_t>(std::llround(imu_t_s * 1e6)));
      for (float v : {0.f, 0.f, 0.01f, 0.f, 0.f, -9.8f}) Put(&p, v);
      w.Data(3, p);
      ++written;
    }
    if (t_us % 10000 == 0) {
      w.Data(2, ULogWriter::Attitude(t_us, {kSqrtHalf, 0, 0, kSqrtHalf}));
    }
    if (t_us % 20000 == 0) {
      w.Data(1, ULogWriter::LocalPosition(t_us + 700, 1.f, 0.5f, 0.001f * (t_us / 20000)));
    }
  }
  return w.data();
}

TEST(SelectionStreaming, ADefaultIMUChannelThatGoesOffStreamsWithTheWholePathsNotes) {
  TempDir dir;
  struct Case {
    const char* name;
    std::string log;
    const char* note;  // In the whole path's notes.
  };
  const Case cases[] = {
      {"ends early", ImuSpanLog(1.0, 1.5), "velocity samples uncovered"},
      {"starts late", ImuSpanLog(1.3, 2.1), "velocity samples uncovered"},
      {"a gap at its start", ImuSpanLog(0.9, 4.5, 0.2, 1 << 20, 5.0),
       "left out of the IMU channel"},
      {"a gap at its start and its end", ImuSpanLog(0.9, 1.6, 0.2), "no stretch of the IMU"},
      {"one sample", ImuSpanLog(1.0, 2.1, 0.0, 1), "fewer than two IMU samples"},
      {"two samples covering two", ImuSpanLog(1.0, 1.03), "cover fewer than 3"},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.name);
    const std::string path = WriteBytes(dir.path() + "/span.ulg", c.log);
    // The whole path turns the channel off, and says why.
    VelocityStream stream;
    std::vector<std::string> notes;
    ASSERT_TRUE(readers::ReadVelocity(path, {}, &stream, &notes).ok());
    EXPECT_TRUE(stream.extra_columns.empty());
    EXPECT_TRUE(AnyContains(notes, "IMU channel off")) << ::testing::PrintToString(notes);
    EXPECT_TRUE(AnyContains(notes, c.note)) << ::testing::PrintToString(notes);
    // The streamed selection does the same, in chunks, at every size.
    EXPECT_EQ(WholeReason(path, {}), "");
    const std::size_t before = streamed_runs;
    ExpectStreamedSelectionEqualsWhole(path, c.log, LogFormat::kULog, {}, {1, 2, 3, 7, 4096});
    EXPECT_EQ(streamed_runs - before, 10u);  // The IMU columns used and not.
  }
  // An IMU over the whole span: the channel is on, read whole.
  const std::string on = ImuSpanLog(0.9, 2.1);
  const std::string path = WriteBytes(dir.path() + "/on.ulg", on);
  EXPECT_EQ(WholeReason(path, {}), "the IMU channel is on");
  VelocityStream stream;
  std::vector<std::string> notes;
  ASSERT_TRUE(readers::ReadVelocity(path, {}, &stream, &notes).ok());
  EXPECT_FALSE(stream.extra_columns.empty()) << ::testing::PrintToString(notes);
}

// ImuSpanLog's log over 1 .. 6 s with a fault: the IMU's sample `nan_j` non-finite (its
// accelerometer's y), the IMU silent over `imu_gap_s`, the IMU at every `imu_every`-th tick of
// 200 Hz, the attitude silent over `attitude_gap_s`.
struct ImuFaults {
  int nan_j = -1;
  std::array<double, 2> imu_gap_s = {0, 0};
  int imu_every = 1;
  std::array<double, 2> attitude_gap_s = {0, 0};
};

std::string ImuFaultLog(double imu_from_s, double imu_to_s, const ImuFaults& f) {
  ULogWriter w(false, 0);
  w.Format(ULogWriter::kLocalPosition);
  w.Format(ULogWriter::kAttitude);
  w.Format("sensor_combined:uint64_t timestamp;float[3] gyro_rad;"
           "float[3] accelerometer_m_s2;");
  w.Subscribe(0, 1, "vehicle_local_position");
  w.Subscribe(0, 2, "vehicle_attitude");
  w.Subscribe(0, 3, "sensor_combined");
  int written = 0, tick = 0;
  for (std::uint64_t t_us = 1000000; t_us <= 6000000; t_us += 5000, ++tick) {
    const double t_s = 1e-6 * static_cast<double>(t_us);
    const bool in_imu_gap = t_s > f.imu_gap_s[0] && t_s < f.imu_gap_s[1];
    if (t_s >= imu_from_s - 1e-9 && t_s <= imu_to_s + 1e-9 && !in_imu_gap &&
        tick % f.imu_every == 0) {
      std::string p;
      Put(&p, t_us);
      const float nan = std::numeric_limits<float>::quiet_NaN();
      for (float v : {0.f, 0.f, 0.01f, 0.f, written == f.nan_j ? nan : 0.f, -9.8f}) Put(&p, v);
      w.Data(3, p);
      ++written;
    }
    if (t_us % 10000 == 0 && !(t_s > f.attitude_gap_s[0] && t_s < f.attitude_gap_s[1])) {
      w.Data(2, ULogWriter::Attitude(t_us, {kSqrtHalf, 0, 0, kSqrtHalf}));
    }
    if (t_us % 20000 == 0) {
      w.Data(1, ULogWriter::LocalPosition(t_us + 700, 1.f, 0.5f, 0.001f * (t_us / 20000)));
    }
  }
  return w.data();
}

TEST(SelectionStreaming, AChannelOnStreamsWithTheWholePathsNotesWhereItsColumnsAreUnused) {
  TempDir dir;
  struct Case {
    const char* name;
    std::string log;
    const char* note;  // In the whole path's notes.
  };
  ImuFaults nan_first, nan_later, imu_gap, slow, attitude_gap;
  nan_first.nan_j = 0;
  nan_later.nan_j = 40;
  imu_gap.imu_gap_s = {3.4, 3.45};
  slow.imu_every = 5;
  attitude_gap.attitude_gap_s = {3.3, 3.8};
  const Case cases[] = {
      {"on", ImuFaultLog(0.9, 6.1, {}), "IMU channel on"},
      {"on, both ends held", ImuFaultLog(1.01, 5.996, {}), "IMU channel on"},
      {"a non-finite value, the held front", ImuFaultLog(1.01, 6.1, nan_first),
       "IMU sample 0 (t = 1.0007 s), ay: non-finite value"},
      {"a non-finite value", ImuFaultLog(1.01, 6.1, nan_later), "IMU sample 41 "},
      {"an IMU gap", ImuFaultLog(0.9, 6.1, imu_gap), "IMU gap of"},
      {"an IMU slower than the velocity", ImuFaultLog(0.9, 6.1, slow), "is slower than"},
      {"an attitude gap", ImuFaultLog(0.9, 6.1, attitude_gap), "attitude gap of"},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.name);
    const std::string path = WriteBytes(dir.path() + "/on.ulg", c.log);
    VelocityStream stream;
    std::vector<std::string> notes;
    ASSERT_TRUE(readers::ReadVelocity(path, {}, &stream, &notes).ok());
    EXPECT_TRUE(AnyContains(notes, c.note)) << ::testing::PrintToString(notes);
    // Read whole where the columns are used; streamed, with the same notes
    // and samples, where they are not.
    EXPECT_EQ(WholeReason(path, {}), "the IMU channel is on");
    const std::size_t before = streamed_runs;
    ExpectStreamedSelectionEqualsWhole(path, c.log, LogFormat::kULog, {}, {1, 2, 3, 7, 4096});
    EXPECT_EQ(streamed_runs - before, 5u);
  }
}

TEST(SelectionStreaming, SharedLogsStreamWithTheIMUChannelOff) {
  if (!std::filesystem::exists(LOSTPLOT_SHARED_DATA_DIR)) {
    GTEST_SKIP() << "shared data folder " << LOSTPLOT_SHARED_DATA_DIR
                 << " is absent: real-log selection streaming test skipped";
  }
  ReadOptions none;
  none.imu_topic = "none";
  for (const char* file : {"px4_ulog_pyulog/sample_log_small.ulg",
                           "ardupilot_sitl_gps_spoof/00000001.BIN",
                           "evo_testdata/nav2_turtlebot.mcap"}) {
    const std::string path = std::string(LOSTPLOT_SHARED_DATA_DIR) + "/" + file;
    EXPECT_EQ(WholeReason(path, none), "") << file;
  }
}

TEST(SelectionStreaming, AnErrorOfTheSinkIsReturned) {
  TempDir dir;
  const std::string path = WriteBytes(dir.path() + "/merge.ulg", MergeLog(false));
  readers::LogInput input;
  ASSERT_TRUE(readers::OpenLogInput(path, &input).ok());
  std::vector<std::string> notes;
  std::string reason;
  int calls = 0;
  const Status s = readers::StreamVelocity(
      input, {}, 4,
      [&](const VelocityStream&) {
        ++calls;
        return Status::Output("disk full");
      },
      &notes, &reason);
  EXPECT_EQ(reason, "");
  EXPECT_EQ(s.code(), StatusCode::kOutputError);
  EXPECT_EQ(calls, 1);
}

TEST(RosStreaming, SharedBagsAndMcapEqualTheWholeFileParse) {
  if (!std::filesystem::exists(LOSTPLOT_SHARED_DATA_DIR)) {
    GTEST_SKIP() << "shared data folder " << LOSTPLOT_SHARED_DATA_DIR
                 << " is absent: real-log streaming test skipped";
  }
  struct File {
    const char* path;
    LogFormat format;
    ReadOptions options;
  };
  ReadOptions poses;
  poses.from_poses = true;
  poses.topic = "groundtruth";
  ReadOptions imu;
  imu.imu_topic = "/imu/data";
  const File files[] = {
      {"evo_testdata/nav2_turtlebot.mcap", LogFormat::kMcap, {}},
      {"evo_testdata/ROS_example.bag", LogFormat::kRos1Bag, {}},  // Poses only: an error.
      {"evo_testdata/ROS_example.bag", LogFormat::kRos1Bag, poses},
      {"robot_localization_bags/test2.bag", LogFormat::kRos1Bag, {}},
      {"robot_localization_bags/test2.bag", LogFormat::kRos1Bag, imu},
  };
  for (const File& f : files) {
    SCOPED_TRACE(f.path);
    const std::string path = std::string(LOSTPLOT_SHARED_DATA_DIR) + "/" + f.path;
    std::string data;
    ASSERT_TRUE(ReadFile(path, &data).ok()) << path;
    ExpectStreamingEqualsWholeFile(path, data, f.format, f.options, {1, 4096, 0});
  }
}

RosMessage OdomAt(int i) {
  RosMessage m;
  const double t = 100.0 + 0.02 * i;
  m.sec = static_cast<std::uint32_t>(t);
  m.nsec = static_cast<std::uint32_t>(std::llround((t - m.sec) * 1e9));
  m.v = {0.5 + 0.01 * i, -0.25, 0.125};
  return m;
}

TEST(RosStreaming, BagsAndMcapCutAtEveryByteReadAsTheirBytesParseInMemory) {
  struct Case {
    std::string name;
    LogFormat format;
    std::string bytes;
  };
  std::vector<Case> cases;
  for (const char* compression : {"lz4"}) {
    BagWriter w(compression);
    const auto odom = w.Connection("/odom", "nav_msgs/Odometry");
    const auto chatter = w.Connection("/chatter", "std_msgs/String");
    for (int i = 0; i < 8; ++i) {
      const RosMessage m = OdomAt(i);
      w.Message(odom, m.sec, m.nsec, Ros1Serialize(m, RosKind::kOdometry));
      w.Message(chatter, m.sec, m.nsec, std::string("\x02\0\0\0hi", 6));
      if (i % 3 == 2) w.FlushChunk();
    }
    cases.push_back({std::string("bag-") + compression, LogFormat::kRos1Bag, w.Finish()});
  }
  for (const char* compression : {""}) {
    McapWriter w(compression);
    const auto odom = w.Channel("/odom", "nav_msgs/msg/Odometry");
    const auto tf = w.Channel("/tf", "tf2_msgs/msg/TFMessage");
    for (int i = 0; i < 8; ++i) {
      w.Message(odom, 100000000000ull + 20000000ull * i, CdrSerialize(OdomAt(i), RosKind::kOdometry));
      w.Message(tf, 100000000000ull + 20000000ull * i, std::string(8, '\0'));
      if (i % 3 == 2) w.FlushChunk();
    }
    cases.push_back({std::string("mcap-") + compression, LogFormat::kMcap, w.Finish()});
  }
  TempDir dir;
  for (const Case& c : cases) {
    SCOPED_TRACE(c.name);
    std::size_t ok = 0;
    for (std::size_t cut = 0; cut <= c.bytes.size(); ++cut) {
      const std::string bytes = c.bytes.substr(0, cut);
      const std::string path = WriteBytes(
          dir.path() + "/cut-" + c.name + (c.format == LogFormat::kMcap ? ".mcap" : ".bag"), bytes);
      ExpectStreamingEqualsWholeFile(path, bytes, c.format, {}, {cut % 2 == 0 ? 3u : 1000u});
      LogContents contents;
      ok += readers::ReadLog(path, {}, &contents).ok();
      if (HasFailure()) {
        ADD_FAILURE() << "first difference at a cut after " << cut << " bytes";
        break;
      }
    }
    // Whole records read; a bag or MCAP cut inside a record is an error
    // naming its offset (the same one the whole-file parse names).
    EXPECT_GT(ok, 0u);
  }
}

TEST(ULogStreaming, ErrorsFromAFileNameTheOffset) {
  const std::string log = MixedLog();
  TempDir dir;
  // Cut inside the first format message (after the 16-byte header and the
  // 43-byte flag bits message).
  const std::string path = dir.File("cut.ulg", log.substr(0, 16 + 43 + 20));
  LogContents contents;
  ReadOptions options;
  options.block_bytes = 8;
  const Status s = readers::ReadLog(path, options, &contents);
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.code(), StatusCode::kInputError);
  EXPECT_NE(s.message().find(path + ": ULog offset 59: truncated definitions"), std::string::npos)
      << s.message();
  // The truncated last data message is a note naming its offset.
  const std::string tail = dir.File("tail.ulg", log.substr(0, log.size() - 5));
  VelocityStream stream;
  std::vector<std::string> notes;
  ASSERT_TRUE(readers::ReadVelocity(tail, options, &stream, &notes).ok());
  EXPECT_TRUE(AnyContains(notes, "truncated last message")) << ::testing::PrintToString(notes);
}

}  // namespace
}  // namespace lostplot::test
