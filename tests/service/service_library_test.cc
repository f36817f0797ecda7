// The service library: input lines, the service config, hysteresis, the
// mergeable calibration statistics against the calibrator, the
// no-allocation sample path and the lossless config switch.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "alloc_counter.h"
#include "lostplot/calib/calibration_stats.h"
#include "lostplot/calib/calibrator.h"
#include "lostplot/detector/detector.h"
#include "lostplot/base/number_format.h"
#include "lostplot/service/input_line.h"
#include "lostplot/service/json_lines.h"
#include "lostplot/service/service.h"
#include "lostplot/service/service_config.h"
#include "synthetic_streams.h"
#include "test_util.h"

namespace lostplot::service {
namespace {

using lostplot::testing::MakeSyntheticStream;
using lostplot::testing::SyntheticSpec;
using lostplot::testing::TempDir;

TEST(InputLineTest, ParsesCsvAndJsonSamples) {
  InputLine line;
  const char* error = nullptr;
  ASSERT_TRUE(ParseInputLine("dlio, 1.5,0.1,-0.2,3e-1", InputFormat::kAuto, &line, &error));
  EXPECT_EQ(line.kind, InputLine::Kind::kSample);
  EXPECT_EQ(line.estimator, "dlio");
  EXPECT_DOUBLE_EQ(line.t_s, 1.5);
  EXPECT_DOUBLE_EQ(line.v_body_mps[2], 0.3);
  ASSERT_TRUE(ParseInputLine(R"({"estimator":"rio","t":2,"vx":1,"vy":2,"vz":-3,"seq":7})",
                             InputFormat::kAuto, &line, &error));
  EXPECT_EQ(line.kind, InputLine::Kind::kSample);
  EXPECT_EQ(line.estimator, "rio");
  EXPECT_DOUBLE_EQ(line.v_body_mps[1], 2.0);
  ASSERT_TRUE(ParseInputLine("# comment", InputFormat::kAuto, &line, &error));
  EXPECT_EQ(line.kind, InputLine::Kind::kSkip);
}

// A velocity NaN or infinite parses (the service gives it an "invalid"
// decision); the time must be finite.
TEST(InputLineTest, NonFiniteVelocityIsAValue) {
  InputLine line;
  const char* error = nullptr;
  ASSERT_TRUE(ParseInputLine("dlio,1,nan,0,0", InputFormat::kAuto, &line, &error));
  EXPECT_TRUE(std::isnan(line.v_body_mps[0]));
  ASSERT_TRUE(ParseInputLine("dlio,1,0,-inf,1e400", InputFormat::kAuto, &line, &error));
  EXPECT_EQ(line.v_body_mps[1], -INFINITY);
  EXPECT_EQ(line.v_body_mps[2], INFINITY);
  ASSERT_TRUE(ParseInputLine(R"({"estimator":"a","t":2,"vx":null,"vy":NaN,"vz":-Infinity})",
                             InputFormat::kAuto, &line, &error))
      << error;
  EXPECT_TRUE(std::isnan(line.v_body_mps[0]));
  EXPECT_TRUE(std::isnan(line.v_body_mps[1]));
  EXPECT_EQ(line.v_body_mps[2], -INFINITY);
}

TEST(InputLineTest, ParsesCommands) {
  InputLine line;
  const char* error = nullptr;
  ASSERT_TRUE(ParseInputLine("!healthy,dlio,on", InputFormat::kAuto, &line, &error));
  EXPECT_EQ(line.kind, InputLine::Kind::kCommand);
  EXPECT_EQ(line.verb, CommandVerb::kHealthy);
  EXPECT_TRUE(line.value);
  ASSERT_TRUE(ParseInputLine(R"({"cmd":"reload","estimator":"a","path":"x.yaml"})",
                             InputFormat::kAuto, &line, &error));
  EXPECT_EQ(line.verb, CommandVerb::kReload);
  EXPECT_EQ(line.path, "x.yaml");
  ASSERT_TRUE(ParseInputLine("!status", InputFormat::kCsv, &line, &error));
  EXPECT_EQ(line.verb, CommandVerb::kStatus);
  ASSERT_TRUE(ParseInputLine("!flight,*", InputFormat::kCsv, &line, &error));
  EXPECT_EQ(line.verb, CommandVerb::kFlight);
  EXPECT_EQ(line.estimator, "*");
  ASSERT_TRUE(ParseInputLine(R"({"cmd":"flight","estimator":"a"})", InputFormat::kAuto, &line,
                             &error));
  EXPECT_EQ(line.verb, CommandVerb::kFlight);
  EXPECT_FALSE(ParseInputLine("!flight", InputFormat::kCsv, &line, &error));
}

TEST(InputLineTest, RejectsMalformedLinesWithAMessage) {
  const char* bad[] = {
      "dlio,1,2,3",                      // too few fields
      "dlio,nan,0,0,0",                  // non-finite time
      "dlio,1,1e-400,0,0",               // velocity below a double's range
      "{\"estimator\":\"a\",\"t\":null,\"vx\":0,\"vy\":0,\"vz\":0}",  // null time
      "dlio,x,0,0,0",                    // not a number
      "!healthy,dlio,maybe",             // bad value
      "!fly,dlio",                       // unknown verb
      "!status,extra",                   // arguments to status
      "{\"estimator\":\"a\",\"t\":1}",   // missing velocity
      "{\"estimator\":{\"x\":1}}",       // nested
      "{\"cmd\":\"healthy\",\"estimator\":\"a\"}",  // missing value
      "{\"estimator\":\"a\"",            // unterminated
  };
  for (const char* text : bad) {
    InputLine line;
    const char* error = nullptr;
    EXPECT_FALSE(ParseInputLine(text, InputFormat::kAuto, &line, &error)) << text;
    ASSERT_NE(error, nullptr) << text;
    EXPECT_GT(std::string(error).size(), 5u);
  }
  InputLine line;
  const char* error = nullptr;
  EXPECT_FALSE(ParseInputLine("{\"cmd\":\"status\"}", InputFormat::kCsv, &line, &error));
  EXPECT_FALSE(ParseInputLine("a,1,0,0,0", InputFormat::kJson, &line, &error));
}

TEST(ServiceConfigTest, ExampleLoadsAndUnknownKeysAreErrors) {
  ServiceConfig config;
  const Status ok = LoadServiceConfig(
      std::string(LOSTPLOT_SOURCE_DIR) + "/configs/service/example.yaml", &config);
  ASSERT_TRUE(ok.ok()) << ok.message();
  EXPECT_EQ(config.estimators.size(), 3u);
  EXPECT_EQ(config.input.source, InputSource::kUdp);

  const std::string base =
      "schema_version: 1\nestimators:\n  - name: a\n    config: a.yaml\n";
  ASSERT_TRUE(ParseServiceConfig(base, "s.yaml", "", &config).ok());
  Status s = ParseServiceConfig(base + "    colour: red\n", "s.yaml", "", &config);
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("estimators[0].colour"), std::string::npos) << s.message();
  EXPECT_NE(s.message().find("line 5"), std::string::npos) << s.message();
  s = ParseServiceConfig("schema_version: 2\n" + base.substr(18), "s.yaml", "", &config);
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("schema_version"), std::string::npos);
  s = ParseServiceConfig(base + "  - name: a\n    config: b.yaml\n", "s.yaml", "", &config);
  EXPECT_NE(s.message().find("duplicate"), std::string::npos) << s.message();
  s = ParseServiceConfig(base + "input:\n  udp_port: 70000\n", "s.yaml", "", &config);
  EXPECT_NE(s.message().find("input.udp_port"), std::string::npos) << s.message();
  ASSERT_TRUE(ParseServiceConfig(base, "s.yaml", "/base", &config).ok());
  EXPECT_EQ(config.estimators[0].config_path, "/base/a.yaml");
  // The learn block's flights and threshold rule.
  EXPECT_EQ(config.estimators[0].learn.threshold_pooling, ThresholdPooling::kNextFlight);
  EXPECT_EQ(config.estimators[0].learn.max_flights, 100);
  ASSERT_TRUE(ParseServiceConfig(base + "    learn: {threshold_pooling: windows, max_flights: 7}\n",
                                 "s.yaml", "", &config).ok());
  EXPECT_EQ(config.estimators[0].learn.threshold_pooling, ThresholdPooling::kWindows);
  EXPECT_EQ(config.estimators[0].learn.max_flights, 7);
  s = ParseServiceConfig(base + "    learn: {threshold_pooling: median}\n", "s.yaml", "", &config);
  EXPECT_NE(s.message().find("estimators[0].learn.threshold_pooling"), std::string::npos)
      << s.message();
  s = ParseServiceConfig(base + "    learn: {max_flights: 0}\n", "s.yaml", "", &config);
  EXPECT_NE(s.message().find("estimators[0].learn.max_flights"), std::string::npos)
      << s.message();
}

TEST(HealthTrackerTest, HysteresisAndStale) {
  HysteresisSpec spec;
  spec.degrade_after = 3;
  spec.recover_after = 2;
  HealthTracker h(spec);
  EXPECT_FALSE(h.OnDecision(true, true));
  EXPECT_FALSE(h.OnDecision(false, false));  // unscored: neither counts nor resets
  EXPECT_FALSE(h.OnDecision(true, true));
  EXPECT_TRUE(h.OnDecision(true, true));
  EXPECT_EQ(h.health(), Health::kDegraded);
  EXPECT_FALSE(h.OnDecision(true, false));
  EXPECT_FALSE(h.OnDecision(true, true));   // a flag breaks the clear run
  EXPECT_FALSE(h.OnDecision(true, false));
  EXPECT_TRUE(h.OnDecision(true, false));
  EXPECT_EQ(h.health(), Health::kHealthy);
  EXPECT_TRUE(h.SetStale(true));
  EXPECT_EQ(h.health(), Health::kStale);
  EXPECT_TRUE(h.SetStale(false));
  EXPECT_EQ(h.health(), Health::kHealthy);
}

// Healthy streams at `rate_hz` and the calibrator's config for them.
struct Calibrated {
  std::vector<VelocityStream> streams;
  DetectorConfig config;
};

Calibrated CalibrateStreams(double rate_hz, int count, double duration_s) {
  Calibrated c;
  for (int i = 0; i < count; ++i) {
    SyntheticSpec spec;
    spec.rate_hz = rate_hz;
    spec.duration_s = duration_s;
    spec.seed = 10 + i;
    c.streams.push_back(MakeSyntheticStream(spec));
  }
  std::vector<calib::CalibrationInput> inputs;
  for (const VelocityStream& s : c.streams) inputs.push_back({&s, "s", ""});
  calib::CalibratorOptions options;
  calib::CalibrationSummary summary;
  const Status status = calib::Calibrate(inputs, options, &c.config, &summary);
  EXPECT_TRUE(status.ok()) << status.message();
  return c;
}

std::unique_ptr<calib::CalibrationStats> StatsOf(const std::vector<const VelocityStream*>& streams,
                                                 const DetectorConfig& config) {
  const AnalyzerOptions analyzer = config.ToAnalyzerOptions();
  std::unique_ptr<calib::CalibrationStats> stats;
  EXPECT_TRUE(calib::CalibrationStats::Create(
                  calib::StatsGeometry::For(analyzer, config.bin_width_mps, 50), &stats)
                  .ok());
  for (const VelocityStream* s : streams) {
    stats->BeginFlight();  // Each stream one flight, as calibrate's inputs.
    StreamAnalysis analysis;
    EXPECT_TRUE(AnalyzeStream(*s, analyzer, true, &analysis).ok());
    for (std::size_t w = 0; w < analysis.windows.size(); ++w) {
      stats->AddWindow(analysis.windows[w].speed_mps, analysis.Psd(w), analysis.bins);
    }
  }
  return stats;
}

// Calibrate on `streams` (each one input) and the statistics of the same
// streams (each one flight): the same table and cut-offs (the detectable
// rule reads its tail statistics at the histogram's grid in both), every
// threshold within the error bound. Prints the figures under `what`.
void ExpectStatsMatchCalibrate(const std::vector<VelocityStream>& streams,
                               const calib::CalibratorOptions& options, const std::string& what) {
  std::vector<calib::CalibrationInput> inputs;
  for (const VelocityStream& s : streams) inputs.push_back({&s, "s", ""});
  DetectorConfig exact;
  calib::CalibrationSummary exact_summary;
  Status status = calib::Calibrate(inputs, options, &exact, &exact_summary);
  ASSERT_TRUE(status.ok()) << status.message();
  std::vector<const VelocityStream*> pointers;
  for (const VelocityStream& s : streams) pointers.push_back(&s);
  auto stats = StatsOf(pointers, exact);
  DetectorConfig learned;
  calib::StatsConfigSummary summary;
  status = stats->ToConfig(options, &learned, &summary);
  ASSERT_TRUE(status.ok()) << status.message();
  EXPECT_EQ(summary.out_of_range_quantiles, 0);
  EXPECT_EQ(summary.marginal_cutoff_bins, 0);
  EXPECT_EQ(learned.threshold_pooling, exact.threshold_pooling);
  EXPECT_EQ(learned.pooling_flights, exact.pooling_flights);
  EXPECT_EQ(summary.detectable.bin, exact_summary.detectable.bin);
  EXPECT_EQ(summary.flights, exact_summary.detectable_flights);
  ASSERT_EQ(learned.bins.size(), exact.bins.size());
  const double bound = summary.relative_error_bound;
  EXPECT_NEAR(bound, std::pow(10.0, 0.005) - 1.0, 1e-12);
  // One bound for every threshold, the pooling factor's included: calibrate
  // computes F from the same grid-spread values as the statistics.
  EXPECT_EQ(summary.threshold_error_bound, bound);
  double worst = 0.0;
  for (std::size_t b = 0; b < learned.bins.size(); ++b) {
    EXPECT_EQ(learned.bins[b].healthy_windows, exact.bins[b].healthy_windows) << b;
    EXPECT_EQ(learned.bins[b].cutoff_hz, exact.bins[b].cutoff_hz) << "bin " << b;
    EXPECT_EQ(learned.bins[b].extrapolated, exact.bins[b].extrapolated) << b;
    const double diff = learned.BinThreshold(static_cast<int>(b)) /
                            exact.BinThreshold(static_cast<int>(b)) - 1.0;
    EXPECT_LE(std::fabs(diff), summary.threshold_error_bound) << "bin " << b;
    worst = std::max(worst, std::fabs(diff));
  }
  std::printf("[ stats ] %s: cut-off %g Hz (calibrate %g Hz, runner-up regret %.4f), threshold "
              "%.6g vs %.6g (largest relative difference %.3g, bound %.3g), pooling %s over %lld "
              "flights (factor %.5g vs %.5g)\n",
              what.c_str(), learned.bins[0].cutoff_hz, exact.bins[0].cutoff_hz,
              exact_summary.detectable.runner_up_regret, learned.threshold_m2_s2,
              exact.threshold_m2_s2, worst, summary.threshold_error_bound,
              ThresholdPoolingName(learned.threshold_pooling),
              static_cast<long long>(learned.pooling_flights), learned.flight_factor,
              exact.flight_factor);
}

// The flat d(f) curves of a white floor (the 200 Hz case chose 14 Hz from the
// histograms against calibrate's 12 Hz before the rule read both at the
// histogram's grid).
TEST(CalibrationStatsTest, MatchesTheCalibratorWithinTheBound) {
  for (double rate_hz : {30.0, 100.0, 200.0}) {
    SCOPED_TRACE("rate " + FormatNumber(rate_hz));
    const Calibrated c = CalibrateStreams(rate_hz, 2, 90.0);
    calib::CalibratorOptions options;
    ExpectStatsMatchCalibrate(c.streams, options, FormatNumber(rate_hz) + " Hz, 2 flights");
  }
}

// Random healthy flights (rate, count, length, noise floor and motion drawn
// from a seeded generator): the same cut-off as calibrate, every time.
TEST(CalibrationStatsTest, RandomFlightsGiveCalibratesCutoff) {
  std::mt19937 rng(2101);
  const double rates[] = {30.0, 50.0, 100.0, 200.0};
  for (int trial = 0; trial < 16; ++trial) {
    const double rate_hz = rates[std::uniform_int_distribution<int>(0, 3)(rng)];
    const int count = std::uniform_int_distribution<int>(2, 4)(rng);
    std::vector<VelocityStream> streams;
    for (int i = 0; i < count; ++i) {
      SyntheticSpec spec;
      spec.rate_hz = rate_hz;
      spec.duration_s = std::uniform_real_distribution<double>(40.0, 120.0)(rng);
      spec.noise_mps = std::uniform_real_distribution<double>(0.004, 0.03)(rng);
      spec.seed = static_cast<unsigned>(rng() % 100000);
      streams.push_back(MakeSyntheticStream(spec));
    }
    SCOPED_TRACE("trial " + std::to_string(trial));
    calib::CalibratorOptions options;
    ExpectStatsMatchCalibrate(streams, options,
                              "random " + std::to_string(trial) + ": " + FormatNumber(rate_hz) +
                                  " Hz, " + std::to_string(count) + " flights");
  }
}

// The next-flight threshold from the statistics (a fixed cut-off, so that
// the cut-off is the same): within the bound of the exact calibrate's.
TEST(CalibrationStatsTest, NextFlightThresholdMatchesTheCalibratorWithinTheBound) {
  for (double rate_hz : {30.0, 100.0, 200.0}) {
    SCOPED_TRACE("rate " + FormatNumber(rate_hz));
    const Calibrated base = CalibrateStreams(rate_hz, 3, 90.0);
    calib::CalibratorOptions options;
    options.cutoff.rule = CutoffRule::kFixed;
    options.cutoff.fixed_hz = rate_hz / 4.0;
    std::vector<calib::CalibrationInput> inputs;
    for (const VelocityStream& s : base.streams) inputs.push_back({&s, "s", ""});
    DetectorConfig exact;
    calib::CalibrationSummary exact_summary;
    ASSERT_TRUE(calib::Calibrate(inputs, options, &exact, &exact_summary).ok());
    auto stats = StatsOf({&base.streams[0], &base.streams[1], &base.streams[2]}, exact);
    DetectorConfig learned;
    calib::StatsConfigSummary summary;
    ASSERT_TRUE(stats->ToConfig(options, &learned, &summary).ok());
    EXPECT_EQ(exact.threshold_pooling, ThresholdPooling::kNextFlight);
    EXPECT_EQ(learned.threshold_pooling, ThresholdPooling::kNextFlight);
    EXPECT_EQ(learned.pooling_flights, 3);
    EXPECT_TRUE(summary.pooling_note.empty()) << summary.pooling_note;
    const double bound = summary.relative_error_bound;
    for (std::size_t b = 0; b < learned.bins.size(); ++b) {
      EXPECT_EQ(learned.bins[b].cutoff_hz, exact.bins[b].cutoff_hz);
      EXPECT_LE(std::fabs(learned.BinThreshold(static_cast<int>(b)) /
                              exact.BinThreshold(static_cast<int>(b)) - 1.0),
                bound)
          << "bin " << b << ": " << learned.BinThreshold(static_cast<int>(b)) << " vs "
          << exact.BinThreshold(static_cast<int>(b));
    }
    std::printf("[ stats ] %g Hz next-flight: threshold %.6g vs calibrate %.6g (factor %.4g vs %.4g)\n",
                rate_hz, learned.threshold_m2_s2, exact.threshold_m2_s2, learned.flight_factor,
                exact.flight_factor);
  }
}

TEST(CalibrationStatsTest, MergeIsExactAndTextRoundTrips) {
  const Calibrated c = CalibrateStreams(100.0, 2, 40.0);
  auto a = StatsOf({&c.streams[0]}, c.config);
  auto b = StatsOf({&c.streams[1]}, c.config);
  auto both = StatsOf({&c.streams[0], &c.streams[1]}, c.config);
  ASSERT_TRUE(a->Merge(*b).ok());
  EXPECT_EQ(a->Format(), both->Format());
  EXPECT_EQ(a->windows(), both->windows());
  std::unique_ptr<calib::CalibrationStats> parsed;
  const Status status = calib::CalibrationStats::Parse(a->Format(), "a.stats", &parsed);
  ASSERT_TRUE(status.ok()) << status.message();
  EXPECT_EQ(parsed->Format(), a->Format());
  // Another geometry does not merge.
  calib::StatsGeometry g = a->geometry();
  g.bins_per_decade = 50;
  std::unique_ptr<calib::CalibrationStats> other;
  ASSERT_TRUE(calib::CalibrationStats::Create(g, &other).ok());
  EXPECT_FALSE(a->Merge(*other).ok());
  // A truncated file is refused.
  std::string text = a->Format();
  text.resize(text.size() / 2);
  EXPECT_FALSE(calib::CalibrationStats::Parse(text, "cut.stats", &parsed).ok());
}

// Finished flights keep only their populated bucket range per f_k; the
// text writes only non-empty buckets. Sizes per flight, in memory and as
// text; schema 1 (no flights) still reads, another version is refused
// naming it.
TEST(CalibrationStatsTest, PerFlightHistogramsAreCompactAndOldTextReads) {
  const Calibrated c = CalibrateStreams(100.0, 3, 90.0);
  auto stats = StatsOf({&c.streams[0], &c.streams[1], &c.streams[2]}, c.config);
  ASSERT_EQ(stats->flights(), 3);
  const calib::StatsGeometry& g = stats->geometry();
  const std::size_t dense = static_cast<std::size_t>(g.psd_bins) * g.Buckets() * 4;
  // Two finished flights compact, the open one dense.
  const std::size_t compact = (stats->FlightCountBytes() - dense) / 2;
  EXPECT_LT(compact, dense / 3) << compact << " vs " << dense;
  const std::string text = stats->Format();
  std::size_t flight_text = 0;
  std::istringstream lines(text);
  std::string line;
  std::string without_flights;
  while (std::getline(lines, line)) {
    if (line.rfind("flight ", 0) == 0 || line.rfind("fcell ", 0) == 0) {
      flight_text += line.size() + 1;
    } else {
      without_flights += line + "\n";
    }
  }
  std::printf("[ stats ] per flight at 100 Hz (%d PSD bins, %d buckets, ~890 windows): %zu bytes "
              "dense in memory, %zu compact, %zu bytes of text\n",
              g.psd_bins, g.Buckets(), dense, compact, flight_text / 3);
  EXPECT_LT(flight_text / 3, dense / 4);
  // Schema 1: no per-flight histograms.
  const std::string version_line = "lostplot_calibration_stats " +
                                   std::to_string(calib::kCalibrationStatsSchemaVersion);
  std::string v1 = without_flights;
  v1.replace(v1.find(version_line), version_line.size(), "lostplot_calibration_stats 1");
  std::unique_ptr<calib::CalibrationStats> parsed;
  Status status = calib::CalibrationStats::Parse(v1, "v1.stats", &parsed);
  ASSERT_TRUE(status.ok()) << status.message();
  EXPECT_EQ(parsed->flights(), 0);
  EXPECT_EQ(parsed->windows(), stats->windows());
  std::string v9 = text;
  v9.replace(v9.find(version_line), version_line.size(), "lostplot_calibration_stats 9");
  status = calib::CalibrationStats::Parse(v9, "v9.stats", &parsed);
  ASSERT_FALSE(status.ok());
  EXPECT_NE(status.message().find("v9.stats: line 4: unsupported statistics version 9"),
            std::string::npos) << status.message();
  // Parsed text gives the same config as the statistics it came from.
  ASSERT_TRUE(calib::CalibrationStats::Parse(text, "all.stats", &parsed).ok());
  EXPECT_EQ(parsed->Format(), text);
  calib::CalibratorOptions options;
  DetectorConfig a, b;
  ASSERT_TRUE(stats->ToConfig(options, &a, nullptr).ok());
  ASSERT_TRUE(parsed->ToConfig(options, &b, nullptr).ok());
  EXPECT_EQ(a.threshold_m2_s2, b.threshold_m2_s2);
  EXPECT_EQ(a.bins[0].cutoff_hz, b.bins[0].cutoff_hz);
}

// Records decisions and config switches.
class Recorder : public ServiceListener {
 public:
  void OnDecision(int, const Decision& d, Health) override { decisions.push_back(d); }
  void OnHealthChange(int, double, Health, Health) override { ++changes; }
  void OnError(const ServiceError& e) override { errors.push_back(e.message); }
  void OnConfig(int, const std::string&, const std::string& reason, double t) override {
    if (reason != "start") switch_t.push_back(t);
  }
  void OnLearning(int, bool, std::int64_t) override {}
  void OnCommit(int, const std::string&, const std::string&, const calib::StatsConfigSummary& s,
                const DetectorConfig& c) override {
    committed = c;
    summary = s;
  }
  void OnStatus(const ServiceStatus&) override {}
  std::vector<Decision> decisions;
  std::vector<std::string> errors;
  std::vector<double> switch_t;
  DetectorConfig committed;
  calib::StatsConfigSummary summary;
  int changes = 0;
};

ServiceConfig OneEstimator(const TempDir& dir, const DetectorConfig& config) {
  EXPECT_TRUE(SaveDetectorConfig(dir.File("a.yaml"), config).ok());
  ServiceConfig sc;
  EstimatorSpec e;
  e.name = "a";
  e.config_path = dir.File("a.yaml");
  e.learned_config_path = dir.File("a.learned.yaml");
  e.stale_timeout_s = 1000.0;
  e.learn.enabled = true;
  e.learn.stats_path = dir.File("a.stats");
  sc.estimators.push_back(e);
  return sc;
}

TEST(ServiceTest, CommitSwitchesWithoutLosingASample) {
  const Calibrated c = CalibrateStreams(100.0, 1, 60.0);
  SyntheticSpec spec;
  spec.rate_hz = 100.0;
  spec.duration_s = 90.0;
  spec.seed = 77;
  const VelocityStream s = MakeSyntheticStream(spec);
  TempDir dir;
  Recorder recorder;
  std::unique_ptr<Service> service;
  ASSERT_TRUE(Service::Create(OneEstimator(dir, c.config), {}, &recorder, 0.0, &service).ok());
  ASSERT_TRUE(service->SetHealthy(0, true).ok());
  const std::size_t commit_at = 6003;  // not on a hop boundary
  std::size_t decisions_before = 0;
  for (std::size_t i = 0; i < s.size(); ++i) {
    const double v[3] = {s.vx_mps[i], s.vy_mps[i], s.vz_mps[i]};
    ASSERT_TRUE(service->PushSample(0, s.t_s[i], v, 0.0));
    if (i == commit_at) {
      decisions_before = recorder.decisions.size();
      const Status status = service->Commit(0);
      ASSERT_TRUE(status.ok()) << status.message();
    }
  }
  ASSERT_EQ(recorder.switch_t.size(), 1u);
  EXPECT_EQ(recorder.switch_t[0], s.t_s[commit_at]);
  // A detector with the committed config from the start gives the same
  // decisions after the switch, window for window.
  DetectorConfig written;
  ASSERT_TRUE(LoadDetectorConfig(dir.File("a.learned.yaml"), &written).ok());
  EXPECT_EQ(written.threshold_m2_s2, recorder.committed.threshold_m2_s2);
  std::unique_ptr<Detector> reference;
  ASSERT_TRUE(Detector::Create(written, &reference).ok());
  std::vector<Decision> expected;
  for (std::size_t i = 0; i < s.size(); ++i) {
    if (reference->Push(s.t_s[i], s.vx_mps[i], s.vy_mps[i], s.vz_mps[i]) ==
            Detector::PushResult::kDecision &&
        s.t_s[i] > s.t_s[commit_at]) {
      expected.push_back(reference->decision());
    }
  }
  const std::vector<Decision> after(recorder.decisions.begin() + decisions_before,
                                    recorder.decisions.end());
  ASSERT_EQ(after.size(), expected.size());
  ASSERT_FALSE(after.empty());
  for (std::size_t i = 0; i < after.size(); ++i) {
    EXPECT_EQ(after[i].t_end_s, expected[i].t_end_s) << i;
    // The replayed window's segments are transformed in other pairs (two
    // real segments per complex FFT), so the first scores may differ in the
    // last bits.
    EXPECT_NEAR(after[i].score_m2_s2, expected[i].score_m2_s2,
                1e-12 * expected[i].score_m2_s2) << i;
    EXPECT_EQ(after[i].flagged, expected[i].flagged) << i;
    EXPECT_EQ(after[i].status, expected[i].status) << i;
  }
  // Hop spacing across the switch: no window lost.
  const double hop = recorder.decisions[decisions_before].t_end_s -
                     recorder.decisions[decisions_before - 1].t_end_s;
  EXPECT_NEAR(hop, 0.1, 1e-9);
  EXPECT_TRUE(recorder.errors.empty());
}

// A flight for the service: `!healthy,on` starts one, and so does
// `!flight` while learning. After three flights learned (two segments, the
// second split by a flight mark) `!commit` gives calibrate's config on the
// three flights as three inputs: the same cut-off, the next-flight threshold
// over three flights within the bound. learn.max_flights bounds the flights
// kept apart.
TEST(ServiceTest, CommitAfterThreeFlightsGivesCalibratesConfig) {
  const Calibrated c = CalibrateStreams(100.0, 1, 60.0);
  std::vector<VelocityStream> flights;
  for (int j = 0; j < 3; ++j) {
    SyntheticSpec spec;
    spec.rate_hz = 100.0;
    spec.duration_s = 50.0 + 10.0 * j;
    spec.noise_mps = 0.008 + 0.004 * j;  // The flights differ in their floor.
    spec.seed = 91 + j;
    spec.t0_s = 1000.0 * j;
    flights.push_back(MakeSyntheticStream(spec));
  }
  for (int max_flights : {100, 2}) {
    SCOPED_TRACE("max_flights " + std::to_string(max_flights));
    TempDir dir;
    Recorder recorder;
    ServiceConfig sc = OneEstimator(dir, c.config);
    sc.estimators[0].learn.max_flights = max_flights;
    std::unique_ptr<Service> service;
    ASSERT_TRUE(Service::Create(sc, {}, &recorder, 0.0, &service).ok());
    auto feed = [&](const VelocityStream& s) {
      for (std::size_t i = 0; i < s.size(); ++i) {
        const double v[3] = {s.vx_mps[i], s.vy_mps[i], s.vz_mps[i]};
        ASSERT_TRUE(service->PushSample(0, s.t_s[i], v, 0.0));
      }
    };
    ASSERT_TRUE(service->SetHealthy(0, true).ok());
    EXPECT_TRUE(service->NewFlight(0).ok());  // An empty flight is not a flight.
    feed(flights[0]);
    ASSERT_TRUE(service->SetHealthy(0, false).ok());
    ASSERT_TRUE(service->SetHealthy(0, true).ok());
    feed(flights[1]);
    ASSERT_TRUE(service->NewFlight(0).ok());
    feed(flights[2]);
    ASSERT_TRUE(service->SetHealthy(0, false).ok());
    EXPECT_EQ(service->GetStatus(0.0).estimators[0].learned_flights, std::min(3, max_flights));
    ASSERT_TRUE(service->Commit(0).ok());
    if (max_flights == 2) {
      // The third flight's windows went into the second: said once.
      ASSERT_EQ(recorder.errors.size(), 1u);
      EXPECT_NE(recorder.errors[0].find("learn.max_flights"), std::string::npos)
          << recorder.errors[0];
      EXPECT_EQ(recorder.committed.pooling_flights, 2);
      continue;
    }
    EXPECT_TRUE(recorder.errors.empty());
    std::vector<calib::CalibrationInput> inputs;
    for (const VelocityStream& s : flights) inputs.push_back({&s, "s", ""});
    calib::CalibratorOptions options;
    options.table_max_speed_mps = sc.estimators[0].learn.max_speed_mps;
    DetectorConfig exact;
    calib::CalibrationSummary summary;
    ASSERT_TRUE(calib::Calibrate(inputs, options, &exact, &summary).ok());
    const DetectorConfig& learned = recorder.committed;
    EXPECT_EQ(exact.threshold_pooling, ThresholdPooling::kNextFlight);
    EXPECT_EQ(learned.threshold_pooling, ThresholdPooling::kNextFlight);
    EXPECT_EQ(learned.pooling_flights, 3);
    EXPECT_EQ(exact.pooling_flights, 3);
    ASSERT_EQ(learned.bins.size(), exact.bins.size());
    EXPECT_EQ(recorder.summary.marginal_cutoff_bins, 0);
    const double bound = recorder.summary.threshold_error_bound;
    EXPECT_EQ(bound, recorder.summary.relative_error_bound);
    for (std::size_t b = 0; b < learned.bins.size(); ++b) {
      EXPECT_EQ(learned.bins[b].cutoff_hz, exact.bins[b].cutoff_hz) << "bin " << b;
      EXPECT_EQ(learned.bins[b].healthy_windows, exact.bins[b].healthy_windows) << "bin " << b;
      EXPECT_LE(std::fabs(learned.BinThreshold(static_cast<int>(b)) /
                              exact.BinThreshold(static_cast<int>(b)) - 1.0),
                bound) << "bin " << b;
    }
    std::printf("[ service ] 3 flights: cut-off %g Hz (calibrate %g Hz), threshold %.6g vs "
                "calibrate %.6g (relative difference %.3g, bound %.3g), factor %.4g vs %.4g\n",
                learned.bins[0].cutoff_hz, exact.bins[0].cutoff_hz, learned.threshold_m2_s2,
                exact.threshold_m2_s2, learned.threshold_m2_s2 / exact.threshold_m2_s2 - 1.0,
                bound, learned.flight_factor, exact.flight_factor);
  }
}

TEST(ServiceTest, SamplePathAllocatesNothing) {
  const Calibrated c = CalibrateStreams(200.0, 1, 40.0);
  TempDir dir;
  std::size_t bytes = 0;
  JsonLinesListener listener([&bytes](std::string_view line) { bytes += line.size(); });
  std::unique_ptr<Service> service;
  ASSERT_TRUE(Service::Create(OneEstimator(dir, c.config), {}, &listener, 0.0, &service).ok());
  listener.set_service(service.get());
  ASSERT_TRUE(service->SetHealthy(0, true).ok());
  const VelocityStream& s = c.streams[0];
  std::vector<std::string> lines;
  for (std::size_t i = 0; i < s.size(); ++i) {
    lines.push_back(lostplot::testing::ServiceLine("a", s, i));
    lines.back().pop_back();
  }
  // Warm up (the first decisions grow nothing, but be safe), then count.
  for (std::size_t i = 0; i < 1000; ++i) service->HandleLine(lines[i], i, 0.0);
  const long before = lostplot::testing::AllocationCount();
  for (std::size_t i = 1000; i < lines.size(); ++i) {
    service->HandleLine(lines[i], static_cast<std::int64_t>(i), 0.0);
    service->Tick(0.0);
  }
  const long allocations = lostplot::testing::AllocationCount() - before;
  EXPECT_EQ(allocations, 0);
  EXPECT_GT(bytes, 0u);
  EXPECT_GT(service->GetStatus(0.0).estimators[0].learned_windows, 50);
}

// The path both ROS nodes publish (Service::Diagnose): a stream at 50 Hz
// for a 100 Hz config is ERROR with a message naming both rates and its
// decisions are wrong_rate; a NaN velocity at the right rate is an invalid
// decision, WARN, counted; the right rate is OK.
TEST(ServiceTest, DiagnoseNamesBothRatesAndInvalidSamples) {
  const Calibrated c = CalibrateStreams(100.0, 1, 40.0);
  TempDir dir;
  Recorder recorder;
  std::unique_ptr<Service> service;
  ASSERT_TRUE(Service::Create(OneEstimator(dir, c.config), {}, &recorder, 0.0, &service).ok());
  const VelocityStream& s = c.streams[0];
  EXPECT_EQ(service->Diagnose(0, nullptr).level, 0);
  EXPECT_STREQ(service->Diagnose(0, nullptr).message, "healthy");
  // GIVEN every second sample (50 Hz) for 10 s.
  std::size_t i = 0;
  for (; s.t_s[i] < 10.0; i += 2) {
    const double v[3] = {s.vx_mps[i], s.vy_mps[i], s.vz_mps[i]};
    ASSERT_TRUE(service->PushSample(0, s.t_s[i], v, 0.0));
  }
  // THEN the health is wrong_rate, ERROR naming both rates; the decisions
  // after the first few are wrong_rate, none scored.
  EXPECT_EQ(service->health(0), Health::kWrongRate);
  DiagnosticState d = service->Diagnose(0, &recorder.decisions.back());
  EXPECT_EQ(d.level, 2);
  EXPECT_STREQ(d.message, "wrong_rate: sample rate 50 Hz, config's 100 Hz");
  ASSERT_GT(recorder.decisions.size(), 40u);
  int wrong = 0;
  for (const Decision& decision : recorder.decisions) {
    wrong += decision.status == DecisionStatus::kWrongRate;
    EXPECT_FALSE(decision.scored());
  }
  EXPECT_GT(wrong, 40);
  EXPECT_EQ(service->GetStatus(0.0).estimators[0].wrong_rate, wrong);
  // WHEN the stream goes on at 100 Hz, THEN it is healthy and scored again.
  for (; s.t_s[i] < 25.0; ++i) {
    const double v[3] = {s.vx_mps[i], s.vy_mps[i], s.vz_mps[i]};
    ASSERT_TRUE(service->PushSample(0, s.t_s[i], v, 0.0));
  }
  EXPECT_EQ(service->health(0), Health::kHealthy);
  EXPECT_TRUE(recorder.decisions.back().scored());
  d = service->Diagnose(0, &recorder.decisions.back());
  EXPECT_EQ(d.level, recorder.decisions.back().flagged ? 1 : 0);
  // A NaN velocity: taken, an invalid decision, WARN, counted; not rejected.
  const double nan_v[3] = {NAN, 0.0, 0.0};
  ASSERT_TRUE(service->PushSample(0, s.t_s[i], nan_v, 0.0));
  ASSERT_EQ(recorder.decisions.back().status, DecisionStatus::kInvalid);
  d = service->Diagnose(0, &recorder.decisions.back());
  EXPECT_EQ(d.level, 1);
  EXPECT_NE(std::string(d.message).find("invalid sample"), std::string::npos) << d.message;
  const EstimatorStatus status = service->GetStatus(0.0).estimators[0];
  EXPECT_EQ(status.invalid, 1);
  EXPECT_EQ(status.rejected, 0);
  EXPECT_NE(recorder.errors.back().find("(nan, 0, 0) m/s is not finite"), std::string::npos)
      << recorder.errors.back();
}

}  // namespace
}  // namespace lostplot::service
