// The IMU consistency channel end to end: simulate --imu-columns, then
// evaluate --baselines with the imu, spectral_imu and nis_imu rows; streams
// without the columns keep working and say the channel is off; broken IMU
// columns are input errors naming the file and the column.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>

#include "alloc_counter.h"
#include "lostplot/calib/imu_channel.h"
#include "lostplot/detector/black_box_detector.h"
#include "lostplot/detector/detector_config.h"
#include "lostplot/detector/imu_consistency.h"
#include "lostplot/detector/stream.h"
#include "test_util.h"

namespace lostplot {
namespace {

using testing::RunLostplot;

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
    EXPECT_NEAR(fpr, 0.015, 0.002) << name;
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
  EXPECT_GT(compared, 400);
  // Labels aside (a few truth-faulty windows are left out of calibration),
  // the joint rule flags 1.5 %; the two 1.5 % rules OR-ed flag more.
  EXPECT_NEAR(static_cast<double>(flagged) / windows, 0.015, 0.003)
      << flagged << " of " << windows;
  EXPECT_GT(either, flagged);
}

}  // namespace
}  // namespace lostplot
