// The evaluation library (lostplot/evaluation/): Evaluate on small
// synthetic streams equals `lostplot evaluate`'s outputs byte for byte, the
// evaluation JSON reads back to the same document and refuses other schema
// versions, and the one detector pass gives the analyzer's window table.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "lostplot/calib/calibrator.h"
#include "lostplot/calib/comparison.h"
#include "lostplot/detector/labels.h"
#include "lostplot/detector/detector_config.h"
#include "lostplot/detector/stream.h"
#include "lostplot/evaluation/cutoff_sweep.h"
#include "lostplot/evaluation/evaluation.h"
#include "lostplot/evaluation/evaluation_json.h"
#include "test_util.h"

namespace lostplot::evaluation {
namespace {

using ::lostplot::testing::ReadText;
using ::lostplot::testing::RunLostplot;

// A 30 s, 100 Hz labelled stream: velocity 1 m/s forward plus white noise
// of `noise_mps`, and from 12 to 18 s (when `faulty`) ten times the noise,
// labelled faulty.
std::string SyntheticCsv(unsigned seed, double noise_mps, bool faulty) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> n(0.0, 1.0);
  std::string csv = "t,vx,vy,vz,label\n";
  char line[160];
  for (int i = 0; i < 3000; ++i) {
    const double t = i / 100.0;
    const bool fault = faulty && t >= 12.0 && t < 18.0;
    const double s = noise_mps * (fault ? 10.0 : 1.0);
    std::snprintf(line, sizeof(line), "%.2f,%.9f,%.9f,%.9f,%d\n", t,
                  1.0 + s * n(rng), s * n(rng), s * n(rng), fault ? 1 : 0);
    csv += line;
  }
  return csv;
}

class EvaluationTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new ::lostplot::testing::TempDir();
    ::lostplot::testing::WriteText(Path("h1.csv"), SyntheticCsv(1, 0.01, false));
    ::lostplot::testing::WriteText(Path("h2.csv"), SyntheticCsv(2, 0.012, false));
    ::lostplot::testing::WriteText(Path("f1.csv"), SyntheticCsv(3, 0.011, true));
    auto r = RunLostplot("calibrate -q " + Path("h1.csv") + " " +
                         Path("h2.csv") + " -o " + Path("config.yaml"));
    ASSERT_EQ(r.exit_code, 0) << r.err;
    r = RunLostplot("calibrate -q " + Path("h1.csv") + " " + Path("h2.csv") +
                    " --cutoff fixed:25 -o " + Path("fixed.yaml"));
    ASSERT_EQ(r.exit_code, 0) << r.err;
  }
  static void TearDownTestSuite() { delete dir_; }
  static std::string Path(const std::string& name) { return dir_->File(name); }

  // A request reading the inputs (and healthy runs) from their files.
  static EvaluationRequest Request(const std::string& config_path,
                                   const std::vector<std::string>& inputs) {
    EvaluationRequest request;
    request.config_name = config_path;
    request.inputs = inputs;
    const StreamLoader read = [](std::size_t, const std::string& path,
                                 std::shared_ptr<const VelocityStream>* out) {
      auto stream = std::make_shared<VelocityStream>();
      const Status s = ReadStreamCsv(path, stream.get());
      *out = stream;
      return s;
    };
    request.load_input = read;
    request.load_healthy = read;
    return request;
  }

  static ::lostplot::testing::TempDir* dir_;
};
::lostplot::testing::TempDir* EvaluationTest::dir_ = nullptr;

TEST_F(EvaluationTest, EntryPointGivesTheCliJsonAndPrCurve) {
  // GIVEN the CLI's outputs for a faulty stream, with a cut-off above fs/2
  const auto r = RunLostplot("evaluate -q " + Path("f1.csv") + " --config " +
                             Path("config.yaml") +
                             " --sweep-cutoff 5,20,60 --json " + Path("m.json") +
                             " --pr-curve " + Path("pr.csv"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  // WHEN the library evaluates the same stream and config
  DetectorConfig config;
  ASSERT_TRUE(LoadDetectorConfig(Path("config.yaml"), &config).ok());
  EvaluationRequest request = Request(Path("config.yaml"), {Path("f1.csv")});
  request.sweep_hz = {5.0, 20.0, 60.0};
  Evaluation e;
  const Status status = Evaluate(request, config, &e);
  ASSERT_TRUE(status.ok()) << status.message();
  // THEN its JSON and PR curve are the CLI's, byte for byte
  EXPECT_EQ(EvaluationJson(e), ReadText(Path("m.json")));
  EXPECT_EQ(PrCurveCsv(e.pr_curve), ReadText(Path("pr.csv")));
  // AND the value says what the windows hold: 6 s of faulty labels are
  // about 60 windows, and the sweep has the three fixed rows and the two
  // label-free rules, the one above fs/2 = 50 Hz not scored
  EXPECT_GT(e.metrics.positives, 50);
  EXPECT_LT(e.metrics.positives, 75);
  EXPECT_GT(e.pr_auc, 0.9);  // Ten times the noise is plain to see.
  ASSERT_EQ(e.sweep.size(), 5u);
  EXPECT_TRUE(e.sweep[0].ok);
  EXPECT_FALSE(e.sweep[2].ok);
  EXPECT_EQ(e.sweep[2].note, "above fs/2");
  EXPECT_EQ(e.sweep[3].rule, "relative");
  EXPECT_EQ(e.sweep[4].rule, "absolute");
  EXPECT_FALSE(e.baselines.has_value());
}

TEST_F(EvaluationTest, BaselinesGiveTheCliJson) {
  // GIVEN the CLI's baselines on inputs without covariance, NIS or IMU columns
  const auto r = RunLostplot("evaluate -q " + Path("f1.csv") + " --config " +
                             Path("config.yaml") + " --baselines --healthy " +
                             Path("h1.csv") + " " + Path("h2.csv") +
                             " --json " + Path("b.json"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  // WHEN the library does the same
  DetectorConfig config;
  ASSERT_TRUE(LoadDetectorConfig(Path("config.yaml"), &config).ok());
  EvaluationRequest request = Request(Path("config.yaml"), {Path("f1.csv")});
  request.baselines = true;
  request.healthy = {Path("h1.csv"), Path("h2.csv")};
  Evaluation e;
  const Status status = Evaluate(request, config, &e);
  ASSERT_TRUE(status.ok()) << status.message();
  // THEN the documents are the same, and the baselines that need columns
  // the streams lack are skipped with a reason naming the first such input
  EXPECT_EQ(EvaluationJson(e), ReadText(Path("b.json")));
  ASSERT_TRUE(e.baselines.has_value());
  const BaselineEvaluation& b = *e.baselines;
  ASSERT_EQ(b.skipped.size(), 2u);
  EXPECT_EQ(b.skipped[0].first, "covariance");
  EXPECT_EQ(b.skipped[1].first, "nis");
  EXPECT_EQ(b.skipped[0].second.find(Path("h1.csv")), 0u) << b.skipped[0].second;
  EXPECT_FALSE(b.imu_on);
  ASSERT_EQ(b.summaries.size(), 2u);  // spectral and jump
  EXPECT_EQ(b.summaries[0].name, "spectral");
  EXPECT_EQ(b.summaries[1].name, "jump");
  EXPECT_EQ(b.summaries[0].pr_auc, e.pr_auc);
}

TEST_F(EvaluationTest, JsonReadsBackToTheSameDocument) {
  // GIVEN evaluate's JSON without and with the baselines
  for (const std::string& extra :
       {std::string(), " --baselines --healthy " + Path("h1.csv")}) {
    const std::string path = Path("round_trip.json");
    const auto r = RunLostplot("evaluate -q " + Path("f1.csv") + " --config " +
                               Path("config.yaml") + extra + " --json " + path);
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const std::string text = ReadText(path);
    // WHEN it is read
    Evaluation e;
    EvaluationPresence present;
    const Status status = ReadEvaluationJson(text, path, &e, &present);
    ASSERT_TRUE(status.ok()) << status.message();
    // THEN writing the value gives the document back
    EXPECT_EQ(EvaluationJson(e), text) << extra;
    EXPECT_TRUE(present.sweep && present.best_f1 && present.events);
    EXPECT_EQ(e.inputs, std::vector<std::string>{Path("f1.csv")});
    EXPECT_EQ(e.sweep.size(), 8u);  // six default fixed cut-offs, two rules
    EXPECT_EQ(e.baselines.has_value(), !extra.empty());
  }
}

TEST(EvaluationJsonTest, RefusesOtherVersionsAndOtherDocuments) {
  const std::string body =
      "\"pr_auc\":0.5,\"windows\":10,\"sweep\":[{\"rule\":\"fixed\","
      "\"cutoff_hz\":4,\"pr_auc\":null,\"note\":\"above fs/2\"}]}\n";
  Evaluation e;
  // Version 1, written or not, reads; missing members read as NaN.
  for (const std::string& text :
       {"{" + body, "{\"evaluation_schema\":1," + body}) {
    const Status status = ReadEvaluationJson(text, "m.json", &e);
    ASSERT_TRUE(status.ok()) << status.message();
    EXPECT_EQ(e.pr_auc, 0.5);
    EXPECT_EQ(e.metrics.windows, 10);
    EXPECT_TRUE(std::isnan(e.metrics.precision));
    ASSERT_EQ(e.sweep.size(), 1u);
    EXPECT_FALSE(e.sweep[0].ok);
    EXPECT_EQ(e.sweep[0].note, "above fs/2");
    EXPECT_EQ(e.sweep[0].cutoff_hz, 4.0);
  }
  // Another version: an input error naming the file and the version.
  Status status =
      ReadEvaluationJson("{\"evaluation_schema\":2," + body, "m.json", &e);
  EXPECT_EQ(status.code(), StatusCode::kInputError);
  EXPECT_NE(status.message().find("m.json: evaluation_schema 2"),
            std::string::npos)
      << status.message();
  EXPECT_NE(status.message().find("reads version 1"), std::string::npos);
  // Not JSON, and JSON that is not an evaluation.
  status = ReadEvaluationJson("{\"pr_auc\": [", "bad.json", &e);
  EXPECT_EQ(status.code(), StatusCode::kInputError);
  EXPECT_NE(status.message().find("bad.json: not a JSON document"),
            std::string::npos)
      << status.message();
  status = ReadEvaluationJson("{\"windows\": 3}\n", "other.json", &e);
  EXPECT_EQ(status.code(), StatusCode::kInputError);
  EXPECT_NE(status.message().find("no pr_auc key"), std::string::npos);
}

TEST_F(EvaluationTest, ReportRefusesAnotherSchemaVersion) {
  // GIVEN evaluate's JSON marked as another schema version
  auto r = RunLostplot("evaluate -q " + Path("f1.csv") + " --config " +
                       Path("config.yaml") + " --json " + Path("v1.json"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::string v1 = ReadText(Path("v1.json"));
  ::lostplot::testing::WriteText(Path("v2.json"),
                                 "{\"evaluation_schema\":2," + v1.substr(1));
  // WHEN the report is asked to read it
  r = RunLostplot("report " + Path("f1.csv") + " --config " +
                  Path("config.yaml") + " --eval " + Path("v2.json") + " -o " +
                  Path("r.html"));
  if (r.exit_code == 6) GTEST_SKIP() << "report front end not built: " << r.err;
  // THEN it stops with an input error naming the file and the version,
  // and writes nothing; version 1 gives the page
  EXPECT_EQ(r.exit_code, 3) << r.err;
  EXPECT_NE(r.err.find(Path("v2.json") + ": evaluation_schema 2"),
            std::string::npos)
      << r.err;
  EXPECT_FALSE(::lostplot::testing::FileExists(Path("r.html")));
  r = RunLostplot("report -q " + Path("f1.csv") + " --config " +
                  Path("config.yaml") + " --eval " + Path("v1.json") + " -o " +
                  Path("r.html"));
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(::lostplot::testing::FileExists(Path("r.html")));
}

TEST_F(EvaluationTest, FixedSweepRowAtTheConfigsCutoffScoresAsTheConfig) {
  // GIVEN a config with a fixed 25 Hz cut-off in every speed bin
  DetectorConfig config;
  ASSERT_TRUE(LoadDetectorConfig(Path("fixed.yaml"), &config).ok());
  for (const SpeedBin& bin : config.bins) ASSERT_EQ(bin.cutoff_hz, 25.0);
  // WHEN the sweep holds 25 Hz
  EvaluationRequest request = Request(Path("fixed.yaml"), {Path("f1.csv")});
  request.sweep_hz = {25.0};
  Evaluation e;
  ASSERT_TRUE(Evaluate(request, config, &e).ok());
  // THEN that row's scores are the detector's: the same PR curve
  ASSERT_TRUE(e.sweep[0].ok);
  EXPECT_EQ(e.sweep[0].score.pr_auc, e.pr_auc);
  EXPECT_EQ(e.sweep[0].score.curve.threshold, e.pr_curve.threshold);
  EXPECT_EQ(e.sweep[0].score.best.f1, e.best_f1.f1);
}

TEST_F(EvaluationTest, OneDetectorPassGivesTheAnalyzersWindowTable) {
  // GIVEN a faulty stream and a config
  DetectorConfig config;
  ASSERT_TRUE(LoadDetectorConfig(Path("config.yaml"), &config).ok());
  VelocityStream stream;
  ASSERT_TRUE(ReadStreamCsv(Path("f1.csv"), &stream).ok());
  // WHEN the detector's pass fills the table, and the analyzer fills another
  const LabelOptions labels;
  calib::ComparisonWindows windows;
  calib::WindowTable one_pass, analyzer;
  ASSERT_TRUE(calib::AppendComparisonWindows(stream, config, labels, 0,
                                             &windows, nullptr, {}, &one_pass)
                  .ok());
  ASSERT_TRUE(calib::AppendWindows(stream, config.ToAnalyzerOptions(), labels,
                                   0, &analyzer)
                  .ok());
  // THEN they are the same, bit for bit, window for window
  ASSERT_GT(one_pass.size(), 250u);
  EXPECT_EQ(one_pass.size(), windows.size());
  EXPECT_EQ(one_pass.bins, analyzer.bins);
  EXPECT_EQ(one_pass.bin_width_hz, analyzer.bin_width_hz);
  EXPECT_EQ(one_pass.sample_rate_hz, analyzer.sample_rate_hz);
  EXPECT_EQ(one_pass.t_end_s, analyzer.t_end_s);
  EXPECT_EQ(one_pass.speed_mps, analyzer.speed_mps);
  EXPECT_EQ(one_pass.total_power_m2_s2, analyzer.total_power_m2_s2);
  EXPECT_EQ(one_pass.label, analyzer.label);
  EXPECT_EQ(one_pass.input, analyzer.input);
  EXPECT_EQ(one_pass.psd, analyzer.psd);
  EXPECT_EQ(one_pass.label, windows.label);
}

}  // namespace
}  // namespace lostplot::evaluation
