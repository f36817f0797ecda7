// `lostplot evaluate --baselines` end to end on the smoke campaign.
#include <gtest/gtest.h>

#include <fstream>
#include <sstream>
#include <string>

#include "lostplot/detector/stream.h"
#include "test_util.h"

namespace lostplot {
namespace {

using testing::RunLostplot;

// Runs the smoke campaign once for all tests of this file.
class BaselinesCliTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new testing::TempDir();
    const auto run = RunLostplot(
        "campaign -q --config '" + std::string(LOSTPLOT_SOURCE_DIR) +
        "/configs/campaigns/smoke.yaml' --jobs 2 -o '" + dir_->File("smoke") + "'");
    ASSERT_EQ(run.exit_code, 0) << run.err;
    // index.csv: run,scenario,fault,seed,file,healthy,...
    std::ifstream index(dir_->File("smoke/index.csv"));
    std::string line;
    std::getline(index, line);
    while (std::getline(index, line)) {
      std::vector<std::string> f;
      std::stringstream ss(line);
      std::string field;
      while (std::getline(ss, field, ',')) f.push_back(field);
      const std::string path = "'" + dir_->File("smoke/" + f[4]) + "'";
      (f[5] == "1" ? healthy_ : faulty_) += " " + path;
    }
    const auto cal = RunLostplot("calibrate -q" + healthy_ + " -o '" +
                                 dir_->File("config.yaml") + "'");
    ASSERT_EQ(cal.exit_code, 0) << cal.err;
  }
  static void TearDownTestSuite() { delete dir_; }

  static testing::TempDir* dir_;
  static std::string healthy_, faulty_;
};
testing::TempDir* BaselinesCliTest::dir_ = nullptr;
std::string BaselinesCliTest::healthy_, BaselinesCliTest::faulty_;

TEST_F(BaselinesCliTest, ScoresEveryBaselineAndBreaksDownByFault) {
  const std::string json = dir_->File("metrics.json");
  const auto result = RunLostplot("evaluate" + faulty_ + " --config '" +
                                  dir_->File("config.yaml") +
                                  "' --baselines --json '" + json + "'");
  ASSERT_EQ(result.exit_code, 0) << result.err;
  const std::string text = testing::ReadText(json);
  for (const char* name : {"\"spectral\"", "\"covariance\"", "\"nis\"",
                           "\"jump\"", "\"spectral_or_nis\""}) {
    EXPECT_NE(text.find(std::string("\"name\":") + name), std::string::npos)
        << name << " missing from " << text.substr(text.find("baselines"));
  }
  EXPECT_NE(text.find("\"baselines_skipped\":[]"), std::string::npos);
  // The smoke campaign's faults that produce faulty windows.
  for (const char* fault : {"\"fault\":\"imu_vibration\"", "\"fault\":\"drift\""}) {
    EXPECT_NE(text.find(fault), std::string::npos) << fault;
  }
  EXPECT_NE(text.find("\"by_fault\":[{"), std::string::npos);
  EXPECT_NE(result.out.find("by fault: window recall / median event latency"),
            std::string::npos)
      << result.out;
  EXPECT_NE(result.out.find("spectral_or_nis"), std::string::npos);
}

// The raw text of the value of the first `"key":` at or after `from` in
// `json`: a number up to the next ',' or '}', or a flat object; "" when
// there is none.
std::string ValueAfter(const std::string& json, const std::string& key,
                       std::size_t from) {
  const std::string quoted = "\"" + key + "\":";
  const std::size_t at = json.find(quoted, from);
  if (at == std::string::npos) return "";
  const std::size_t begin = at + quoted.size();
  const std::size_t end = json[begin] == '{' ? json.find('}', begin) + 1
                                             : json.find_first_of(",}", begin);
  return json.substr(begin, end - begin);
}

TEST_F(BaselinesCliTest, TheSpectralRowIsTheConfigsOwnEvaluation) {
  // GIVEN the faulty smoke runs and a config calibrated on the healthy ones;
  // WHEN they are evaluated with the baselines beside,
  const auto result = RunLostplot("evaluate -q" + faulty_ + " --config '" +
                                  dir_->File("config.yaml") +
                                  "' --baselines --json -");
  ASSERT_EQ(result.exit_code, 0) << result.err;
  const std::string& json = result.out;
  const std::size_t spectral = json.find("\"name\":\"spectral\"");
  ASSERT_NE(spectral, std::string::npos) << json;
  // THEN the spectral detector's row (windows labelled by the comparison)
  // has the metrics and events of the config's own evaluation (windows
  // labelled by the analysis table): the same windows, labels and flags.
  for (const char* key : {"precision", "recall", "f1", "false_positive_rate",
                          "pr_auc", "events"}) {
    const std::string own = ValueAfter(json, key, 0);
    EXPECT_FALSE(own.empty()) << key << " missing from " << json;
    EXPECT_EQ(ValueAfter(json, key, spectral), own) << key;
  }
  EXPECT_NE(ValueAfter(json, "events", 0).find("\"count\":"),
            std::string::npos);
}

TEST_F(BaselinesCliTest, InputsWithoutCovarianceOrNisSkipThoseBaselines) {
  // A labelled stream with only t, v and label, as a real log would give.
  std::string first = faulty_.substr(2);
  first = first.substr(0, first.find('\''));
  VelocityStream stream;
  ASSERT_TRUE(ReadStreamCsv(first, &stream).ok());
  stream.extra_names.clear();
  stream.extra_columns.clear();
  stream.vx_true_mps.clear();
  stream.vy_true_mps.clear();
  stream.vz_true_mps.clear();
  const std::string bare = dir_->File("bare.csv");
  ASSERT_TRUE(WriteStreamCsv(bare, stream).ok());
  const auto result = RunLostplot("evaluate '" + bare + "' --config '" +
                                  dir_->File("config.yaml") +
                                  "' --baselines --json -");
  ASSERT_EQ(result.exit_code, 0) << result.err;
  EXPECT_NE(result.out.find("\"name\":\"covariance\",\"reason\":\"" + bare +
                            " has no var_vx,var_vy,var_vz column\""),
            std::string::npos)
      << result.out;
  EXPECT_NE(result.out.find("\"name\":\"nis\",\"reason\""), std::string::npos);
  EXPECT_NE(result.out.find("\"name\":\"jump\",\"threshold\""), std::string::npos);
  EXPECT_NE(result.err.find("skipped covariance: " + bare), std::string::npos)
      << result.err;
}

TEST_F(BaselinesCliTest, ListOptionsBeforeTheInputsLeaveTheInputsAlone) {
  const auto result = RunLostplot("evaluate --sweep-cutoff 10,25" + faulty_ +
                                  " --config '" + dir_->File("config.yaml") +
                                  "' --json -");
  ASSERT_EQ(result.exit_code, 0) << result.err;
  EXPECT_NE(result.out.find("\"rule\":\"fixed\",\"cutoff_hz\":25"),
            std::string::npos)
      << result.out;
  EXPECT_EQ(result.out.find("\"cutoff_hz\":4,"), std::string::npos);
}

TEST_F(BaselinesCliTest, NeedsHealthyRunsWhenTheConfigsAreGone) {
  testing::TempDir elsewhere;
  const std::string config = elsewhere.File("c.yaml");
  testing::WriteText(config, testing::ReadText(dir_->File("config.yaml")));
  // --healthy given explicitly works whatever the provenance says.
  auto result = RunLostplot("evaluate" + faulty_ + " --config '" + config +
                            "' --baselines -q --healthy" + healthy_);
  EXPECT_EQ(result.exit_code, 0) << result.err;
  result = RunLostplot("evaluate" + faulty_ + " --config '" + config +
                       "' --baselines -q --healthy '" +
                       elsewhere.File("none.csv") + "'");
  EXPECT_EQ(result.exit_code, 3);
  EXPECT_NE(result.err.find("none.csv"), std::string::npos);
}

}  // namespace
}  // namespace lostplot
