// Streaming input (issue 17): `psd`, `psd --sliding`, `detect`,
// `calibrate --stats-out` and `inspect` read a stream CSV in chunks and
// write, byte for byte, what reading it whole writes (LOSTPLOT_CHUNK_ROWS=0),
// wherever the chunks cut the file, on simulated flights and on every shared
// real log (turned into stream CSVs); so do `psd`, `detect` and
// `calibrate --stats-out` on the binary logs whose selection streams.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <string>
#include <vector>

#include "lostplot/base/number_format.h"
#include "lostplot/detector/stream.h"
#include "lostplot/readers/log_reader.h"
#include "test_util.h"

namespace lostplot {
namespace {

using testing::RunLostplot;

// Runs lostplot with LOSTPLOT_CHUNK_ROWS set to `chunk_rows` (0: whole).
testing::CommandResult RunChunked(const std::string& arguments,
                                  int chunk_rows) {
  ::setenv("LOSTPLOT_CHUNK_ROWS", std::to_string(chunk_rows).c_str(), 1);
  testing::CommandResult result = RunLostplot(arguments);
  ::unsetenv("LOSTPLOT_CHUNK_ROWS");
  return result;
}

// A flight at `rate_hz` with a dropout and an extra column.
VelocityStream Flight(double rate_hz, int n, unsigned seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> noise(0.0, 0.05);
  VelocityStream s;
  s.extra_names = {"nis"};
  s.extra_columns.resize(1);
  double t = 10.0;
  for (int i = 0; i < n; ++i) {
    t += i == n / 2 ? 0.5 : 1.0 / rate_hz;
    s.Append(t, std::sin(0.7 * t) + noise(rng), 0.5 * std::cos(0.3 * t),
             0.1 + (i > n / 3 && i < n / 3 + 300 ? 4.0 : 1.0) * noise(rng));
    s.extra_columns[0].push_back(noise(rng));
  }
  return s;
}

// Runs `arguments` (with "OUT" replaced by an output path) with the given
// chunk size; returns the output file's text ("" and a failure if it failed).
std::string RunWithChunks(const testing::TempDir& dir,
                          const std::string& arguments, int chunk_rows) {
  const std::string out = dir.File("out_" + std::to_string(chunk_rows) + ".csv");
  std::string args = arguments;
  args.replace(args.find("OUT"), 3, "'" + out + "'");
  const auto result = RunChunked(args, chunk_rows);
  EXPECT_EQ(result.exit_code, 0) << args << "\n" << result.err;
  return testing::ReadText(out);
}

// Every command's output equals the whole-file read for each chunk size.
void ExpectStreamingEqualsWhole(const testing::TempDir& dir,
                                const std::string& input,
                                const std::string& config,
                                const std::vector<int>& chunk_rows) {
  std::vector<std::string> commands = {
      "psd -q '" + input + "' -o OUT",
      "psd --sliding -q --band 5:20 --tail-hz 2,10 '" + input + "' -o OUT",
      "calibrate -q '" + input + "' --stats-out OUT",
      "inspect '" + input + "' -o OUT"};
  if (!config.empty()) {
    commands.push_back("detect -q '" + input + "' --config '" + config +
                       "' -o OUT");
  }
  for (const std::string& command : commands) {
    const std::string whole = RunWithChunks(dir, command, 0);
    ASSERT_FALSE(whole.empty()) << command;
    for (int rows : chunk_rows) {
      EXPECT_EQ(RunWithChunks(dir, command, rows), whole)
          << command << " in chunks of " << rows << " rows";
    }
  }
}

TEST(StreamingCliTest, ChunkedEqualsWholeAtEveryChunkSize) {
  testing::TempDir dir;
  const std::string input = dir.File("flight.csv");
  ASSERT_TRUE(WriteStreamCsv(input, Flight(200.0, 9000, 1)).ok());
  const std::string config = dir.File("config.yaml");
  const auto calibrated =
      RunLostplot("calibrate -q '" + input + "' -o '" + config + "'");
  ASSERT_EQ(calibrated.exit_code, 0) << calibrated.err;
  ExpectStreamingEqualsWhole(dir, input, config, {1, 2, 7, 19, 20, 1000, 65536});
}

// A flight with the IMU channel's columns (a level attitude, the specific
// force and rate that agree with the velocity, plus noise), a dropout and
// a velocity fault in its middle third.
VelocityStream ImuFlight(int n, unsigned seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> noise(0.0, 0.02);
  VelocityStream s;
  s.extra_names = {"qw", "qx", "qy", "qz", "ax", "ay", "az", "wx", "wy", "wz"};
  s.extra_columns.resize(10);
  double t = 5.0;
  for (int i = 0; i < n; ++i) {
    t += i == n / 2 ? 0.5 : 0.005;
    const double fault = i > n / 3 && i < n / 3 + 400 ? 0.3 * std::sin(40.0 * t) : 0.0;
    s.Append(t, 1.5 * std::sin(0.2 * t) + noise(rng) + fault, std::cos(0.13 * t) + noise(rng),
             0.2 * std::sin(0.5 * t) + noise(rng));
    const double row[10] = {1.0, 0.0, 0.0, 0.0, 0.3 * std::cos(0.2 * t) + noise(rng),
                            -0.13 * std::sin(0.13 * t) + noise(rng),
                            9.80665 + 0.1 * std::cos(0.5 * t) + noise(rng), 1e-3 * noise(rng),
                            1e-3 * noise(rng), 1e-3 * noise(rng)};
    for (int k = 0; k < 10; ++k) s.extra_columns[k].push_back(row[k]);
  }
  return s;
}

// With the IMU channel's columns and a config with its imu block, `detect`
// runs the black box on the chunks: the same rows, JSON and standard error
// as the whole read at every chunk size; an IMU value that the residual
// refuses in a later chunk names the row the whole read names, after the
// whole file (an error of the CSV further on comes first, as whole); an
// IMU latency reads the file whole (and writes what it wrote before).
TEST(StreamingCliTest, TheIMUChannelRunsOnTheChunksAsOnTheWholeRead) {
  testing::TempDir dir;
  const std::string calibration = dir.File("cal.csv");
  ASSERT_TRUE(WriteStreamCsv(calibration, ImuFlight(24000, 3)).ok());
  const std::string config = dir.File("config.yaml");
  const auto calibrated = RunLostplot("calibrate -q '" + calibration + "' -o '" + config + "'");
  ASSERT_EQ(calibrated.exit_code, 0) << calibrated.err;
  ASSERT_NE(testing::ReadText(config).find("\nimu:"), std::string::npos);
  VelocityStream flight = ImuFlight(12000, 4);
  const std::string input = dir.File("flight.csv");
  ASSERT_TRUE(WriteStreamCsv(input, flight).ok());
  const std::string out = dir.File("out.csv"), json = dir.File("out.json");
  for (const std::string latency : {"", " --imu-latency 0.02"}) {
    const std::string args = "detect -v '" + input + "' --config '" + config + "' -o '" + out +
                             "' --json '" + json + "'" + latency;
    const auto whole = RunChunked(args, 0);
    ASSERT_EQ(whole.exit_code, 0) << whole.err;
    EXPECT_NE(whole.err.find("IMU channel on"), std::string::npos) << whole.err;
    const std::string rows = testing::ReadText(out), summary = testing::ReadText(json);
    EXPECT_NE(rows.find(",imu_score,"), std::string::npos);
    for (int chunk : {1, 7, 4096, 65536}) {
      std::remove(out.c_str());
      const auto chunked = RunChunked(args, chunk);
      EXPECT_EQ(chunked.exit_code, 0) << chunked.err;
      EXPECT_EQ(testing::ReadText(out), rows) << chunk << latency;
      EXPECT_EQ(testing::ReadText(json), summary) << chunk << latency;
      EXPECT_EQ(chunked.err, whole.err) << chunk << latency;
    }
  }
  // A NaN attitude in row 9000: the same error whole and in chunks, and
  // nothing written.
  flight.extra_columns[0][9000] = std::nan("");
  ASSERT_TRUE(WriteStreamCsv(input, flight).ok());
  std::string bad_csv = testing::ReadText(input);
  const std::string args = "detect '" + input + "' --config '" + config + "' -o '" + out + "'";
  std::remove(out.c_str());
  const auto whole = RunChunked(args, 0);
  EXPECT_EQ(whole.exit_code, 3) << whole.err;
  EXPECT_NE(whole.err.find("row 9000 (t = "), std::string::npos) << whole.err;
  for (int chunk : {1, 4096, 9000, 9001}) {
    const auto chunked = RunChunked(args, chunk);
    EXPECT_EQ(chunked.exit_code, 3) << chunk;
    EXPECT_EQ(chunked.err, whole.err) << chunk;
    EXPECT_FALSE(testing::FileExists(out)) << chunk;
  }
  // A malformed line after it: the CSV's error, whole and in chunks.
  bad_csv.replace(bad_csv.rfind("\n", bad_csv.size() - 2) + 1, 1, "x");
  testing::WriteText(input, bad_csv);
  const auto whole_line = RunChunked(args, 0);
  EXPECT_EQ(whole_line.exit_code, 3);
  EXPECT_EQ(whole_line.err.find("row 9000"), std::string::npos) << whole_line.err;
  for (int chunk : {1, 4096}) EXPECT_EQ(RunChunked(args, chunk).err, whole_line.err) << chunk;
}

// The first chunk's median rate (100 Hz) is not the log's (200 Hz): a second
// pass at the right rate gives what the whole read gives.
TEST(StreamingCliTest, AFirstChunkAtAnotherRateIsReadAgain) {
  testing::TempDir dir;
  VelocityStream s;
  double t = 0.0;
  for (int i = 0; i < 4000; ++i) {
    t += i < 300 ? 0.01 : 0.005;
    s.Append(t, std::sin(3.0 * t), std::cos(t), 0.01 * (i % 7));
  }
  const std::string input = dir.File("rates.csv");
  ASSERT_TRUE(WriteStreamCsv(input, s).ok());
  ExpectStreamingEqualsWhole(dir, input, "", {100, 299});
  const auto result =
      RunChunked("psd -v '" + input + "' -o '" + dir.File("v.csv") + "'", 100);
  EXPECT_NE(result.err.find("reading it again"), std::string::npos)
      << result.err;
  EXPECT_NE(result.err.find("200 Hz"), std::string::npos) << result.err;
}

// An error in a later chunk names the file, line, column and value, and
// nothing is written.
TEST(StreamingCliTest, AnErrorInALaterChunkNamesTheLine) {
  testing::TempDir dir;
  std::string text = "t,vx,vy,vz\n";
  for (int i = 0; i < 3000; ++i) {
    text += FormatNumber(0.005 * i) + (i == 2500 ? ",0.1,1e,0.3\n" : ",0.1,0.2,0.3\n");
  }
  const std::string input = dir.File("bad.csv");
  testing::WriteText(input, text);
  for (const std::string command : {"psd --sliding", "inspect"}) {
    for (int rows : {0, 1, 500, 2501}) {
      const std::string out = dir.File("o.csv");
      const auto result =
          RunChunked(command + " '" + input + "' -o '" + out + "'", rows);
      EXPECT_EQ(result.exit_code, 3) << command << " " << rows;
      EXPECT_NE(result.err.find(input + ":2502: column 'vy' (field 3): "
                                        "non-numeric value '1e'"),
                std::string::npos)
          << result.err;
      EXPECT_FALSE(testing::FileExists(out));
    }
  }
}

// `psd --sliding` and `detect` write their rows as they go (issue 17), to a
// temporary file beside the output: an error found after megabytes of rows
// were written, or a rate that does not match at the end, leaves the old
// output as it was and no temporary file.
TEST(StreamingCliTest, AnErrorAfterRowsWereWrittenLeavesTheOldOutput) {
  testing::TempDir dir;
  const int rows = 400000, bad_row = 390000;  // over 1 MiB of rows before it
  std::string text = "t,vx,vy,vz\n";
  std::string good = text;
  for (int i = 0; i < rows; ++i) {
    std::string row = FormatNumber(0.005 * i) + "," +
                      FormatNumber(0.01 * std::sin(0.37 * i)) + ",0.2," +
                      FormatNumber(0.003 * (i % 13)) + "\n";
    good += row;
    text += i == bad_row ? FormatNumber(0.005 * i) + ",0.1,0.2,zz\n" : row;
  }
  const std::string input = dir.File("long.csv");
  testing::WriteText(input, text);
  const std::string config = dir.File("config.yaml");
  const std::string short_input = dir.File("short.csv");
  testing::WriteText(short_input, good.substr(0, good.find('\n', 600000) + 1));
  auto result = RunLostplot("calibrate -q '" + short_input + "' -o '" + config + "'");
  ASSERT_EQ(result.exit_code, 0) << result.err;
  const std::string out = dir.File("out.csv");
  const std::string where = input + ":" + std::to_string(bad_row + 2) +
                            ": column 'vz' (field 4): non-numeric value 'zz'";
  for (const std::string& command :
       {"psd --sliding -q '" + input + "' -o '" + out + "'",
        "detect -q '" + input + "' --config '" + config + "' -o '" + out + "'"}) {
    testing::WriteText(out, "old\n");
    result = RunLostplot(command);
    EXPECT_EQ(result.exit_code, 3) << command << "\n" << result.err;
    EXPECT_NE(result.err.find(where), std::string::npos) << result.err;
    EXPECT_EQ(testing::ReadText(out), "old\n") << command;
    EXPECT_EQ(testing::RunCommand("ls -a '" + dir.path() + "' | grep -c '\\.tmp\\.' || true").out,
              "0\n") << command;
  }
  // The good file at half the config's rate: refused at its end (exit 4),
  // after every row was written to the temporary file.
  std::string slow = "t,vx,vy,vz\n";
  for (int i = 0; i < rows; ++i) {
    slow += FormatNumber(0.01 * i) + "," + FormatNumber(0.01 * std::sin(0.37 * i)) +
            ",0.2,0\n";
  }
  const std::string slow_input = dir.File("slow.csv");
  testing::WriteText(slow_input, slow);
  testing::WriteText(out, "old\n");
  result = RunLostplot("detect -q '" + slow_input + "' --config '" + config +
                       "' -o '" + out + "'");
  EXPECT_EQ(result.exit_code, 4) << result.err;
  EXPECT_EQ(testing::ReadText(out), "old\n");
  // And the good file replaces it whole.
  testing::WriteText(input, good);
  result = RunLostplot("psd --sliding -q '" + input + "' -o '" + out + "'");
  ASSERT_EQ(result.exit_code, 0) << result.err;
  const std::string streamed = testing::ReadText(out);
  EXPECT_GT(streamed.size(), 2u << 20);
  EXPECT_EQ(streamed, RunWithChunks(dir, "psd --sliding -q '" + input + "' -o OUT", 0));
}

// The shared real logs, each turned into a stream CSV of its default
// velocity.
TEST(StreamingCliTest, EverySharedRealLogStreamsLikeItsWholeRead) {
  const std::vector<std::string> logs = {
      "px4_ulog_pyulog/sample_log_small.ulg",
      "px4_ulog_pyulog/sample_logging_tagged_and_default_params.ulg",
      "px4_ulog_pyulog/sample_px4_events.ulg",
      "ardupilot_sitl_gps_spoof/00000001.BIN",
      "ardupilot_sitl_gps_spoof/00000235.BIN",
      "ardupilot_dronekit_la/log171.bin",
      "euroc_groundtruth/V1_02_medium_state_groundtruth.csv",
      "openvins_rpng_plane_gt/table_01.csv",
      "evo_testdata/ROS_example.bag",
      "evo_testdata/nav2_turtlebot.mcap",
  };
  testing::TempDir dir;
  int used = 0;
  for (const std::string& name : logs) {
    const std::string path = testing::SharedDataPath(name);
    if (!testing::FileExists(path)) {
      std::printf("skipping %s: ../shared/data is absent\n", name.c_str());
      continue;
    }
    VelocityStream stream;
    std::vector<std::string> notes;
    readers::ReadOptions options;
    options.accept_world_frame = true;
    const Status read = readers::ReadVelocity(path, options, &stream, &notes);
    if (!read.ok()) {
      std::printf("skipping %s: %s\n", name.c_str(), read.message().c_str());
      continue;
    }
    const std::string input = dir.File("real.csv");
    ASSERT_TRUE(WriteStreamCsv(input, stream).ok());
    SCOPED_TRACE(name);
    ExpectStreamingEqualsWhole(dir, input, "", {997, 65536});
    ++used;
  }
  if (used == 0) GTEST_SKIP() << "no shared real log found";
}

// A binary log whose selection streams (issue 17, the IMU channel off):
// `detect`, `calibrate --stats-out`, `psd` and `psd --sliding` write the
// same files and say the same on standard error, byte for byte, in chunks
// as whole; with the IMU channel on (the default where the log has one)
// they read it whole, unless (detect, --stats-out) the channel goes off
// before it needs each stamp's attitude (the IMU does not cover every
// velocity sample), which is decided in pass 2.
TEST(StreamingCliTest, BinaryLogsStreamAsTheyReadWhole) {
  const std::vector<std::string> logs = {
      "px4_ulog_pyulog/sample_log_small.ulg",
      "ardupilot_sitl_gps_spoof/00000001.BIN",
      "evo_testdata/nav2_turtlebot.mcap",
      "robot_localization_bags/test2.bag",
  };
  testing::TempDir dir;
  int used = 0;
  for (const std::string& name : logs) {
    const std::string path = testing::SharedDataPath(name);
    if (!testing::FileExists(path)) {
      std::printf("skipping %s: ../shared/data is absent\n", name.c_str());
      continue;
    }
    SCOPED_TRACE(name);
    const std::string config = dir.File("config.yaml");
    const auto calibrated = RunLostplot("calibrate -q '" + path +
                                        "' --imu-topic none -o '" + config + "'");
    ASSERT_EQ(calibrated.exit_code, 0) << calibrated.err;
    for (const std::string imu : {" --imu-topic none", ""}) {
      const std::vector<std::string> commands = {
          "detect '" + path + "'" + imu + " --config '" + config + "' -o OUT",
          "calibrate '" + path + "'" + imu + " --stats-out OUT",
          "psd '" + path + "'" + imu + " -o OUT",
          "psd --sliding '" + path + "'" + imu + " --band 5:20 -o OUT"};
      for (const std::string& command : commands) {
        // With -v: the details too (all that is said without it, in its
        // order). The same output path for both (the summary names it).
        const std::string out = dir.File("run.out");
        std::string args = command + " -v";
        args.replace(args.find("OUT"), 3, "'" + out + "'");
        const auto whole = RunChunked(args, 0);
        ASSERT_EQ(whole.exit_code, 0) << args << "\n" << whole.err;
        const std::string whole_out = testing::ReadText(out);
        for (int rows : {7, 65536}) {
          std::remove(out.c_str());
          const auto chunked = RunChunked(args, rows);
          EXPECT_EQ(chunked.exit_code, 0) << args << "\n" << chunked.err;
          EXPECT_EQ(testing::ReadText(out), whole_out) << args << " in chunks of " << rows;
          // -v says why a log is read whole, and (psd) that the first
          // chunk's rate was not the log's; otherwise standard error is the
          // same.
          std::string err = chunked.err;
          const std::size_t found = err.find(": read whole, not in chunks (");
          for (const char* detail : {": read whole, not in chunks (", "); reading it again"}) {
            for (std::size_t note = err.find(detail); note != std::string::npos;
                 note = err.find(detail)) {
              const std::size_t begin = err.rfind('\n', note) + 1;
              err.erase(begin, err.find('\n', note) + 1 - begin);
            }
          }
          // At the defaults a log streams only where its IMU channel goes
          // off, which -v says.
          if (found != std::string::npos) {
            EXPECT_TRUE(imu.empty()) << err;
          } else if (imu.empty() && name.find(".ulg") != std::string::npos) {
            EXPECT_NE(err.find("IMU channel off"), std::string::npos)
                << "a ULog with its IMU channel on streamed: " << err;
          }
          EXPECT_EQ(err, whole.err) << args << " in chunks of " << rows;
        }
      }
    }
    ++used;
  }
  if (used == 0) GTEST_SKIP() << "no shared real log found";
}

// A log whose default IMU channel stays on: `detect` with a config without
// an imu block (the velocity detector, the IMU columns unused) streams it
// (its last pass checks every IMU and attitude interval for the whole
// path's notes) and writes what the whole read writes; with an imu block
// it is still read whole (-v says so), the same outputs.
TEST(StreamingCliTest, BinaryLogsWithTheImuChannelOnStreamForDetect) {
  const std::vector<std::string> logs = {
      "px4_ulog_pyulog/sample_logging_tagged_and_default_params.ulg",
      "px4_ulog_pyulog/sample_px4_events.ulg",
      "px4_ulog_roboto/test.ulg",
      "ardupilot_sitl_gps_spoof/00000001.BIN",
      "ardupilot_sitl_gps_spoof/00000002.BIN",
      "ardupilot_sitl_gps_spoof/00000231.BIN",
      "ardupilot_sitl_gps_spoof/00000235.BIN",
      "ardupilot_sitl_gps_spoof/00000393.BIN",
      "robot_localization_bags/test2.bag",
  };
  testing::TempDir dir;
  int used = 0, streamed = 0, with_imu_block = 0;
  for (const std::string& name : logs) {
    const std::string path = testing::SharedDataPath(name);
    if (!testing::FileExists(path)) {
      std::printf("skipping %s: ../shared/data is absent\n", name.c_str());
      continue;
    }
    SCOPED_TRACE(name);
    const std::string config = dir.File("config.yaml");
    const auto calibrated =
        RunLostplot("calibrate -q '" + path + "' --imu-topic none -o '" + config + "'");
    ASSERT_EQ(calibrated.exit_code, 0) << calibrated.err;
    const std::string out = dir.File("run.out");
    const std::string args = "detect '" + path + "' --config '" + config + "' -o '" + out +
                             "' -v";
    const auto whole = RunChunked(args, 0);
    ASSERT_EQ(whole.exit_code, 0) << whole.err;
    const std::string whole_out = testing::ReadText(out);
    for (int rows : {7, 65536}) {
      std::remove(out.c_str());
      const auto chunked = RunChunked(args, rows);
      EXPECT_EQ(chunked.exit_code, 0) << chunked.err;
      EXPECT_EQ(testing::ReadText(out), whole_out) << "in chunks of " << rows;
      std::string err = chunked.err;
      const std::size_t note = err.find(": read whole, not in chunks (");
      if (note != std::string::npos) {
        const std::size_t begin = err.rfind('\n', note) + 1;
        std::printf("%s read whole: %s\n", name.c_str(),
                    err.substr(begin, err.find('\n', note) - begin).c_str());
        err.erase(begin, err.find('\n', note) + 1 - begin);
      } else if (rows == 7) {
        ++streamed;
      }
      EXPECT_EQ(err, whole.err) << "in chunks of " << rows;
    }
    ++used;
    // A config with an imu block (calibrated at the defaults, where the
    // log has enough IMU windows): the black box needs the columns, so the
    // log is read whole, the same outputs.
    const std::string imu_config = dir.File("imu_config.yaml");
    const auto imu_calibrated =
        RunLostplot("calibrate -q '" + path + "' -o '" + imu_config + "'");
    if (imu_calibrated.exit_code != 0) {
      std::printf("%s: no imu block calibrated (exit %d), its read-whole case not run\n",
                  name.c_str(), imu_calibrated.exit_code);
      continue;
    }
    ++with_imu_block;
    ASSERT_NE(testing::ReadText(imu_config).find("\nimu:"), std::string::npos);
    const std::string imu_args = "detect '" + path + "' --config '" + imu_config + "' -o '" +
                                 out + "' -v";
    const auto imu_whole = RunChunked(imu_args, 0);
    ASSERT_EQ(imu_whole.exit_code, 0) << imu_whole.err;
    const std::string imu_whole_out = testing::ReadText(out);
    std::remove(out.c_str());
    const auto imu_chunked = RunChunked(imu_args, 7);
    EXPECT_EQ(imu_chunked.exit_code, 0) << imu_chunked.err;
    EXPECT_EQ(testing::ReadText(out), imu_whole_out);
    EXPECT_NE(imu_chunked.err.find("read whole, not in chunks (the IMU channel is on)"),
              std::string::npos)
        << imu_chunked.err;
  }
  if (used == 0) GTEST_SKIP() << "no shared real log found";
  // Every one of them streams without an imu block; some calibrate one.
  EXPECT_EQ(streamed, used);
  EXPECT_GT(with_imu_block, 0);
}

}  // namespace
}  // namespace lostplot
