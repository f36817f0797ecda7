// The real third-party logs in ../shared/data (SOURCES.md): each opens with
// `lostplot inspect`, each with velocity gives a PSD through `lostplot psd`,
// pose-only ones are refused without --from-poses and read with it. Skipped,
// with a message, when that folder is absent.
#include <sys/wait.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <ostream>

#include "reader_test_util.h"

namespace lostplot::test {
namespace {

struct CommandRun {
  int exit_code = -1;
  std::string output;  // Standard output and standard error.
};

CommandRun RunLostplot(const std::string& args) {
  CommandRun r;
  const std::string command = std::string(LOSTPLOT_EXE) + " " + args + " 2>&1";
  std::FILE* pipe = popen(command.c_str(), "r");
  if (pipe == nullptr) return r;
  std::array<char, 4096> buffer;
  std::size_t n;
  while ((n = std::fread(buffer.data(), 1, buffer.size(), pipe)) > 0) r.output.append(buffer.data(), n);
  const int status = pclose(pipe);
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

std::string Shared(const std::string& relative) {
  return std::string(LOSTPLOT_SHARED_DATA_DIR) + "/" + relative;
}

struct RealFile {
  const char* path;
  const char* extra_args;  // "" or "--from-poses --topic X" for pose-only files.
  bool pose_only;
  const char* expect_in_inspect;
};

// Prints the file, not the struct's bytes, in test listings.
void PrintTo(const RealFile& file, std::ostream* out) { *out << file.path; }

const RealFile kFiles[] = {
    {"px4_ulog_pyulog/sample_log_small.ulg", "", false, "vehicle_local_position"},
    {"px4_ulog_pyulog/sample_logging_tagged_and_default_params.ulg", "", false, "estimator_states"},
    {"px4_ulog_pyulog/sample_px4_events.ulg", "", false, "vehicle_local_position"},
    {"px4_ulog_roboto/test.ulg", "", false, "estimator_local_position"},
    {"ardupilot_sitl_gps_spoof/00000001.BIN", "", false, "--topic XKF1 --instance 1"},
    {"ardupilot_sitl_gps_spoof/00000002.BIN", "", false, "XKF1"},
    {"ardupilot_sitl_gps_spoof/00000231.BIN", "", false, "XKF1"},
    {"ardupilot_sitl_gps_spoof/00000235.BIN", "", false, "XKF1"},
    {"ardupilot_sitl_gps_spoof/00000393.BIN", "", false, "XKF1"},
    {"euroc_groundtruth/MH_04_difficult_state_groundtruth.csv", "", false, "euroc-csv"},
    {"euroc_groundtruth/V1_02_medium_state_groundtruth.csv", "", false, "euroc-csv"},
    {"euroc_groundtruth/V1_03_difficult_state_groundtruth.csv", "", false, "euroc-csv"},
    {"euroc_groundtruth/V2_01_easy_state_groundtruth.csv", "", false, "euroc-csv"},
    {"euroc_groundtruth/V2_03_difficult_state_groundtruth.csv", "", false, "euroc-csv"},
    {"openvins_rpng_plane_gt/table_01.csv", "", false, "openvins-csv"},
    {"openvins_rpng_plane_gt/table_02.csv", "", false, "openvins-csv"},
    {"vins_vive_benchmark/vins_result_no_loop.csv", "", false, "vins-mono-csv"},
    {"evo_testdata/nav2_turtlebot.mcap", "", false, "/amcl_pose"},
    {"evo_testdata/ROS_example.bag", "--from-poses --topic groundtruth", true, "S-PTAM"},
    {"evo_testdata/V1_01_groundtruth_tum.txt", "--from-poses", true, "tum"},
    {"evo_testdata/V1_01_openvins_tum.txt", "--from-poses", true, "tum"},
    {"evo_testdata/V1_02_estimate_tum.txt", "--from-poses", true, "tum"},
};

class RealData : public ::testing::TestWithParam<RealFile> {
 protected:
  void SetUp() override {
    if (!std::filesystem::exists(LOSTPLOT_SHARED_DATA_DIR)) {
      GTEST_SKIP() << "shared data folder " << LOSTPLOT_SHARED_DATA_DIR
                   << " is absent: real-log tests skipped";
    }
  }
};

TEST_P(RealData, OpensWithInspectAndGivesAPsd) {
  const RealFile& f = GetParam();
  const std::string path = Shared(f.path);
  ASSERT_TRUE(std::filesystem::exists(path)) << path << " missing from the shared data";
  const CommandRun inspect = RunLostplot("inspect '" + path + "'");
  ASSERT_EQ(inspect.exit_code, 0) << inspect.output;
  EXPECT_NE(inspect.output.find(f.expect_in_inspect), std::string::npos) << inspect.output;
  EXPECT_NE(inspect.output.find("velocity source:"), std::string::npos);
  if (f.pose_only) {
    // Without --from-poses: refused, naming the pose topics and the option.
    const CommandRun refused = RunLostplot("psd '" + path + "'");
    EXPECT_NE(refused.exit_code, 0);
    EXPECT_NE(refused.output.find("--from-poses"), std::string::npos) << refused.output;
  }
  const CommandRun psd = RunLostplot("psd " + std::string(f.extra_args) + " '" + path + "'");
  ASSERT_EQ(psd.exit_code, 0) << psd.output;
  EXPECT_NE(psd.output.find("f_hz,psd_x,psd_y,psd_z,psd_sum"), std::string::npos);
  // At least a handful of frequency rows, and a finite, positive total.
  std::size_t rows = 0;
  for (char c : psd.output) rows += c == '\n';
  EXPECT_GT(rows, 5u) << psd.output.substr(0, 400);
  EXPECT_EQ(psd.output.find("nan"), std::string::npos);
}

INSTANTIATE_TEST_SUITE_P(SharedData, RealData, ::testing::ValuesIn(kFiles),
                         [](const ::testing::TestParamInfo<RealFile>& info) {
                           std::string name = std::filesystem::path(info.param.path).stem().string();
                           for (char& c : name) {
                             if (!std::isalnum(static_cast<unsigned char>(c))) c = '_';
                           }
                           return name + "_" + std::to_string(info.index);
                         });

// Known contents of two of them (SOURCES.md).
TEST(RealDataContents, CountsMatchTheSources) {
  if (!std::filesystem::exists(LOSTPLOT_SHARED_DATA_DIR)) {
    GTEST_SKIP() << "shared data folder absent: skipped";
  }
  VelocityStream s;
  std::vector<std::string> notes;
  ASSERT_TRUE(readers::ReadVelocity(Shared("evo_testdata/nav2_turtlebot.mcap"), {}, &s, &notes).ok());
  EXPECT_EQ(s.size(), 2639u);  // /odom messages.
  // Diff-drive odometry: no lateral or vertical body velocity, forward 0..0.5.
  double max_vx = 0, max_lateral = 0;
  for (std::size_t i = 0; i < s.size(); ++i) {
    max_vx = std::max(max_vx, s.vx_mps[i]);
    max_lateral = std::max({max_lateral, std::fabs(s.vy_mps[i]), std::fabs(s.vz_mps[i])});
  }
  EXPECT_GT(max_vx, 0.2);
  EXPECT_LE(max_vx, 0.6);
  EXPECT_LT(max_lateral, 0.05);
  ASSERT_TRUE(readers::ReadVelocity(Shared("euroc_groundtruth/V1_02_medium_state_groundtruth.csv"),
                                    {}, &s, &notes).ok());
  EXPECT_NEAR(MedianSampleRateHz(s.t_s), 200.0, 0.01);
}

// The rotation convention on real data: EuRoC's velocity column rotated
// into the body frame agrees with the differentiated positions rotated the
// same way (both use q_RS), to a few cm/s.
TEST(RealDataContents, EurocVelocityAgreesWithDifferentiatedPoses) {
  if (!std::filesystem::exists(LOSTPLOT_SHARED_DATA_DIR)) {
    GTEST_SKIP() << "shared data folder absent: skipped";
  }
  const std::string path = Shared("euroc_groundtruth/V1_02_medium_state_groundtruth.csv");
  VelocityStream direct, derived;
  std::vector<std::string> notes;
  ASSERT_TRUE(readers::ReadVelocity(path, {}, &direct, &notes).ok());
  readers::ReadOptions o;
  o.from_poses = true;
  ASSERT_TRUE(readers::ReadVelocity(path, o, &derived, &notes).ok());
  ASSERT_EQ(derived.size() + 2, direct.size());
  std::vector<double> error;
  for (std::size_t i = 0; i < derived.size(); ++i) {
    error.push_back(std::hypot(derived.vx_mps[i] - direct.vx_mps[i + 1],
                               derived.vy_mps[i] - direct.vy_mps[i + 1],
                               derived.vz_mps[i] - direct.vz_mps[i + 1]));
  }
  std::nth_element(error.begin(), error.begin() + error.size() / 2, error.end());
  EXPECT_LT(error[error.size() / 2], 0.05);
}

TEST(InspectCommand, FeaturesAndUnknownFiles) {
  const CommandRun features = RunLostplot("inspect --features");
  ASSERT_EQ(features.exit_code, 0) << features.output;
  EXPECT_NE(features.output.find("zstd: built"), std::string::npos) << features.output;
  TempDir dir;
  const std::string junk = dir.File("junk.dat", "not a log\n");
  const CommandRun unknown = RunLostplot("inspect " + junk);
  EXPECT_EQ(unknown.exit_code, 3) << unknown.output;
  EXPECT_NE(unknown.output.find("unknown log format"), std::string::npos);
  if (std::filesystem::exists(LOSTPLOT_SHARED_DATA_DIR)) {
    const CommandRun json =
        RunLostplot("inspect --json '" + Shared("evo_testdata/nav2_turtlebot.mcap") + "'");
    ASSERT_EQ(json.exit_code, 0) << json.output;
    EXPECT_EQ(json.output.front(), '{');
    EXPECT_NE(json.output.find("\"topic\": \"/odom\", \"type\": \"nav_msgs/msg/Odometry\""),
              std::string::npos) << json.output;
    EXPECT_NE(json.output.find("\"default\": {\"flags\": \"--topic /odom\""), std::string::npos);
  }
  const std::string csv = dir.File("s.csv", "t,vx,vy,vz\n0,1,0,0\n0.01,1,0,0\n");
  const CommandRun stream = RunLostplot("inspect " + csv);
  ASSERT_EQ(stream.exit_code, 0) << stream.output;
  EXPECT_NE(stream.output.find("format: stream-csv"), std::string::npos);
}

}  // namespace
}  // namespace lostplot::test

namespace lostplot::test {
namespace {

// ArduPilot's EKF3 velocity (XKF1, rotated with its own Roll/Pitch/Yaw)
// against the simulator's truth (SIM2 VN/VE/VD rotated with SIM's attitude,
// the nearest in time) in the body frame, on a healthy flight: SOURCES.md
// gives a median NED error of 0.03 m/s, and a rotation also preserves it.
TEST(RealDataContents, ArduPilotBodyVelocityMatchesSimulatorTruth) {
  if (!std::filesystem::exists(LOSTPLOT_SHARED_DATA_DIR)) {
    GTEST_SKIP() << "shared data folder absent: skipped";
  }
  const std::string path = Shared("ardupilot_sitl_gps_spoof/00000001.BIN");
  VelocityStream ekf, truth;
  std::vector<std::string> notes;
  ASSERT_TRUE(readers::ReadVelocity(path, {}, &ekf, &notes).ok());
  readers::ReadOptions o;
  o.topic = "SIM2";
  ASSERT_TRUE(readers::ReadVelocity(path, o, &truth, &notes).ok());
  ASSERT_TRUE(AnyContains(notes, "with SIM at the nearest time")) << ::testing::PrintToString(notes);
  std::vector<double> error;
  std::size_t j = 0;
  for (std::size_t i = 0; i < ekf.size(); ++i) {
    while (j + 1 < truth.size() && truth.t_s[j + 1] <= ekf.t_s[i]) ++j;
    if (std::fabs(truth.t_s[j] - ekf.t_s[i]) > 0.005) continue;
    error.push_back(std::hypot(ekf.vx_mps[i] - truth.vx_mps[j], ekf.vy_mps[i] - truth.vy_mps[j],
                               ekf.vz_mps[i] - truth.vz_mps[j]));
  }
  ASSERT_GT(error.size(), 500u);
  std::nth_element(error.begin(), error.begin() + error.size() / 2, error.end());
  EXPECT_LT(error[error.size() / 2], 0.1);
}

// The user story of SOURCES.md: calibrate on the two healthy ArduPilot
// flights straight from the .BIN files, then detect on a spoofed one.
TEST(RealDataContents, CalibrateAndDetectReadDataFlashDirectly) {
  if (!std::filesystem::exists(LOSTPLOT_SHARED_DATA_DIR)) {
    GTEST_SKIP() << "shared data folder absent: skipped";
  }
  TempDir dir;
  const std::string config = dir.path() + "/ap.yaml";
  const CommandRun calibrate = RunLostplot(
      "calibrate -q '" + Shared("ardupilot_sitl_gps_spoof/00000001.BIN") + "' '" +
      Shared("ardupilot_sitl_gps_spoof/00000002.BIN") + "' -o " + config);
  ASSERT_EQ(calibrate.exit_code, 0) << calibrate.output;
  const CommandRun detect = RunLostplot(
      "detect -q --config " + config + " '" + Shared("ardupilot_sitl_gps_spoof/00000235.BIN") +
      "' -o " + dir.path() + "/d.csv");
  ASSERT_EQ(detect.exit_code, 0) << detect.output;
  std::string windows;
  ASSERT_TRUE(ReadFile(dir.path() + "/d.csv", &windows).ok());
  std::size_t flagged = 0, rows = 0;
  std::size_t pos = windows.find('\n');
  while (pos != std::string::npos && pos + 1 < windows.size()) {
    const std::size_t end = windows.find('\n', pos + 1);
    const std::string row = windows.substr(pos + 1, end - pos - 1);
    ++rows;
    // Column 7 is `flagged` (t_end,speed_mps,bin,cutoff_hz,score,threshold,flagged,...).
    std::size_t field = 0, start = 0;
    while (field < 6 && start != std::string::npos) {
      start = row.find(',', start);
      if (start != std::string::npos) ++start;
      ++field;
    }
    if (start != std::string::npos && row.compare(start, 2, "1,") == 0) ++flagged;
    pos = end;
  }
  EXPECT_GT(rows, 500u);
  EXPECT_GT(flagged, rows / 10) << "a GPS-spoofed flight should flag many windows";
}

}  // namespace
}  // namespace lostplot::test
