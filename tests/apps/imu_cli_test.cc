// The IMU consistency channel end to end: simulate --imu-columns, then
// evaluate --baselines with the imu, spectral_imu and nis_imu rows; streams
// without the columns keep working and say the channel is off; broken IMU
// columns are input errors naming the file and the column.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "alloc_counter.h"
#include "lostplot/base/number_format.h"
#include "lostplot/calib/imu_channel.h"
#include "lostplot/detector/black_box_detector.h"
#include "lostplot/detector/detector_config.h"
#include "lostplot/detector/imu_consistency.h"
#include "lostplot/detector/stream.h"
#include "lostplot/service/imu_sync.h"
#include "lostplot/service/input_line.h"
#include "lostplot/service/json_lines.h"
#include "lostplot/service/service.h"
#include "test_util.h"

namespace lostplot {
namespace {

using testing::RunLostplot;

// Runs lostplot with `arguments` that redirect its standard input (which
// RunLostplot points at /dev/null).
testing::CommandResult RunStdin(const std::string& arguments) {
  return testing::RunCommand(std::string("'") + LOSTPLOT_EXE + "' " + arguments);
}

// Writes `text` to `path` (a test failure when it cannot).
void WriteText(const std::string& path, const std::string& text) {
  std::FILE* f = std::fopen(path.c_str(), "w");
  ASSERT_NE(f, nullptr) << path;
  std::fwrite(text.data(), 1, text.size(), f);
  std::fclose(f);
}

// Writes the simulated stream `from` without its attitude and IMU columns
// (the first five extras, var_vx..nis_dof, stay) to `to`.
void WriteWithoutImu(const std::string& from, const std::string& to) {
  VelocityStream stream;
  ASSERT_TRUE(ReadStreamCsv(from, &stream).ok()) << from;
  stream.extra_names.resize(5);
  stream.extra_columns.resize(5);
  ASSERT_TRUE(WriteStreamCsv(to, stream).ok()) << to;
}

std::string Q(const std::string& path) { return "'" + path + "'"; }

class ImuCliTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new testing::TempDir();
    const std::string configs = std::string(LOSTPLOT_SOURCE_DIR) + "/configs/";
    struct Run {
      const char* scenario;
      const char* fault;
      int seed;
      const char* name;
    };
    for (const Run& run : {Run{"figure8", nullptr, 1, "h1"},
                           Run{"circle", nullptr, 2, "h2"},
                           Run{"figure8", "noise_inflation", 3, "f1"}}) {
      std::string args = "simulate -q --scenario " +
                         Q(configs + "sim/" + run.scenario + ".yaml") +
                         " --seed " + std::to_string(run.seed) +
                         " --duration 30 --rate 100 --imu-columns -o " +
                         Q(dir_->File(std::string(run.name) + ".csv"));
      if (run.fault) args += " --fault " + Q(configs + "faults/" + run.fault + ".yaml");
      const auto result = RunLostplot(args);
      ASSERT_EQ(result.exit_code, 0) << result.err;
    }
    const auto cal = RunLostplot("calibrate -q " + Q(dir_->File("h1.csv")) + " " +
                                 Q(dir_->File("h2.csv")) + " -o " +
                                 Q(dir_->File("config.yaml")));
    ASSERT_EQ(cal.exit_code, 0) << cal.err;
  }
  static void TearDownTestSuite() { delete dir_; }
  // A service of one estimator, f1, with the config that has the imu block.
  static service::ServiceConfig F1ServiceConfig() {
    service::ServiceConfig config;
    service::EstimatorSpec spec;
    spec.name = "f1";
    spec.config_path = dir_->File("config.yaml");
    spec.stale_timeout_s = 1000.0;
    config.estimators.push_back(spec);
    return config;
  }
  static testing::TempDir* dir_;
};
testing::TempDir* ImuCliTest::dir_ = nullptr;

// GIVEN simulated streams with the IMU columns
// THEN they hold the attitude and the IMU on every row, and the residual
// of a healthy flight is small.
TEST_F(ImuCliTest, SimulatorWritesTheColumns) {
  VelocityStream stream;
  ASSERT_TRUE(ReadStreamCsv(dir_->File("h1.csv"), &stream).ok());
  ASSERT_TRUE(HasImuColumns(stream, nullptr));
  EXPECT_EQ(stream.size(), 3000u);
  std::vector<double> r[3];
  ASSERT_TRUE(ComputeImuResidual(stream, ImuResidualOptions(), 2.5, r).ok());
  // Between the EKF's updates the velocity follows the IMU: the median
  // |r| is small next to g.
  std::vector<double> magnitude;
  for (std::size_t i = 1; i < stream.size(); ++i) {
    magnitude.push_back(std::hypot(r[0][i], r[1][i], r[2][i]));
  }
  std::nth_element(magnitude.begin(), magnitude.begin() + magnitude.size() / 2,
                   magnitude.end());
  EXPECT_LT(magnitude[magnitude.size() / 2], 0.3);
}

// GIVEN healthy and faulty flights with the IMU columns
// WHEN evaluate --baselines runs
// THEN the rows imu, spectral_imu and nis_imu are there; the joint detector
// flags about 1.5 % of the healthy calibration windows; and the noise
// inflation is caught.
TEST_F(ImuCliTest, EvaluateBaselinesHasTheImuRows) {
  const std::string json = dir_->File("metrics.json");
  const auto result = RunLostplot(
      "evaluate " + Q(dir_->File("f1.csv")) + " --config " +
      Q(dir_->File("config.yaml")) + " --baselines --json " + Q(json));
  ASSERT_EQ(result.exit_code, 0) << result.err;
  for (const char* name : {"imu", "spectral_imu", "nis_imu"}) {
    EXPECT_NE(result.out.find(std::string("\n") + name + " "), std::string::npos)
        << name << "\n" << result.out;
    EXPECT_NE(testing::ReadText(json).find(std::string("\"name\":\"") + name + "\""),
              std::string::npos)
        << name;
  }
  // On the healthy calibration flights themselves: the joint rule flags
  // 1.5 % of the windows it was calibrated on (one window of rounding).
  const std::string healthy_json = dir_->File("healthy.json");
  const auto healthy = RunLostplot(
      "evaluate " + Q(dir_->File("h1.csv")) + " " + Q(dir_->File("h2.csv")) +
      " --config " + Q(dir_->File("config.yaml")) + " --baselines --json " +
      Q(healthy_json));
  ASSERT_EQ(healthy.exit_code, 0) << healthy.err;
  const std::string text = testing::ReadText(healthy_json);
  for (const char* name : {"imu", "spectral_imu", "nis_imu"}) {
    const auto at = text.find(std::string("\"name\":\"") + name + "\"");
    ASSERT_NE(at, std::string::npos) << name;
    const auto fpr_at = text.find("\"false_positive_rate\":", at);
    const double fpr = std::stod(text.substr(fpr_at + 22));
    if (std::string(name) == "imu") {
      // The IMU channel alone flags 1.5 % of the windows it scores; the
      // first 11 s of each flight (no full bias baseline) count as not
      // flagged: 1.5 % of the 19 s of 30 scored.
      EXPECT_NEAR(fpr, 0.015 * 19.0 / 30.0, 0.003) << name;
    } else {
      EXPECT_NEAR(fpr, 0.015, 0.002) << name;
    }
  }
  // The noise inflation on the primary sensor: most of its windows flagged.
  const auto by_fault = testing::ReadText(json).find("\"fault\":\"noise_inflation\"");
  ASSERT_NE(by_fault, std::string::npos);
  const auto imu_at = testing::ReadText(json).find("\"name\":\"spectral_imu\"", by_fault);
  const auto recall_at = testing::ReadText(json).find("\"recall\":", imu_at);
  EXPECT_GT(std::stod(testing::ReadText(json).substr(recall_at + 9)), 0.5);
}

// Streams without IMU columns: the channel is off and says so.
TEST_F(ImuCliTest, StreamsWithoutTheColumnsSayTheChannelIsOff) {
  VelocityStream stream;
  ASSERT_TRUE(ReadStreamCsv(dir_->File("f1.csv"), &stream).ok());
  VelocityStream plain = stream;
  plain.extra_names.resize(5);  // var_vx..nis_dof only
  plain.extra_columns.resize(5);
  ASSERT_TRUE(WriteStreamCsv(dir_->File("plain.csv"), plain).ok());
  const auto result = RunLostplot("evaluate " + Q(dir_->File("plain.csv")) +
                                  " --config " + Q(dir_->File("config.yaml")) +
                                  " --baselines");
  ASSERT_EQ(result.exit_code, 0) << result.err;
  EXPECT_NE(result.out.find("the IMU channel is off"), std::string::npos)
      << result.out;
  EXPECT_NE(result.out.find("plain.csv has no IMU columns"), std::string::npos);
  EXPECT_EQ(result.out.find("\nspectral_imu "), std::string::npos);
  const auto json = RunLostplot("evaluate -q " + Q(dir_->File("plain.csv")) +
                                " --config " + Q(dir_->File("config.yaml")) +
                                " --baselines --json " + Q(dir_->File("off.json")));
  ASSERT_EQ(json.exit_code, 0) << json.err;
  EXPECT_NE(testing::ReadText(dir_->File("off.json")).find("\"imu_channel\":{\"on\":false"),
            std::string::npos)
      << testing::ReadText(dir_->File("off.json"));
}

// A missing attitude column and a hole in the IMU: exit 3, naming the file,
// the column and the row.
TEST_F(ImuCliTest, BrokenImuColumnsAreInputErrors) {
  VelocityStream stream;
  ASSERT_TRUE(ReadStreamCsv(dir_->File("f1.csv"), &stream).ok());
  VelocityStream no_qw = stream;
  for (std::size_t e = 0; e < no_qw.extra_names.size(); ++e) {
    if (no_qw.extra_names[e] == "qw") {
      no_qw.extra_names.erase(no_qw.extra_names.begin() + e);
      no_qw.extra_columns.erase(no_qw.extra_columns.begin() + e);
      break;
    }
  }
  ASSERT_TRUE(WriteStreamCsv(dir_->File("no_qw.csv"), no_qw).ok());
  auto result = RunLostplot("evaluate " + Q(dir_->File("no_qw.csv")) +
                            " --config " + Q(dir_->File("config.yaml")) +
                            " --baselines");
  EXPECT_EQ(result.exit_code, 3) << result.out;
  EXPECT_NE(result.err.find("no_qw.csv: the IMU channel needs the column(s) qw"),
            std::string::npos)
      << result.err;

  VelocityStream hole = stream;
  for (std::size_t e = 0; e < hole.extra_names.size(); ++e) {
    if (hole.extra_names[e] == "wz") hole.extra_columns[e][1234] = std::nan("");
  }
  ASSERT_TRUE(WriteStreamCsv(dir_->File("hole.csv"), hole).ok());
  result = RunLostplot("evaluate " + Q(dir_->File("hole.csv")) + " --config " +
                       Q(dir_->File("config.yaml")) + " --baselines");
  EXPECT_EQ(result.exit_code, 3) << result.out;
  EXPECT_NE(result.err.find("hole.csv: row 1234 (t = 12.35 s), column wz"),
            std::string::npos)
      << result.err;
}

// The IMU columns need the IMU at least as fast as the output.
// Removes the `imu:` block of a config file's text.
std::string WithoutImuBlock(const std::string& text) {
  const auto begin = text.find("\nimu:");
  const auto end = text.find("\nprovenance:");
  if (begin == std::string::npos || end == std::string::npos) return text;
  return text.substr(0, begin) + text.substr(end);
}

// A number of the baselines row `name` in an evaluate JSON: `key` of the
// row itself ("threshold", "false_positive_rate").
double RowNumber(const std::string& json, const std::string& name, const std::string& key) {
  const auto at = json.find("\"name\":\"" + name + "\"");
  if (at == std::string::npos) return std::nan("");
  const auto value = json.find("\"" + key + "\":", at);
  return std::stod(json.substr(value + key.size() + 3));
}

// GIVEN the config with its imu block, a copy whose IMU thresholds are
// 1000 times higher, and a copy without the block
// WHEN evaluate --baselines runs on the healthy calibration flights
// THEN the IMU rows use the config's block and say so (the raised
// thresholds flag nothing; spectral_imu's threshold is the config's joint
// threshold), and without the block the channel is calibrated on the
// healthy runs at the defaults, to the 1.5 %, and says that.
TEST_F(ImuCliTest, EvaluateBaselinesUsesTheConfigsImuBlock) {
  DetectorConfig config;
  ASSERT_TRUE(LoadDetectorConfig(dir_->File("config.yaml"), &config).ok());
  ASSERT_TRUE(config.has_imu());
  DetectorConfig raised = config;
  raised.imu.threshold *= 1000.0;
  raised.imu.joint_threshold *= 1000.0;
  ASSERT_TRUE(SaveDetectorConfig(dir_->File("raised.yaml"), raised).ok());
  WriteText(dir_->File("no_block.yaml"),
            WithoutImuBlock(testing::ReadText(dir_->File("config.yaml"))));
  const std::string healthy = Q(dir_->File("h1.csv")) + " " + Q(dir_->File("h2.csv"));
  auto evaluate = [&](const std::string& name, std::string* json) {
    const std::string path = dir_->File(name + ".eval.json");
    const auto r = RunLostplot("evaluate " + healthy + " --config " + Q(dir_->File(name + ".yaml")) +
                               " --baselines --json " + Q(path));
    EXPECT_EQ(r.exit_code, 0) << r.err;
    *json = testing::ReadText(path);
    return r.out;
  };
  std::string own_json, raised_json, none_json;
  const std::string own = evaluate("config", &own_json);
  EXPECT_NE(own.find("imu, spectral_imu, nis_imu: the config's imu block (threshold " +
                     FormatNumber(config.imu.threshold) + ", joint threshold " +
                     FormatNumber(config.imu.joint_threshold) + ", latency 0 s)"),
            std::string::npos)
      << own;
  EXPECT_NE(own_json.find("\"calibration\":\"the config's imu block"), std::string::npos);
  EXPECT_NEAR(RowNumber(own_json, "spectral_imu", "threshold"), config.imu.joint_threshold,
              1e-12 * config.imu.joint_threshold);
  EXPECT_NEAR(RowNumber(own_json, "spectral_imu", "false_positive_rate"), 0.015, 0.002);
  evaluate("raised", &raised_json);
  EXPECT_EQ(RowNumber(raised_json, "imu", "false_positive_rate"), 0.0);
  EXPECT_EQ(RowNumber(raised_json, "spectral_imu", "false_positive_rate"), 0.0);
  EXPECT_NEAR(RowNumber(raised_json, "spectral_imu", "threshold"), raised.imu.joint_threshold,
              1e-12 * raised.imu.joint_threshold);
  // NIS has no block: nis_imu's joint threshold is learned as before.
  EXPECT_NEAR(RowNumber(raised_json, "nis_imu", "false_positive_rate"), 0.015, 0.002);
  const std::string none = evaluate("no_block", &none_json);
  EXPECT_NE(none.find("imu, spectral_imu, nis_imu: calibrated on the healthy runs at the "
                      "defaults (the config has no imu block)"),
            std::string::npos)
      << none;
  // calibrate wrote its block at the same defaults, so the rows agree; the
  // IMU channel alone is calibrated per speed bin, each bin's quantile
  // flagging at most 1.5 % of its few windows (it scores from 11 s on), so
  // only the joint row is held near the 1.5 %.
  EXPECT_EQ(RowNumber(none_json, "imu", "false_positive_rate"),
            RowNumber(own_json, "imu", "false_positive_rate"));
  EXPECT_LE(RowNumber(none_json, "imu", "false_positive_rate"), 0.015 + 1e-12);
  EXPECT_NEAR(RowNumber(none_json, "spectral_imu", "false_positive_rate"), 0.015, 0.002);
}

// GIVEN a config calibrated on healthy flights with the IMU columns
// THEN it has the imu block; calibrating streams without the columns
// writes none and says the channel is off.
TEST_F(ImuCliTest, CalibrateWritesTheImuBlockOnlyWithTheColumns) {
  DetectorConfig config;
  ASSERT_TRUE(LoadDetectorConfig(dir_->File("config.yaml"), &config).ok());
  ASSERT_TRUE(config.has_imu());
  // Two 30 s flights; the channel scores from 11 s on (a full 10 s bias
  // baseline behind a 1 s window): 2 x 19 s of windows every 0.1 s.
  EXPECT_GT(config.imu.healthy_windows, 350);
  EXPECT_GT(config.imu.joint_threshold, 1.0);
  EXPECT_EQ(config.imu.latency_s, 0.0);
  WriteWithoutImu(dir_->File("h1.csv"), dir_->File("h1_plain.csv"));
  const auto plain = RunLostplot("calibrate " + Q(dir_->File("h1_plain.csv")) +
                                 " -o " + Q(dir_->File("plain.yaml")));
  ASSERT_EQ(plain.exit_code, 0) << plain.err;
  EXPECT_NE(plain.err.find("the IMU channel is off (" + dir_->File("h1_plain.csv") +
                           " has no IMU columns"),
            std::string::npos)
      << plain.err;
  EXPECT_EQ(testing::ReadText(dir_->File("plain.yaml")).find("\nimu:"),
            std::string::npos);
  // The latency is written into the block.
  const auto late = RunLostplot("calibrate -q --imu-latency 0.01 " +
                                Q(dir_->File("h1.csv")) + " " + Q(dir_->File("h2.csv")) +
                                " -o " + Q(dir_->File("late.yaml")));
  ASSERT_EQ(late.exit_code, 0) << late.err;
  DetectorConfig late_config;
  ASSERT_TRUE(LoadDetectorConfig(dir_->File("late.yaml"), &late_config).ok());
  EXPECT_EQ(late_config.imu.latency_s, 0.01);
  EXPECT_NE(late_config.imu.threshold, config.imu.threshold);
}

// GIVEN the config with the imu block and a faulty flight with the columns
// WHEN detect runs over the file and live over standard input
// THEN both write the black box's columns, the same rows, the flagged
// column is the combined decision, the healthy flights are flagged at the
// calibrated 1.5 % jointly, and the fault is flagged.
TEST_F(ImuCliTest, DetectScoresTheBlackBox) {
  const std::string config = Q(dir_->File("config.yaml"));
  const auto file = RunLostplot("detect " + Q(dir_->File("f1.csv")) + " --config " +
                                config + " -o " + Q(dir_->File("f1_out.csv")) +
                                " --json " + Q(dir_->File("f1_out.json")));
  ASSERT_EQ(file.exit_code, 0) << file.err;
  EXPECT_NE(file.err.find("IMU channel on"), std::string::npos) << file.err;
  const std::string text = testing::ReadText(dir_->File("f1_out.csv"));
  EXPECT_EQ(text.substr(0, text.find('\n')),
            "t_end,speed_mps,bin,cutoff_hz,score,threshold,flagged,status,"
            "imu_score,imu_ratio,velocity_ratio,combined,joint_threshold,"
            "velocity_flagged,label");
  const auto live = RunStdin("detect - --config " + config + " < " +
                             Q(dir_->File("f1.csv")));
  ASSERT_EQ(live.exit_code, 0) << live.err;
  EXPECT_EQ(live.out, text);
  // The rows: flagged = combined > joint threshold, combined the joint
  // tail probability of the two ratios in decades (BlackBoxCombined with
  // the config's tails); faulty windows are caught better than healthy
  // ones.
  DetectorConfig loaded;
  ASSERT_TRUE(LoadDetectorConfig(dir_->File("config.yaml"), &loaded).ok());
  const testing::CsvTable table = testing::ParseCsvTable(text);
  const int flagged = table.Column("flagged"), combined = table.Column("combined");
  const int imu = table.Column("imu_ratio"), vel = table.Column("velocity_ratio");
  const int joint = table.Column("joint_threshold"), label = table.Column("label");
  // Healthy-labelled windows while the fault acts (15 to 25 s, windows
  // ending up to 1 s later) or while it still holds half the 10 s bias
  // baseline (5 s more) are not judged: the noisy updates disturb the
  // estimator's corrections whatever the 0.2 m/s velocity label says.
  long faulty = 0, faulty_flagged = 0, healthy = 0, healthy_flagged = 0;
  for (const auto& row : table.rows) {
    if (std::isnan(row[combined])) continue;
    EXPECT_EQ(row[flagged], row[combined] > row[joint] ? 1.0 : 0.0);
    EXPECT_NEAR(row[combined], loaded.imu.Combined(row[vel], row[imu]),
                1e-9 * std::max(1.0, row[combined]));
    if (row[label] != 1 && row[0] >= 15.0 && row[0] <= 31.5) continue;
    (row[label] == 1 ? faulty : healthy) += 1;
    (row[label] == 1 ? faulty_flagged : healthy_flagged) += row[flagged] == 1.0;
  }
  ASSERT_GT(faulty, 20);
  EXPECT_GT(static_cast<double>(faulty_flagged) / faulty,
            3.0 * healthy_flagged / std::max(1L, healthy));
  const std::string json = testing::ReadText(dir_->File("f1_out.json"));
  EXPECT_NE(json.find("\"channel\":\"black_box\""), std::string::npos) << json;
  EXPECT_NE(json.find("\"imu_scored_windows\":"), std::string::npos) << json;
  // The healthy calibration flights together: the joint 1.5 %.
  long windows = 0, flags = 0;
  for (const char* name : {"h1", "h2"}) {
    const auto run = RunLostplot("detect -q " + Q(dir_->File(std::string(name) + ".csv")) +
                                 " --config " + config);
    ASSERT_EQ(run.exit_code, 0) << run.err;
    const testing::CsvTable t = testing::ParseCsvTable(run.out);
    for (const auto& row : t.rows) {
      if (std::isnan(row[t.Column("combined")])) continue;
      ++windows;
      flags += row[t.Column("flagged")] == 1.0;
    }
  }
  EXPECT_NEAR(static_cast<double>(flags) / windows, 0.015, 0.004)
      << flags << " of " << windows;
}

// Streams without the IMU columns, or a config without the block: the
// output is the velocity channel's, byte for byte, and a line says the
// channel is off.
TEST_F(ImuCliTest, DetectWithoutTheChannelIsUnchanged) {
  WriteWithoutImu(dir_->File("f1.csv"), dir_->File("f1_plain.csv"));
  const std::string velocity_only = dir_->File("velocity_only.yaml");
  WriteText(velocity_only, WithoutImuBlock(testing::ReadText(dir_->File("config.yaml"))));
  const auto base = RunLostplot("detect " + Q(dir_->File("f1_plain.csv")) +
                                " --config " + Q(velocity_only) + " --json " +
                                Q(dir_->File("base.json")));
  ASSERT_EQ(base.exit_code, 0) << base.err;
  EXPECT_NE(base.err.find("the IMU channel is off (" + velocity_only + " has no imu block)"),
            std::string::npos)
      << base.err;
  EXPECT_EQ(base.out.substr(0, base.out.find('\n')),
            "t_end,speed_mps,bin,cutoff_hz,score,threshold,flagged,status,label");
  // The IMU config on the plain stream, and the plain config on the IMU
  // stream: the same bytes.
  const auto plain = RunLostplot("detect " + Q(dir_->File("f1_plain.csv")) +
                                 " --config " + Q(dir_->File("config.yaml")) +
                                 " --json " + Q(dir_->File("plain.json")));
  ASSERT_EQ(plain.exit_code, 0) << plain.err;
  EXPECT_NE(plain.err.find("f1_plain.csv has no IMU columns"), std::string::npos)
      << plain.err;
  EXPECT_EQ(plain.out, base.out);
  // The same JSON but for the config's name.
  std::string plain_json = testing::ReadText(dir_->File("plain.json"));
  const std::string imu_config = "\"config\":\"" + dir_->File("config.yaml") + "\"";
  ASSERT_NE(plain_json.find(imu_config), std::string::npos);
  plain_json.replace(plain_json.find(imu_config), imu_config.size(),
                     "\"config\":\"" + velocity_only + "\"");
  EXPECT_EQ(plain_json, testing::ReadText(dir_->File("base.json")));
  const auto columns = RunLostplot("detect " + Q(dir_->File("f1.csv")) +
                                   " --config " + Q(velocity_only));
  ASSERT_EQ(columns.exit_code, 0) << columns.err;
  EXPECT_EQ(columns.out, base.out);
  const auto live = RunStdin("detect - --config " + Q(dir_->File("config.yaml")) +
                                " < " + Q(dir_->File("f1_plain.csv")));
  ASSERT_EQ(live.exit_code, 0) << live.err;
  EXPECT_EQ(live.out, base.out);
  EXPECT_NE(live.err.find("<stdin> has no IMU columns"), std::string::npos) << live.err;
}

// A stream CSV read in chunks whose sample intervals cannot be counted
// (more than IntervalMedian::kMaxDistinct distinct ones) is read again
// whole: detect says that the IMU channel is off once, as for any other
// input, and writes what the whole read writes.
TEST_F(ImuCliTest, DetectSaysTheChannelIsOffOnceWhenTheChunkedReadStartsOver) {
  VelocityStream f1;
  ASSERT_TRUE(ReadStreamCsv(dir_->File("f1.csv"), &f1).ok());
  DetectorConfig config;
  ASSERT_TRUE(LoadDetectorConfig(dir_->File("config.yaml"), &config).ok());
  // The flight over and over at the config's rate, each interval a little
  // different from every other (jitter of at most 1 % of the period).
  VelocityStream jittered;
  const std::size_t rows = IntervalMedian::kMaxDistinct + 5000;
  const double period_s = 1.0 / config.signal.sample_rate_hz;
  double t_s = 10.0;
  for (std::size_t i = 0; i < rows; ++i) {
    const std::size_t r = i % f1.size();
    jittered.Append(t_s, f1.vx_mps[r], f1.vy_mps[r], f1.vz_mps[r]);
    t_s += period_s * (1.0 + 0.01 * static_cast<double>(i % 9973) / 9973.0 +
                       1e-9 * static_cast<double>(i));
  }
  const std::string input = dir_->File("jittered.csv");
  ASSERT_TRUE(WriteStreamCsv(input, jittered).ok());
  const std::string args = "detect " + Q(input) + " --config " + Q(dir_->File("config.yaml"));
  const auto chunked = RunLostplot(args);
  ASSERT_EQ(chunked.exit_code, 0) << chunked.err.substr(0, 2000);
  const std::string off = "the IMU channel is off (" + input + " has no IMU columns";
  std::size_t said = 0;
  for (std::size_t at = chunked.err.find(off); at != std::string::npos;
       at = chunked.err.find(off, at + 1)) {
    ++said;
  }
  EXPECT_EQ(said, 1u) << chunked.err;
  ::setenv("LOSTPLOT_CHUNK_ROWS", "0", 1);
  const auto whole = RunLostplot(args);
  ::unsetenv("LOSTPLOT_CHUNK_ROWS");
  ASSERT_EQ(whole.exit_code, 0) << whole.err.substr(0, 2000);
  EXPECT_EQ(chunked.out, whole.out);
  EXPECT_EQ(chunked.err, whole.err);
}

// Broken IMU input to detect: a missing attitude column, a non-finite
// value, a latency out of range (file and live mode).
TEST_F(ImuCliTest, DetectImuErrorsNameFileRowAndColumn) {
  VelocityStream stream;
  ASSERT_TRUE(ReadStreamCsv(dir_->File("f1.csv"), &stream).ok());
  VelocityStream no_qx = stream, hole = stream;
  for (std::size_t e = 0; e < no_qx.extra_names.size(); ++e) {
    if (no_qx.extra_names[e] == "qx") {
      no_qx.extra_names.erase(no_qx.extra_names.begin() + e);
      no_qx.extra_columns.erase(no_qx.extra_columns.begin() + e);
      break;
    }
  }
  for (std::size_t e = 0; e < hole.extra_names.size(); ++e) {
    if (hole.extra_names[e] == "ay") hole.extra_columns[e][777] = std::nan("");
  }
  ASSERT_TRUE(WriteStreamCsv(dir_->File("no_qx.csv"), no_qx).ok());
  ASSERT_TRUE(WriteStreamCsv(dir_->File("hole_ay.csv"), hole).ok());
  const std::string config = " --config " + Q(dir_->File("config.yaml"));
  auto r = RunLostplot("detect " + Q(dir_->File("no_qx.csv")) + config);
  EXPECT_EQ(r.exit_code, 3) << r.err;
  EXPECT_NE(r.err.find("no_qx.csv: the IMU channel needs the column(s) qx"),
            std::string::npos)
      << r.err;
  r = RunStdin("detect - " + config + " < " + Q(dir_->File("no_qx.csv")));
  EXPECT_EQ(r.exit_code, 3) << r.err;
  EXPECT_NE(r.err.find("<stdin>:"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("needs the column(s) qx"), std::string::npos) << r.err;
  r = RunLostplot("detect " + Q(dir_->File("hole_ay.csv")) + config);
  EXPECT_EQ(r.exit_code, 3) << r.err;
  EXPECT_NE(r.err.find("hole_ay.csv: row 777 (t = 7.78 s), column ay"),
            std::string::npos)
      << r.err;
  // Live, the empty value restarts the IMU channel and the stream goes on.
  r = RunStdin("detect - " + config + " < " + Q(dir_->File("hole_ay.csv")));
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.err.find("column ay is empty or not finite: the IMU channel restarts"),
            std::string::npos)
      << r.err;
  r = RunLostplot("detect " + Q(dir_->File("f1.csv")) + config + " --imu-latency 2");
  EXPECT_EQ(r.exit_code, 2) << r.err;
  r = RunStdin("detect - " + config + " --imu-latency -1.5 < " + Q(dir_->File("f1.csv")));
  EXPECT_EQ(r.exit_code, 2) << r.err;
}

// GIVEN a stream whose IMU is 20 ms late on the estimator's clock
// WHEN detect takes --imu-latency 0.02
// THEN its IMU scores are those of the aligned stream (within the edge
// rows the shift cannot cover), and without the option they differ.
TEST_F(ImuCliTest, DetectLatencyRealignsALateImu) {
  VelocityStream stream;
  ASSERT_TRUE(ReadStreamCsv(dir_->File("h1.csv"), &stream).ok());
  // Each row's IMU moved 2 rows (20 ms at 100 Hz) late.
  VelocityStream late = stream;
  for (const char* name : kImuColumns) {
    for (std::size_t e = 0; e < late.extra_names.size(); ++e) {
      if (late.extra_names[e] != name) continue;
      const std::vector<double>& in = stream.extra_columns[e];
      std::vector<double>& out = late.extra_columns[e];
      for (std::size_t i = 2; i < in.size(); ++i) out[i] = in[i - 2];
    }
  }
  ASSERT_TRUE(WriteStreamCsv(dir_->File("late.csv"), late).ok());
  const std::string config = " --config " + Q(dir_->File("config.yaml"));
  const auto aligned = RunLostplot("detect -q " + Q(dir_->File("h1.csv")) + config);
  const auto fixed = RunLostplot("detect -q " + Q(dir_->File("late.csv")) + config +
                                 " --imu-latency 0.02");
  const auto raw = RunLostplot("detect -q " + Q(dir_->File("late.csv")) + config);
  ASSERT_EQ(aligned.exit_code, 0) << aligned.err;
  ASSERT_EQ(fixed.exit_code, 0) << fixed.err;
  ASSERT_EQ(raw.exit_code, 0) << raw.err;
  const auto a = testing::ParseCsvTable(aligned.out);
  const auto f = testing::ParseCsvTable(fixed.out);
  const auto u = testing::ParseCsvTable(raw.out);
  const int score = a.Column("imu_score");
  ASSERT_EQ(a.rows.size(), f.rows.size());
  int compared = 0;
  double fixed_error = 0.0, raw_error = 0.0;
  for (std::size_t w = 0; w < a.rows.size(); ++w) {
    const double x = a.rows[w][score];
    if (std::isnan(x) || std::isnan(f.rows[w][score])) continue;
    // The stream's last 20 ms have no IMU after the shift.
    if (a.rows[w][0] > stream.t_s.back() - 1.1) continue;
    EXPECT_NEAR(f.rows[w][score], x, 1e-9 * x + 1e-12) << a.rows[w][0];
    fixed_error += std::fabs(f.rows[w][score] - x);
    raw_error += std::fabs(u.rows[w][score] - x);
    ++compared;
  }
  EXPECT_GT(compared, 100);
  EXPECT_GT(raw_error, 100.0 * fixed_error + 1e-9);
  // Live (`detect -`) applies the latency as file mode does: the same rows,
  // byte for byte, each written once the row L later has come in; and says
  // so. Also for a negative latency, and one longer than a window's hop.
  for (const char* latency : {"0.02", "-0.03", "0.35"}) {
    SCOPED_TRACE(latency);
    const auto file = RunLostplot("detect -q " + Q(dir_->File("late.csv")) + config +
                                  " --imu-latency " + latency);
    const auto live = RunStdin("detect - " + config + " --imu-latency " + latency + " < " +
                               Q(dir_->File("late.csv")));
    ASSERT_EQ(file.exit_code, 0) << file.err;
    ASSERT_EQ(live.exit_code, 0) << live.err;
    EXPECT_EQ(live.out, file.out);
    EXPECT_NE(live.err.find(std::string("IMU latency ") + latency +
                            " s applied as in file mode"),
              std::string::npos)
        << live.err;
  }
}

// GIVEN live `detect -` with an IMU latency of 0.35 s, its delay line sized
// for the config's rate (ceil(2 * 0.35 * fs) + 8 rows)
// WHEN the rows come at four times that rate (f1 with its times divided by
// 4: about 1.4 fs rows wait)
// THEN the line keeps every row (one decision line per hop, as many as the
// same rows at the config's rate give), warns that it grew, naming the
// latency, the capacity and the rate; every decision is 'wrong_rate', so
// the run ends with 4 (config) as any stream at the wrong rate does.
TEST_F(ImuCliTest, LiveDelayLineBeyondItsCapacityKeepsEveryRowAndSaysSo) {
  VelocityStream f1;
  ASSERT_TRUE(ReadStreamCsv(dir_->File("f1.csv"), &f1).ok());
  for (double& t : f1.t_s) t /= 4.0;
  ASSERT_TRUE(WriteStreamCsv(dir_->File("fast.csv"), f1).ok());
  const std::string config = " --config " + Q(dir_->File("config.yaml"));
  const auto fast = RunStdin("detect - " + config + " --imu-latency 0.35 < " +
                             Q(dir_->File("fast.csv")));
  const auto normal = RunStdin("detect - " + config + " --imu-latency 0.35 < " +
                               Q(dir_->File("f1.csv")));
  ASSERT_EQ(fast.exit_code, 4) << fast.err.substr(0, 2000);
  EXPECT_NE(fast.err.find("decisions were 'wrong_rate'"), std::string::npos);
  ASSERT_EQ(normal.exit_code, 0) << normal.err.substr(0, 2000);
  DetectorConfig detector_config;
  ASSERT_TRUE(LoadDetectorConfig(dir_->File("config.yaml"), &detector_config).ok());
  const double rate_hz = detector_config.signal.sample_rate_hz;
  const std::string capacity =
      std::to_string(static_cast<int>(std::ceil(2.0 * 0.35 * rate_hz)) + 8);
  EXPECT_NE(fast.err.find("more rows wait for the IMU latency 0.35 s than the " + capacity +
                          " sized for the config's " + FormatNumber(rate_hz) +
                          " Hz: the rows come faster than that; they are all kept (the queue "
                          "grows to " + std::to_string(2 * std::stoi(capacity)) + " rows)"),
            std::string::npos)
      << fast.err.substr(0, 3000);
  EXPECT_EQ(normal.err.find("more rows wait"), std::string::npos) << normal.err.substr(0, 3000);
  // Every row decided: as many decision lines as at the config's rate.
  auto lines = [](const std::string& text) {
    return std::count(text.begin(), text.end(), '\n');
  };
  EXPECT_GT(lines(normal.out), 250);
  EXPECT_EQ(lines(fast.out), lines(normal.out));
}

// GIVEN the config with the imu block
// THEN report puts the IMU residual on the timeline of an input with the
// columns (the ratio of each window, above 1 somewhere in the fault), and
// nowhere for an input without them.
TEST_F(ImuCliTest, ReportHasTheImuResidualOnTheTimeline) {
  WriteWithoutImu(dir_->File("f1.csv"), dir_->File("f1_noimu.csv"));
  const auto r = RunLostplot("report -q " + Q(dir_->File("f1.csv")) + " " +
                             Q(dir_->File("f1_noimu.csv")) + " --config " +
                             Q(dir_->File("config.yaml")) + " -o " +
                             Q(dir_->File("report.html")));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::string html = testing::ReadText(dir_->File("report.html"));
  const auto first = html.find("\"imu_series\":{\"t\":[");
  ASSERT_NE(first, std::string::npos);
  EXPECT_EQ(html.find("\"imu_series\"", first + 1), std::string::npos)
      << "the input without IMU columns has no IMU series";
  // The ratios: above 1 mostly in the fault (15 to 25 s, windows ending
  // up to 1 s later, and while half the 10 s bias baseline still holds it,
  // 5 s more), rarely outside it (the channel scores from 11 s on: a full
  // baseline).
  auto numbers = [&](const std::string& key) {
    const auto begin = html.find("\"" + key + "\":[", first) + key.size() + 4;
    std::string rows = html.substr(begin, html.find(']', begin) - begin);
    std::replace(rows.begin(), rows.end(), ',', '\n');
    std::vector<double> values;
    for (const auto& row : testing::ParseCsvTable("x\n" + rows).rows) values.push_back(row[0]);
    return values;
  };
  const std::vector<double> t = numbers("t"), ratio = numbers("ratio");
  ASSERT_EQ(t.size(), ratio.size());
  int inside_above = 0, outside_above = 0, outside = 0;
  for (std::size_t k = 0; k < t.size(); ++k) {
    const bool in_fault = t[k] >= 15.0 && t[k] <= 31.5;
    if (in_fault) inside_above += ratio[k] > 1.0;
    if (!in_fault) {
      ++outside;
      outside_above += ratio[k] > 1.0;
    }
  }
  EXPECT_GT(inside_above, 20);
  EXPECT_GT(outside, 30);
  EXPECT_LT(outside_above, 0.1 * outside);
}

TEST_F(ImuCliTest, SimulatorRefusesAnImuSlowerThanTheOutput) {
  const auto result = RunLostplot(
      "simulate -q --scenario '" + std::string(LOSTPLOT_SOURCE_DIR) +
      "/configs/sim/hover.yaml' --duration 20 --rate 400 --imu-columns -o " +
      Q(dir_->File("fast.csv")));
  EXPECT_EQ(result.exit_code, 4) << result.err;
  EXPECT_NE(result.err.find("at least as fast as the output (400 Hz)"),
            std::string::npos)
      << result.err;
}

}  // namespace
}  // namespace lostplot

namespace lostplot {
namespace {

ImuSampleInput ImuAt(const VelocityStream& s, std::size_t i) {
  ImuSampleInput in;
  const char* q[4] = {"qw", "qx", "qy", "qz"};
  const char* f[3] = {"ax", "ay", "az"};
  const char* w[3] = {"wx", "wy", "wz"};
  for (int k = 0; k < 4; ++k) in.world_q_body[k] = (*s.FindExtra(q[k]))[i];
  for (int k = 0; k < 3; ++k) in.f_body_mps2[k] = (*s.FindExtra(f[k]))[i];
  for (int k = 0; k < 3; ++k) in.w_body_rps[k] = (*s.FindExtra(w[k]))[i];
  return in;
}

// GIVEN the black-box detector calibrated on two healthy flights
// WHEN it runs online over them, one sample at a time
// THEN its IMU scores equal the offline ones, it flags the configured
// 1.5 % of their windows jointly (not the 3 % of an OR), and Push allocates
// nothing.
TEST_F(ImuCliTest, OnlineBlackBoxDetectorHoldsTheJointRate) {
  VelocityStream h1, h2;
  ASSERT_TRUE(ReadStreamCsv(dir_->File("h1.csv"), &h1).ok());
  ASSERT_TRUE(ReadStreamCsv(dir_->File("h2.csv"), &h2).ok());
  DetectorConfig config;
  ASSERT_TRUE(LoadDetectorConfig(dir_->File("config.yaml"), &config).ok());
  ImuChannelSpec spec;
  Status status =
      calib::CalibrateImuSpec({&h1, &h2}, config, ImuResidualOptions(), &spec);
  ASSERT_TRUE(status.ok()) << status.message();
  EXPECT_GT(spec.joint_threshold, 1.0);
  std::unique_ptr<BlackBoxDetector> detector;
  ASSERT_TRUE(BlackBoxDetector::Create(config, spec, &detector).ok());
  const int n = config.ToAnalyzerOptions().WindowSamples();
  long windows = 0, flagged = 0, either = 0, compared = 0;
  for (const VelocityStream* s : {&h1, &h2}) {
    detector->Reset();
    std::vector<double> t_end, online;
    std::vector<uint8_t> joint, alone;
    for (auto* v : {&t_end, &online}) v->reserve(s->size());
    for (auto* v : {&joint, &alone}) v->reserve(s->size());
    const long before = testing::AllocationCount();
    for (std::size_t i = 0; i < s->size(); ++i) {
      const double v[3] = {s->vx_mps[i], s->vy_mps[i], s->vz_mps[i]};
      if (detector->Push(s->t_s[i], v, ImuAt(*s, i)) !=
          Detector::PushResult::kDecision) {
        continue;
      }
      const BlackBoxDecision& d = detector->decision();
      if (!d.velocity.scored()) continue;
      t_end.push_back(d.velocity.t_end_s);
      online.push_back(d.imu_score_m2_s4);
      joint.push_back(d.flagged);
      alone.push_back(d.imu_ratio > 1.0 || d.velocity.window_flagged);
    }
    EXPECT_EQ(testing::AllocationCount() - before, 0) << "Push allocated";
    // The offline scores of the same windows.
    std::vector<double> offline;
    ASSERT_TRUE(calib::ImuWindowScores(*s, ImuResidualOptions(),
                                       config.signal.max_gap_periods, n, t_end, &offline)
                    .ok());
    for (std::size_t w = 0; w < t_end.size(); ++w) {
      ASSERT_EQ(std::isnan(online[w]), std::isnan(offline[w])) << w;
      if (std::isnan(online[w])) continue;
      EXPECT_NEAR(online[w], offline[w], 1e-9 * offline[w] + 1e-15) << w;
      ++compared;
    }
    windows += static_cast<long>(t_end.size());
    for (std::size_t w = 0; w < joint.size(); ++w) {
      flagged += joint[w];
      either += alone[w];
    }
  }
  EXPECT_GT(compared, 350);  // the windows with a full IMU baseline
  // Labels aside (a few truth-faulty windows are left out of calibration),
  // the joint rule flags 1.5 %; the two 1.5 % rules OR-ed flag more.
  EXPECT_NEAR(static_cast<double>(flagged) / windows, 0.015, 0.003)
      << flagged << " of " << windows;
  EXPECT_GT(either, flagged);
}

// The service lines of a stream with the IMU columns: per row an attitude
// line, an IMU line (the row's interval mean, stamped at the row: the IMU
// held over the period ending at its stamp) and the velocity line.
// `skip(i, kind)` leaves lines out.
template <typename Skip>
std::string ServiceLines(const VelocityStream& s, const std::string& name, Skip skip) {
  std::string out;
  char line[512];
  for (std::size_t i = 0; i < s.size(); ++i) {
    const ImuSampleInput in = ImuAt(s, i);
    if (!skip(i, 'a')) {
      std::snprintf(line, sizeof(line), "%s,att,%.17g,%.17g,%.17g,%.17g,%.17g\n", name.c_str(),
                    s.t_s[i], in.world_q_body[0], in.world_q_body[1], in.world_q_body[2],
                    in.world_q_body[3]);
      out += line;
    }
    if (!skip(i, 'i')) {
      std::snprintf(line, sizeof(line), "%s,imu,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g\n",
                    name.c_str(), s.t_s[i], in.f_body_mps2[0], in.f_body_mps2[1],
                    in.f_body_mps2[2], in.w_body_rps[0], in.w_body_rps[1], in.w_body_rps[2]);
      out += line;
    }
    std::snprintf(line, sizeof(line), "%s,%.17g,%.17g,%.17g,%.17g\n", name.c_str(), s.t_s[i],
                  s.vx_mps[i], s.vy_mps[i], s.vz_mps[i]);
    out += line;
  }
  return out;
}

// The value of "key" in a flat JSON line ("" when absent).
std::string Field(const std::string& line, const std::string& key) {
  const auto at = line.find("\"" + key + "\":");
  if (at == std::string::npos) return "";
  auto begin = at + key.size() + 3;
  if (line[begin] == '"') {
    ++begin;
    return line.substr(begin, line.find('"', begin) - begin);
  }
  return line.substr(begin, line.find_first_of(",}", begin) - begin);
}

// The output lines of `type` ("decision", "error", ...).
std::vector<std::string> OfType(const std::string& out, const std::string& type) {
  std::vector<std::string> lines;
  std::size_t begin = 0;
  while (begin < out.size()) {
    const auto end = out.find('\n', begin);
    const std::string line = out.substr(begin, end - begin);
    if (line.find("\"type\":\"" + type + "\"") != std::string::npos) lines.push_back(line);
    if (end == std::string::npos) break;
    begin = end + 1;
  }
  return lines;
}

// GIVEN the config with the imu block in a service
// WHEN the stream comes as attitude, IMU and velocity lines
// THEN every decision's flag is detect's black-box flag, window for
// window, with no error; and broken IMU lines (a field not a number, out
// of order, a gap, a missing attitude) are errors naming the line and what
// is wrong, and the service goes on deciding.
TEST_F(ImuCliTest, ServeTakesImuAndAttitudeLines) {
  VelocityStream f1;
  ASSERT_TRUE(ReadStreamCsv(dir_->File("f1.csv"), &f1).ok());
  const std::string yaml = dir_->File("service.yaml");
  WriteText(yaml,
            "schema_version: 1\ninput:\n  source: stdin\n  on_full: block\n"
            "status_interval_s: 0\nestimators:\n  - name: f1\n    config: " +
                dir_->File("config.yaml") + "\n    stale_timeout_s: 30\n");
  auto write = [&](const std::string& name, const std::string& text) {
    WriteText(dir_->File(name), text);
  };
  write("in.txt", ServiceLines(f1, "f1", [](std::size_t, char) { return false; }));
  const auto served = RunStdin("serve --config " + Q(yaml) + " < " + Q(dir_->File("in.txt")));
  ASSERT_EQ(served.exit_code, 0) << served.err;
  EXPECT_TRUE(OfType(served.out, "error").empty()) << served.out.substr(0, 2000);
  const auto detect = RunLostplot("detect -q " + Q(dir_->File("f1.csv")) + " --config " +
                                  Q(dir_->File("config.yaml")));
  ASSERT_EQ(detect.exit_code, 0) << detect.err;
  const testing::CsvTable rows = testing::ParseCsvTable(detect.out);
  const std::vector<std::string> decisions = OfType(served.out, "decision");
  ASSERT_EQ(decisions.size(), rows.rows.size());
  int flagged = 0;
  for (std::size_t w = 0; w < decisions.size(); ++w) {
    const bool detect_flag = rows.rows[w][rows.Column("flagged")] == 1.0;
    EXPECT_EQ(Field(decisions[w], "flagged"), detect_flag ? "true" : "false")
        << w << ": " << decisions[w];
    flagged += detect_flag;
  }
  EXPECT_GT(flagged, 5);

  // Broken lines. Rows 1000-1009 without IMU (a gap), 2000-2009 without
  // attitude; then a bad field, an IMU line out of order.
  std::string broken = ServiceLines(f1, "f1", [](std::size_t i, char kind) {
    return (kind == 'i' && i >= 1000 && i < 1010) || (kind == 'a' && i >= 2000 && i < 2010);
  });
  broken += "f1,imu,1.5,x,0,9.8,0,0,0\n";
  broken += "f1,imu,2.5,0,0,9.8,0,0,0\n";
  write("broken.txt", broken);
  const auto bad = RunStdin("serve --config " + Q(yaml) + " < " + Q(dir_->File("broken.txt")));
  ASSERT_EQ(bad.exit_code, 0) << bad.err;
  const std::vector<std::string> errors = OfType(bad.out, "error");
  auto has = [&](const std::string& kind, const std::string& text, std::string* line) {
    for (const std::string& e : errors) {
      if (Field(e, "kind") == kind && e.find(text) != std::string::npos) {
        *line = Field(e, "line");
        return true;
      }
    }
    return false;
  };
  std::string line;
  // Without IMU lines from row 1000 on, the velocity line of row 1002
  // (input line 3 * 1000 + 2 * 3, 1-based) is the first whose interval the
  // IMU held over 2.5 periods no longer covers.
  EXPECT_TRUE(has("imu", "the IMU lines do not cover", &line)) << bad.out.substr(0, 3000);
  EXPECT_EQ(line, "3006") << line;
  EXPECT_TRUE(has("imu", "imu gap of 0.1", &line)) << bad.out.substr(0, 3000);
  EXPECT_TRUE(has("imu", "no attitude line (name,att,t,qw,qx,qy,qz)", &line));
  const int total_lines = static_cast<int>(3 * f1.size() - 20 + 2);
  EXPECT_TRUE(has("malformed", "imu: ax is not a finite number", &line));
  EXPECT_EQ(line, std::to_string(total_lines - 1));
  EXPECT_TRUE(has("out_of_order", "imu sample at t = 2.5 s is not after the previous IMU sample",
                  &line));
  EXPECT_EQ(line, std::to_string(total_lines));
  // The service went on: as many decisions as before.
  EXPECT_EQ(OfType(bad.out, "decision").size(), decisions.size());
}

// GIVEN the service lines of a stream in time order, and the same samples
// through service::ImuSync (the ROS nodes' order) with each odometry
// sample arriving before the IMU that covers it
// THEN the decisions are the same, line for line; and an odometry sample
// whose IMU never comes goes on after the wait.
TEST_F(ImuCliTest, ImuSyncGivesTheDecisionsOfLinesInTimeOrder) {
  VelocityStream f1;
  ASSERT_TRUE(ReadStreamCsv(dir_->File("f1.csv"), &f1).ok());
  const service::ServiceConfig config = F1ServiceConfig();
  auto decisions = [&](bool through_sync) {
    std::vector<std::string> out;
    service::JsonLinesListener listener([&out](std::string_view line) {
      if (line.find("\"type\":\"decision\"") != std::string_view::npos) out.emplace_back(line);
    });
    std::unique_ptr<service::Service> svc;
    EXPECT_TRUE(service::Service::Create(config, {}, &listener, 0.0, &svc).ok());
    listener.set_service(svc.get());
    if (!through_sync) {
      const std::string text = ServiceLines(f1, "f1", [](std::size_t, char) { return false; });
      std::size_t line_number = 0;
      for (std::size_t begin = 0; begin < text.size();) {
        const auto end = text.find('\n', begin);
        svc->HandleLine(text.substr(begin, end - begin), ++line_number, 0.0);
        begin = end + 1;
      }
      return out;
    }
    service::ImuSync sync(0);
    for (std::size_t i = 0; i < f1.size(); ++i) {
      const ImuSampleInput in = ImuAt(f1, i);
      const double v[3] = {f1.vx_mps[i], f1.vy_mps[i], f1.vz_mps[i]};
      sync.AddSample(f1.t_s[i], v, in.world_q_body, 0.0);
      EXPECT_EQ(sync.Release(svc.get(), 0.0, false), 0);
      EXPECT_EQ(sync.waiting_samples(), 1u) << i;  // Its IMU has not come.
      sync.AddImu(f1.t_s[i], in.f_body_mps2, in.w_body_rps);
      EXPECT_EQ(sync.Release(svc.get(), 0.0, false), 0);
      EXPECT_EQ(sync.waiting_samples(), 0u) << i;
    }
    // A sample whose IMU never comes waits, then goes on.
    const double v[3] = {0.0, 0.0, 0.0};
    const double q[4] = {1.0, 0.0, 0.0, 0.0};
    sync.AddSample(f1.t_s.back() + 0.01, v, q, 5.0);
    sync.Release(svc.get(), 5.1, false);
    EXPECT_EQ(sync.waiting_samples(), 1u);
    sync.Release(svc.get(), 5.3, false);
    EXPECT_EQ(sync.waiting_samples(), 0u);
    EXPECT_EQ(svc->GetStatus(5.3).estimators[0].samples, static_cast<std::int64_t>(f1.size() + 1));
    return out;
  };
  const std::vector<std::string> lines = decisions(false), synced = decisions(true);
  ASSERT_GT(lines.size(), 250u);
  ASSERT_GE(synced.size(), lines.size());
  for (std::size_t i = 0; i < lines.size(); ++i) EXPECT_EQ(synced[i], lines[i]) << i;
}

// GIVEN service::ImuSync sized for the estimator's config, warmed up on a
// quarter of f1
// WHEN the rest passes through it into the service, each odometry sample
// before the IMU that covers it (as a node may get them)
// THEN AddSample, AddImu and Release allocate nothing; and odometry beyond
// its ring (added without a Release) is kept, counted in grown() and said
// in GrownMessage(), then released after the wait.
TEST_F(ImuCliTest, ImuSyncAllocatesNothingAfterWarmUp) {
  VelocityStream f1;
  ASSERT_TRUE(ReadStreamCsv(dir_->File("f1.csv"), &f1).ok());
  std::size_t bytes = 0;
  service::JsonLinesListener listener([&bytes](std::string_view line) { bytes += line.size(); });
  std::unique_ptr<service::Service> svc;
  ASSERT_TRUE(service::Service::Create(F1ServiceConfig(), {}, &listener, 0.0, &svc).ok());
  listener.set_service(svc.get());
  const double rate_hz = svc->detector_config(0).signal.sample_rate_hz;
  service::ImuSync sync(0, svc->detector_config(0));
  EXPECT_EQ(sync.sample_capacity(), service::ImuSync::SampleCapacityFor(rate_hz, 0.25));
  EXPECT_EQ(service::ImuSync::SampleCapacityFor(100.0, 0.25), 50u + 64u);
  EXPECT_EQ(sync.imu_capacity(), 4096u + 512u);
  std::vector<ImuSampleInput> in(f1.size());
  for (std::size_t i = 0; i < f1.size(); ++i) in[i] = ImuAt(f1, i);
  int rejected = 0;
  auto push = [&](std::size_t i) {
    const double v[3] = {f1.vx_mps[i], f1.vy_mps[i], f1.vz_mps[i]};
    sync.AddSample(f1.t_s[i], v, in[i].world_q_body, 0.0);
    rejected += sync.Release(svc.get(), 0.0, false);
    sync.AddImu(f1.t_s[i], in[i].f_body_mps2, in[i].w_body_rps);
    rejected += sync.Release(svc.get(), 0.0, false);
  };
  const std::size_t warm_up = f1.size() / 4;
  ASSERT_GT(warm_up, 500u);
  for (std::size_t i = 0; i < warm_up; ++i) push(i);
  const long before = testing::AllocationCount();
  for (std::size_t i = warm_up; i < f1.size(); ++i) push(i);
  EXPECT_EQ(testing::AllocationCount() - before, 0);
  EXPECT_EQ(rejected, 0);
  EXPECT_EQ(sync.grown(), 0);
  EXPECT_GT(bytes, 0u);
  EXPECT_EQ(svc->GetStatus(0.0).estimators[0].samples, static_cast<std::int64_t>(f1.size()));

  // Past the odometry ring: every sample kept, the growth counted and said.
  const std::size_t capacity = sync.sample_capacity(), n = capacity + 10;
  const double v[3] = {0.0, 0.0, 0.0};
  const double q[4] = {1.0, 0.0, 0.0, 0.0};
  for (std::size_t i = 0; i < n; ++i) sync.AddSample(f1.t_s.back() + 0.01 * (i + 1), v, q, 10.0);
  EXPECT_EQ(sync.waiting_samples(), n);
  EXPECT_EQ(sync.grown(), 1);
  EXPECT_EQ(sync.sample_capacity(), 2 * capacity);
  EXPECT_NE(sync.GrownMessage().find("they are all kept, the queues now hold " +
                                     std::to_string(2 * capacity) + " odometry"),
            std::string::npos)
      << sync.GrownMessage();
  // Their IMU never comes: after the wait they go on, in order.
  EXPECT_EQ(sync.Release(svc.get(), 10.3, false), 0);
  EXPECT_EQ(sync.waiting_samples(), 0u);
  EXPECT_EQ(svc->GetStatus(10.3).estimators[0].samples,
            static_cast<std::int64_t>(f1.size() + n));
}

// GIVEN a service whose config has the imu block
// WHEN attitude, IMU and velocity lines come after a warm-up
// THEN the sample path allocates nothing, and the IMU lines parse with
// their fields (a bad field named in the message).
TEST_F(ImuCliTest, ServiceImuPathAllocatesNothing) {
  VelocityStream f1;
  ASSERT_TRUE(ReadStreamCsv(dir_->File("f1.csv"), &f1).ok());
  const service::ServiceConfig config = F1ServiceConfig();
  std::size_t bytes = 0;
  service::JsonLinesListener listener(
      [&bytes](std::string_view line) { bytes += line.size(); });
  std::unique_ptr<service::Service> svc;
  const Status created = service::Service::Create(config, {}, &listener, 0.0, &svc);
  ASSERT_TRUE(created.ok()) << created.message();
  listener.set_service(svc.get());
  const std::string text = ServiceLines(f1, "f1", [](std::size_t, char) { return false; });
  std::vector<std::string> lines;
  for (std::size_t begin = 0; begin < text.size();) {
    const auto end = text.find('\n', begin);
    lines.push_back(text.substr(begin, end - begin));
    begin = end + 1;
  }
  for (std::size_t i = 0; i < 3000; ++i) svc->HandleLine(lines[i], i + 1, 0.0);
  const long before = testing::AllocationCount();
  for (std::size_t i = 3000; i < lines.size(); ++i) {
    svc->HandleLine(lines[i], static_cast<std::int64_t>(i + 1), 0.0);
  }
  EXPECT_EQ(testing::AllocationCount() - before, 0);
  EXPECT_GT(bytes, 0u);

  service::InputLine line;
  const char* error = nullptr;
  ASSERT_TRUE(service::ParseInputLine("f1,imu,1.5,0.1,0.2,9.8,0.01,0.02,0.03",
                                      service::InputFormat::kAuto, &line, &error));
  EXPECT_EQ(line.kind, service::InputLine::Kind::kImu);
  EXPECT_EQ(line.t_s, 1.5);
  EXPECT_EQ(line.values[2], 9.8);
  EXPECT_EQ(line.values[5], 0.03);
  ASSERT_TRUE(service::ParseInputLine("f1,att,1.5,1,0,0,0", service::InputFormat::kCsv,
                                      &line, &error));
  EXPECT_EQ(line.kind, service::InputLine::Kind::kAttitude);
  EXPECT_EQ(line.values[0], 1.0);
  for (const auto& [bad, message] : std::vector<std::pair<const char*, const char*>>{
           {"f1,imu,1.5,0.1,0.2,9.8,0.01,0.02", "imu: expected 9 fields name,imu,t,ax,ay,az,wx,wy,wz"},
           {"f1,imu,1.5,0.1,0.2,9.8,0.01,nan,0.03", "imu: wy is not a finite number"},
           {"f1,att,1.5,1,0,zero,0", "att: qy is not a finite number"},
           {"f1,att,inf,1,0,0,0", "att: t is not a finite number"},
           {",imu,1.5,0.1,0.2,9.8,0.01,0.02,0.03", "imu: empty estimator name"}}) {
    EXPECT_FALSE(service::ParseInputLine(bad, service::InputFormat::kAuto, &line, &error))
        << bad;
    EXPECT_STREQ(error, message) << bad;
  }
}

}  // namespace
}  // namespace lostplot
