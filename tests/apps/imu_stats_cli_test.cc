// The IMU channel in the mergeable calibration statistics (issue 16):
// `calibrate --stats-out` carries an IMU block, `merge` makes the config's
// imu block from it, and the service's `!commit` learns it from imu and att
// lines. Each is compared with the exact `calibrate` on the same windows,
// within the bounds calib/imu_stats.h states: medians within sqrt(rho),
// the IMU threshold within rho, the joint threshold (the union of the two
// channels' ratios) within rho^2 of the union threshold of the exact ratios
// and never below the exact joint threshold by more than rho^2; rho =
// 10^(1/100) at the default 100 buckets per decade.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <tuple>
#include <memory>
#include <string>
#include <vector>

#include "lostplot/detector/detector_config.h"
#include "lostplot/detector/stream.h"
#include "lostplot/service/json_lines.h"
#include "lostplot/service/service.h"
#include "test_util.h"

namespace lostplot {
namespace {

using testing::RunLostplot;

std::string Q(const std::string& path) { return "'" + path + "'"; }

const double kRho = std::pow(10.0, 1.0 / 100.0);

// Within a factor `factor` of each other.
bool Within(double a, double b, double factor) {
  return a <= b * factor * (1 + 1e-12) && b <= a * factor * (1 + 1e-12);
}

class ImuStatsCliTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new testing::TempDir();
    const std::string configs = std::string(LOSTPLOT_SOURCE_DIR) + "/configs/sim/";
    // Two healthy 40 s flights (the IMU channel scores from 11 s on), with
    // the label and truth columns dropped so that every window is learned
    // (as the service does, which has no labels); and copies without the
    // IMU columns.
    for (const auto& [scenario, seed, name] :
         {std::make_tuple("figure8", 1, "h1"), std::make_tuple("circle", 2, "h2")}) {
      const std::string sim = dir_->File(std::string(name) + "_sim.csv");
      const auto result = RunLostplot("simulate -q --scenario " + Q(configs + scenario + ".yaml") +
                                      " --seed " + std::to_string(seed) +
                                      " --duration 40 --rate 100 --imu-columns -o " + Q(sim));
      ASSERT_EQ(result.exit_code, 0) << result.err;
      VelocityStream stream;
      ASSERT_TRUE(ReadStreamCsv(sim, &stream).ok());
      stream.label.clear();
      stream.vx_true_mps.clear();
      stream.vy_true_mps.clear();
      stream.vz_true_mps.clear();
      ASSERT_TRUE(WriteStreamCsv(dir_->File(std::string(name) + ".csv"), stream).ok());
      std::vector<std::string> names;
      std::vector<std::vector<double>> columns;
      const std::vector<std::string> imu = {"qw", "qx", "qy", "qz", "ax",
                                            "ay", "az", "wx", "wy", "wz"};
      for (std::size_t k = 0; k < stream.extra_names.size(); ++k) {
        if (std::find(imu.begin(), imu.end(), stream.extra_names[k]) != imu.end()) continue;
        names.push_back(stream.extra_names[k]);
        columns.push_back(stream.extra_columns[k]);
      }
      stream.extra_names = names;
      stream.extra_columns = columns;
      ASSERT_TRUE(WriteStreamCsv(dir_->File(std::string(name) + "_plain.csv"), stream).ok());
    }
    const auto exact = RunLostplot("calibrate -q " + Q(dir_->File("h1.csv")) + " " +
                                   Q(dir_->File("h2.csv")) + " -o " + Q(dir_->File("exact.yaml")));
    ASSERT_EQ(exact.exit_code, 0) << exact.err;
  }
  static void TearDownTestSuite() { delete dir_; }

  // The fraction of the windows of `inputs` that the black box of
  // `config` flags (detect's combined > joint_threshold), of the windows
  // with a velocity ratio.
  static double JointFlaggedFraction(const std::string& config,
                                     const std::vector<std::string>& inputs) {
    std::int64_t n = 0, flagged = 0;
    for (const std::string& input : inputs) {
      const auto detect = RunLostplot("detect -q " + Q(dir_->File(input)) + " --config " +
                                      Q(dir_->File(config)));
      EXPECT_EQ(detect.exit_code, 0) << detect.err;
      const testing::CsvTable t = testing::ParseCsvTable(detect.out);
      const int vel = t.Column("velocity_ratio"), combined = t.Column("combined"),
                joint = t.Column("joint_threshold");
      for (const auto& row : t.rows) {
        if (!std::isfinite(row[vel])) continue;
        ++n;
        flagged += row[combined] > row[joint];
      }
    }
    return static_cast<double>(flagged) / std::max<std::int64_t>(n, 1);
  }

  // Checks a config's imu block made from statistics against the exact one.
  static void ExpectWithinBounds(const ImuChannelSpec& got, const ImuChannelSpec& exact) {
    ASSERT_EQ(got.bin_median_m2_s4.size(), exact.bin_median_m2_s4.size());
    for (std::size_t b = 0; b < got.bin_median_m2_s4.size(); ++b) {
      EXPECT_EQ(got.bin_extrapolated[b], exact.bin_extrapolated[b]) << b;
      EXPECT_TRUE(Within(got.bin_median_m2_s4[b], exact.bin_median_m2_s4[b], std::sqrt(kRho)))
          << "bin " << b << ": " << got.bin_median_m2_s4[b] << " vs " << exact.bin_median_m2_s4[b];
    }
    EXPECT_EQ(got.healthy_windows, exact.healthy_windows);
    EXPECT_TRUE(Within(got.threshold, exact.threshold, kRho))
        << got.threshold << " vs " << exact.threshold;
    // The tails: the same entries, each within the buckets' error (a
    // bucket and the threshold's for the velocity ratio, a bucket, the
    // median's and the threshold's for the IMU ratio: 2 and 2.5 x 0.01
    // decades).
    const double decade = std::log10(kRho);
    for (auto [g, e, bound] : {std::tuple{&got.velocity_tail, &exact.velocity_tail, 2 * decade},
                               std::tuple{&got.imu_tail, &exact.imu_tail, 2.5 * decade}}) {
      ASSERT_EQ(g->log10_ratio.size(), e->log10_ratio.size());
      for (std::size_t k = 0; k < g->log10_ratio.size(); ++k) {
        EXPECT_NEAR(g->log10_ratio[k], e->log10_ratio[k], bound + 1e-12) << k;
      }
    }
    // The union bound's joint threshold: min p <= 0.015 / 2 on two channels.
    EXPECT_DOUBLE_EQ(got.joint_threshold, -std::log10(0.015 - 0.25 * 0.015 * 0.015));
    EXPECT_EQ(got.residual.gravity_mps2, exact.residual.gravity_mps2);
    EXPECT_EQ(got.residual.bias_horizon_s, exact.residual.bias_horizon_s);
    EXPECT_EQ(got.latency_s, exact.latency_s);
  }

  static testing::TempDir* dir_;
};
testing::TempDir* ImuStatsCliTest::dir_ = nullptr;

// GIVEN two healthy flights with the IMU columns
// WHEN their statistics are made in one pass and per flight, then merged
// THEN the merged statistics are the one pass's byte for byte, carry the
// IMU block, and merge's imu block equals calibrate's within the bounds;
// the joint threshold flags at most the promised 1.5 % of the windows.
TEST_F(ImuStatsCliTest, MergeEqualsCalibrateWithinTheBounds) {
  auto run = [](const std::string& args) {
    const auto r = RunLostplot(args);
    EXPECT_EQ(r.exit_code, 0) << args << "\n" << r.err;
    return r;
  };
  run("calibrate -q " + Q(dir_->File("h1.csv")) + " " + Q(dir_->File("h2.csv")) +
      " --stats-out " + Q(dir_->File("s12.txt")));
  run("calibrate -q " + Q(dir_->File("h1.csv")) + " --stats-out " + Q(dir_->File("s1.txt")));
  run("calibrate -q " + Q(dir_->File("h2.csv")) + " --stats-out " + Q(dir_->File("s2.txt")));
  const auto merged = run("merge " + Q(dir_->File("s1.txt")) + " " + Q(dir_->File("s2.txt")) +
                          " --stats-out " + Q(dir_->File("m12.txt")) + " -o " +
                          Q(dir_->File("merged.yaml")));
  const std::string one_pass = testing::ReadText(dir_->File("s12.txt"));
  EXPECT_EQ(testing::ReadText(dir_->File("m12.txt")), one_pass);
  EXPECT_NE(one_pass.find("\nimu_stats 1\n"), std::string::npos);
  EXPECT_NE(one_pass.find("\nimu_inputs 2\n"), std::string::npos);
  EXPECT_NE(merged.err.find("imu channel:"), std::string::npos) << merged.err;
  DetectorConfig exact, from_stats;
  ASSERT_TRUE(LoadDetectorConfig(dir_->File("exact.yaml"), &exact).ok());
  ASSERT_TRUE(LoadDetectorConfig(dir_->File("merged.yaml"), &from_stats).ok());
  ASSERT_TRUE(exact.has_imu());
  ASSERT_TRUE(from_stats.has_imu());
  EXPECT_GT(exact.imu.healthy_windows, 500);  // 2 x 29 s of windows every 0.1 s
  ExpectWithinBounds(from_stats.imu, exact.imu);
  // The joint false-positive rate on the calibration windows: calibrate's
  // is the promise (one window of rounding aside), the merged config's at
  // most it (the union bound; 1 % of the windows of slack for the buckets).
  const std::vector<std::string> inputs = {"h1.csv", "h2.csv"};
  EXPECT_NEAR(JointFlaggedFraction("exact.yaml", inputs), 0.015, 0.002);
  EXPECT_LE(JointFlaggedFraction("merged.yaml", inputs), 0.015 + 0.01);
}

// GIVEN streams without IMU columns (or only some inputs with them)
// THEN the statistics have no IMU block (their text as before) and merge
// writes no imu block, saying why when some inputs had the columns.
TEST_F(ImuStatsCliTest, VelocityOnlyStatsStayAsTheyWere) {
  const auto plain = RunLostplot("calibrate -q " + Q(dir_->File("h2_plain.csv")) +
                                 " --stats-out " + Q(dir_->File("p2.txt")));
  ASSERT_EQ(plain.exit_code, 0) << plain.err;
  EXPECT_EQ(testing::ReadText(dir_->File("p2.txt")).find("imu_"), std::string::npos);
  const auto merged = RunLostplot("merge " + Q(dir_->File("p2.txt")) + " -o " +
                                  Q(dir_->File("p2.yaml")));
  ASSERT_EQ(merged.exit_code, 0) << merged.err;
  DetectorConfig config;
  ASSERT_TRUE(LoadDetectorConfig(dir_->File("p2.yaml"), &config).ok());
  EXPECT_FALSE(config.has_imu());
  EXPECT_EQ(merged.err.find("IMU"), std::string::npos) << merged.err;
  // One input with the columns, one without: the channel is off.
  const auto s1 = RunLostplot("calibrate -q " + Q(dir_->File("h1.csv")) + " --stats-out " +
                              Q(dir_->File("s1_only.txt")));
  ASSERT_EQ(s1.exit_code, 0) << s1.err;
  const auto mixed = RunLostplot("merge " + Q(dir_->File("s1_only.txt")) + " " +
                                 Q(dir_->File("p2.txt")) + " -o " + Q(dir_->File("mixed.yaml")));
  ASSERT_EQ(mixed.exit_code, 0) << mixed.err;
  EXPECT_NE(mixed.err.find("the IMU channel is off (1 of the 2 inputs have IMU columns)"),
            std::string::npos)
      << mixed.err;
  ASSERT_TRUE(LoadDetectorConfig(dir_->File("mixed.yaml"), &config).ok());
  EXPECT_FALSE(config.has_imu());
  // A broken IMU block is an input error naming the file and the line.
  std::string text = testing::ReadText(dir_->File("s1_only.txt"));
  const auto at = text.find("imu_windows ");
  ASSERT_NE(at, std::string::npos);
  text.replace(at, text.find('\n', at) - at, "imu_windows 7");
  {
    std::FILE* f = std::fopen(dir_->File("broken.txt").c_str(), "w");
    ASSERT_NE(f, nullptr);
    std::fwrite(text.data(), 1, text.size(), f);
    std::fclose(f);
  }
  const auto broken = RunLostplot("merge " + Q(dir_->File("broken.txt")) + " -o " +
                                  Q(dir_->File("broken.yaml")));
  EXPECT_EQ(broken.exit_code, 3) << broken.err;
  EXPECT_NE(broken.err.find("broken.txt: the IMU bins' windows do not add up to 'imu_windows'"),
            std::string::npos)
      << broken.err;
}

// GIVEN a service that learns one flight from its velocity, imu and att
// lines, started from a velocity-only config
// WHEN it commits
// THEN the learned config has the imu block, equal to calibrate's on the
// same flight within the bounds.
TEST_F(ImuStatsCliTest, ServiceCommitLearnsTheImuBlock) {
  const auto plain = RunLostplot("calibrate -q " + Q(dir_->File("h1_plain.csv")) + " -o " +
                                 Q(dir_->File("plain.yaml")));
  ASSERT_EQ(plain.exit_code, 0) << plain.err;
  const auto exact1 = RunLostplot("calibrate -q " + Q(dir_->File("h1.csv")) + " -o " +
                                  Q(dir_->File("exact1.yaml")));
  ASSERT_EQ(exact1.exit_code, 0) << exact1.err;
  VelocityStream h1;
  ASSERT_TRUE(ReadStreamCsv(dir_->File("h1.csv"), &h1).ok());
  service::ServiceConfig config;
  service::EstimatorSpec spec;
  spec.name = "h1";
  spec.config_path = dir_->File("plain.yaml");
  spec.stale_timeout_s = 1000.0;
  spec.learn.enabled = true;
  spec.learned_config_path = dir_->File("learned.yaml");
  config.estimators.push_back(spec);
  std::vector<std::string> errors;
  service::JsonLinesListener listener([&errors](std::string_view line) {
    if (line.find("\"type\":\"error\"") != std::string_view::npos) errors.emplace_back(line);
  });
  service::ServiceOptions options;
  options.learn_all = true;
  std::unique_ptr<service::Service> svc;
  const Status created = service::Service::Create(config, options, &listener, 0.0, &svc);
  ASSERT_TRUE(created.ok()) << created.message();
  listener.set_service(svc.get());
  // The stream's rows as lines: attitude and IMU (the row's interval mean,
  // stamped at the row) before the velocity.
  std::vector<const std::vector<double>*> c;
  for (const char* name : {"qw", "qx", "qy", "qz", "ax", "ay", "az", "wx", "wy", "wz"}) {
    c.push_back(h1.FindExtra(name));
    ASSERT_NE(c.back(), nullptr) << name;
  }
  char line[512];
  std::int64_t number = 0;
  for (std::size_t i = 0; i < h1.size(); ++i) {
    const auto x = [&](int k) { return (*c[k])[i]; };
    std::snprintf(line, sizeof(line), "h1,att,%.17g,%.17g,%.17g,%.17g,%.17g", h1.t_s[i], x(0),
                  x(1), x(2), x(3));
    svc->HandleLine(line, ++number, 0.0);
    std::snprintf(line, sizeof(line), "h1,imu,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g",
                  h1.t_s[i], x(4), x(5), x(6), x(7), x(8), x(9));
    svc->HandleLine(line, ++number, 0.0);
    std::snprintf(line, sizeof(line), "h1,%.17g,%.17g,%.17g,%.17g", h1.t_s[i], h1.vx_mps[i],
                  h1.vy_mps[i], h1.vz_mps[i]);
    svc->HandleLine(line, ++number, 0.0);
  }
  const Status committed = svc->Commit(0);
  ASSERT_TRUE(committed.ok()) << committed.message();
  EXPECT_TRUE(errors.empty()) << errors.front();
  DetectorConfig learned, exact;
  ASSERT_TRUE(LoadDetectorConfig(dir_->File("learned.yaml"), &learned).ok());
  ASSERT_TRUE(LoadDetectorConfig(dir_->File("exact1.yaml"), &exact).ok());
  ASSERT_TRUE(learned.has_imu());
  ExpectWithinBounds(learned.imu, exact.imu);
}

// Runs lostplot with LOSTPLOT_CHUNK_ROWS=`rows` (0 reads whole).
testing::CommandResult RunChunked(const std::string& args, const std::string& rows) {
  ::setenv("LOSTPLOT_CHUNK_ROWS", rows.c_str(), 1);
  auto result = RunLostplot(args);
  ::unsetenv("LOSTPLOT_CHUNK_ROWS");
  return result;
}

// GIVEN flights with the IMU columns and no labels
// WHEN calibrate --stats-out reads them in chunks of 1, 7, 4096 and 65536
// rows (issue 17) and whole
// THEN the statistics (with their IMU block) and standard error (-v) are
// the same bytes; a NaN IMU value in a late row is the whole read's error
// (exit 3, the whole stream's row) and nothing is written; with an IMU
// latency the file is read whole, and -v says so.
TEST_F(ImuStatsCliTest, StatsOutInChunksEqualsTheWholeRead) {
  const std::string out = dir_->File("chunks.stats");
  const std::string inputs = Q(dir_->File("h1.csv")) + " " + Q(dir_->File("h2.csv"));
  const std::string args = "calibrate -v " + inputs + " --stats-out " + Q(out);
  const auto whole = RunChunked(args, "0");
  ASSERT_EQ(whole.exit_code, 0) << whole.err;
  const std::string whole_stats = testing::ReadText(out);
  ASSERT_NE(whole_stats.find("\nimu_"), std::string::npos) << whole_stats.substr(0, 400);
  for (const char* rows : {"1", "7", "4096", "65536"}) {
    std::remove(out.c_str());
    const auto chunked = RunChunked(args, rows);
    EXPECT_EQ(chunked.exit_code, 0) << rows << "\n" << chunked.err;
    EXPECT_EQ(testing::ReadText(out), whole_stats) << "in chunks of " << rows;
    EXPECT_EQ(chunked.err, whole.err) << "in chunks of " << rows;
  }
  // A NaN in the specific force of a late row of the second input (after
  // hundreds of chunks of 1 and 7 rows).
  VelocityStream late;
  ASSERT_TRUE(ReadStreamCsv(dir_->File("h2.csv"), &late).ok());
  const std::size_t bad_row = late.size() - 5;
  for (std::size_t e = 0; e < late.extra_names.size(); ++e) {
    if (late.extra_names[e] == "az") late.extra_columns[e][bad_row] = std::nan("");
  }
  const std::string late_csv = dir_->File("late_nan.csv");
  ASSERT_TRUE(WriteStreamCsv(late_csv, late).ok());
  const std::string bad_args = "calibrate " + Q(dir_->File("h1.csv")) + " " + Q(late_csv) +
                               " --stats-out " + Q(out);
  std::remove(out.c_str());
  const auto bad_whole = RunChunked(bad_args, "0");
  EXPECT_EQ(bad_whole.exit_code, 3) << bad_whole.err;
  EXPECT_NE(bad_whole.err.find("late_nan.csv: row " + std::to_string(bad_row)),
            std::string::npos)
      << bad_whole.err;
  EXPECT_NE(bad_whole.err.find("column az"), std::string::npos) << bad_whole.err;
  EXPECT_FALSE(testing::FileExists(out));
  for (const char* rows : {"1", "7", "4096", "65536"}) {
    const auto bad = RunChunked(bad_args, rows);
    EXPECT_EQ(bad.exit_code, 3) << rows;
    EXPECT_EQ(bad.err, bad_whole.err) << "in chunks of " << rows;
    EXPECT_FALSE(testing::FileExists(out)) << "in chunks of " << rows;
  }
  // An IMU latency: read whole, the same statistics.
  const std::string late_args =
      "calibrate -v --imu-latency 0.01 " + inputs + " --stats-out " + Q(out);
  const auto latency_whole = RunChunked(late_args, "0");
  ASSERT_EQ(latency_whole.exit_code, 0) << latency_whole.err;
  const std::string latency_stats = testing::ReadText(out);
  std::remove(out.c_str());
  const auto latency = RunChunked(late_args, "7");
  ASSERT_EQ(latency.exit_code, 0) << latency.err;
  EXPECT_EQ(testing::ReadText(out), latency_stats);
  EXPECT_NE(latency.err.find("h1.csv: read whole, not in chunks (an IMU latency"),
            std::string::npos)
      << latency.err;
}

}  // namespace
}  // namespace lostplot
