// Tests of the detector config: YAML round trip, the example config, and
// validation errors that name the key.
#include "lostplot/detector/detector_config.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <string>

#include "test_util.h"

namespace lostplot {
namespace {

DetectorConfig MakeConfig() {
  DetectorConfig c;
  c.estimator = "dlio \"lidar\"\tv2";
  c.signal.sample_rate_hz = 100.0;
  c.signal.window_s = 1.0;
  c.signal.hop_s = 0.1;
  c.signal.segment_length = 50;
  c.bin_width_mps = 0.1;
  c.cutoff.rule = CutoffRule::kRelative;
  c.cutoff.fraction = 0.005;
  c.threshold_rule = ThresholdRule::kPerBin;
  c.threshold_m2_s2 = 9.59e-4;
  c.debounce = {2, 3};
  for (int b = 0; b < 3; ++b) {
    SpeedBin bin;
    bin.speed_min_mps = b * 0.1;
    bin.speed_max_mps = (b + 1) * 0.1;
    bin.healthy_windows = 100 - b;
    bin.cutoff_hz = 10.0 + 2.0 * b;
    bin.threshold_m2_s2 = b == 1 ? std::numeric_limits<double>::quiet_NaN()
                                 : 1.0 / 3.0 * 1e-3 * (b + 1);
    bin.extrapolated = b == 2;
    bin.cutoff_source = b == 2 ? BinSource::kSpeedModel : BinSource::kMeasured;
    c.bins.push_back(bin);
  }
  c.speed_model.present = true;
  c.speed_model.fitted_bins = 2;
  c.speed_model.cutoff_hz = {10.0, 1, 0.1, {0.05, 0.15}, {0.5, 1.0 / 7.0}};
  c.speed_model.log10_threshold = {-3.1, -1, 0.1, {0.05, 0.15}, {0.0, 0.2}};
  c.provenance.tool_version = "0.1.0";
  c.provenance.created_utc = "2026-01-31T12:00:00Z";
  c.threshold_pooling = ThresholdPooling::kFlights;
  c.pooling_flights = 3;
  c.flight_spread_log = 0.1 / 3.0;
  c.flight_factor = 1.0 + 1.0 / 3.0;
  c.provenance.inputs.push_back({"a b/c.csv", std::string(64, 'a'), 1000, 91, 90, 1});
  c.provenance.inputs.back().held_out_flagged_fraction = 2.0 / 90.0;
  c.provenance.inputs.push_back({"d.csv", "", 10, 0, 0, 0});  // Not measured.
  c.provenance.windows = 91;
  c.provenance.healthy_windows = 90;
  c.provenance.excluded_faulty_windows = 1;
  c.provenance.calibration_flagged_fraction = 1.0 / 90.0;
  return c;
}

// Replaces the first occurrence of `from` in `text` (which must hold it).
std::string Replace(std::string text, const std::string& from,
                    const std::string& to) {
  const auto at = text.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  if (at != std::string::npos) text.replace(at, from.size(), to);
  return text;
}

Status Parse(const std::string& text, DetectorConfig* c = nullptr) {
  DetectorConfig local;
  return ParseDetectorConfig(text, "test.yaml", c ? c : &local);
}

TEST(DetectorConfigTest, RoundTripKeepsEveryValueExactly) {
  const DetectorConfig in = MakeConfig();
  ASSERT_TRUE(in.Validate().ok()) << in.Validate().message();
  DetectorConfig out;
  const Status status = Parse(FormatDetectorConfig(in), &out);
  ASSERT_TRUE(status.ok()) << status.message();
  EXPECT_EQ(out.estimator, in.estimator);
  EXPECT_EQ(out.signal.sample_rate_hz, in.signal.sample_rate_hz);
  EXPECT_EQ(out.signal.segment_length, 50);
  EXPECT_EQ(out.threshold_rule, ThresholdRule::kPerBin);
  EXPECT_EQ(out.threshold_m2_s2, in.threshold_m2_s2);
  EXPECT_EQ(out.debounce.k, 2);
  EXPECT_EQ(out.debounce.n, 3);
  ASSERT_EQ(out.bins.size(), 3u);
  for (int b = 0; b < 3; ++b) {
    EXPECT_EQ(out.bins[b].cutoff_hz, in.bins[b].cutoff_hz);
    EXPECT_EQ(out.bins[b].healthy_windows, in.bins[b].healthy_windows);
    EXPECT_EQ(out.bins[b].extrapolated, in.bins[b].extrapolated);
    EXPECT_EQ(out.bins[b].cutoff_source, in.bins[b].cutoff_source);
    if (std::isnan(in.bins[b].threshold_m2_s2)) {
      EXPECT_TRUE(std::isnan(out.bins[b].threshold_m2_s2));
    } else {
      EXPECT_EQ(out.bins[b].threshold_m2_s2, in.bins[b].threshold_m2_s2);
    }
  }
  EXPECT_TRUE(out.speed_model.present);
  EXPECT_EQ(out.speed_model.cutoff_hz.increments[1], 1.0 / 7.0);
  EXPECT_EQ(out.speed_model.cutoff_hz.Evaluate(0.3),
            in.speed_model.cutoff_hz.Evaluate(0.3));
  EXPECT_EQ(out.speed_model.log10_threshold.direction, -1);
  EXPECT_EQ(out.speed_model.log10_threshold.Evaluate(0.3),
            in.speed_model.log10_threshold.Evaluate(0.3));
  EXPECT_EQ(out.threshold_pooling, ThresholdPooling::kFlights);
  EXPECT_EQ(out.pooling_flights, 3);
  EXPECT_EQ(out.flight_spread_log, in.flight_spread_log);
  EXPECT_EQ(out.flight_factor, in.flight_factor);
  ASSERT_EQ(out.provenance.inputs.size(), 2u);
  EXPECT_EQ(out.provenance.inputs[0].held_out_flagged_fraction, 2.0 / 90.0);
  EXPECT_TRUE(std::isnan(out.provenance.inputs[1].held_out_flagged_fraction));
  EXPECT_EQ(out.provenance.inputs[0].path, "a b/c.csv");
  EXPECT_EQ(out.provenance.inputs[0].sha256, std::string(64, 'a'));
  EXPECT_EQ(out.provenance.calibration_flagged_fraction, 1.0 / 90.0);
  // Formatting what was parsed gives the same text.
  EXPECT_EQ(FormatDetectorConfig(out), FormatDetectorConfig(in));
}

TEST(DetectorConfigTest, ExampleConfigLoadsAndCommentsEveryKey) {
  const std::string path =
      std::string(LOSTPLOT_SOURCE_DIR) + "/configs/detector/example.yaml";
  DetectorConfig c;
  const Status status = LoadDetectorConfig(path, &c);
  ASSERT_TRUE(status.ok()) << status.message();
  EXPECT_EQ(c.estimator, "dlio");
  EXPECT_EQ(c.signal.sample_rate_hz, 100.0);
  EXPECT_EQ(c.bins.size(), 4u);
  EXPECT_TRUE(c.bins[3].extrapolated);
  EXPECT_TRUE(c.speed_model.present);
  // Every line with a key in the block part carries a comment.
  const std::string text = testing::ReadText(path);
  std::size_t begin = 0;
  int keyed = 0;
  while (begin < text.size()) {
    std::size_t end = text.find('\n', begin);
    if (end == std::string::npos) end = text.size();
    const std::string line = text.substr(begin, end - begin);
    begin = end + 1;
    const auto first = line.find_first_not_of(' ');
    if (first == std::string::npos || line[first] == '#' || line[first] == '-') {
      continue;
    }
    if (line.find(':') == std::string::npos) continue;
    ++keyed;
    EXPECT_NE(line.find('#'), std::string::npos) << "uncommented: " << line;
  }
  EXPECT_GT(keyed, 40);
}

TEST(DetectorConfigTest, UnknownKeysAreErrorsNamingTheKey) {
  const std::string text = FormatDetectorConfig(MakeConfig());
  Status s = Parse(Replace(text, "schema_version: 1", "schema_version: 1\ncolour: red"));
  EXPECT_FALSE(s.ok());
  EXPECT_EQ(s.code(), StatusCode::kConfigError);
  EXPECT_NE(s.message().find("key 'colour'"), std::string::npos) << s.message();
  EXPECT_NE(s.message().find("test.yaml: line 4"), std::string::npos) << s.message();
  s = Parse(Replace(text, "  fraction: ", "  fractoin: "));
  EXPECT_NE(s.message().find("key 'cutoff.fractoin'"), std::string::npos)
      << s.message();
  s = Parse(Replace(text, "cutoff_hz: 12,", "cutoff_hz: 12, colour: 1,"));
  EXPECT_NE(s.message().find("key 'bins[1].colour'"), std::string::npos)
      << s.message();
}

TEST(DetectorConfigTest, WrongTypesAreErrorsNamingTheKey) {
  const std::string text = FormatDetectorConfig(MakeConfig());
  Status s = Parse(Replace(text, "sample_rate_hz: 100", "sample_rate_hz: fast"));
  EXPECT_NE(s.message().find("key 'signal.sample_rate_hz': expected a number"),
            std::string::npos) << s.message();
  s = Parse(Replace(text, "extrapolated: false", "extrapolated: 3"));
  EXPECT_NE(s.message().find("key 'bins[0].extrapolated': expected true or false"),
            std::string::npos) << s.message();
  s = Parse(Replace(text, "segment_length: 50", "segment_length: 50.5"));
  EXPECT_NE(s.message().find("key 'signal.segment_length': expected an integer"),
            std::string::npos) << s.message();
  s = Parse(Replace(text, "rule: relative", "rule: [relative]"));
  EXPECT_NE(s.message().find("key 'cutoff.rule'"), std::string::npos) << s.message();
  s = Parse(Replace(text, "signal:  #", "signal: 3  #"));
  EXPECT_FALSE(s.ok());
}

TEST(DetectorConfigTest, OutOfRangeValuesAreErrorsNamingTheKey) {
  const std::string text = FormatDetectorConfig(MakeConfig());
  Status s = Parse(Replace(text, "fraction: 0.005", "fraction: 2"));
  EXPECT_NE(s.message().find("key 'cutoff.fraction': must be in"),
            std::string::npos) << s.message();
  s = Parse(Replace(text, "cutoff_hz: 12,", "cutoff_hz: 51,"));
  EXPECT_NE(s.message().find("key 'bins[1].cutoff_hz'"), std::string::npos)
      << s.message();
  s = Parse(Replace(text, "fp_rate: 0.015", "fp_rate: 0.9"));
  EXPECT_NE(s.message().find("key 'threshold.fp_rate'"), std::string::npos)
      << s.message();
  s = Parse(Replace(text, "pooling: flights", "pooling: rooms"));
  EXPECT_NE(s.message().find("key 'threshold.pooling': expected one of windows, "
                             "flights"),
            std::string::npos) << s.message();
  s = Parse(Replace(text, "flight_factor: ", "flight_factor: -"));
  EXPECT_NE(s.message().find("key 'threshold.flight_factor'"), std::string::npos)
      << s.message();
  s = Parse(Replace(text, "held_out_flagged_fraction: ",
                    "held_out_flagged_fraction: 1"));
  EXPECT_NE(s.message().find("provenance.inputs[0].held_out_flagged_fraction"),
            std::string::npos) << s.message();
  s = Parse(Replace(text, "k: 2", "k: 4"));
  EXPECT_NE(s.message().find("key 'debounce.k'"), std::string::npos) << s.message();
  s = Parse(Replace(text, "window_samples: 100", "window_samples: 99"));
  EXPECT_NE(s.message().find("key 'signal.window_samples'"), std::string::npos)
      << s.message();
  s = Parse(Replace(text, "speed_min_mps: 0.1,", "speed_min_mps: 0.15,"));
  EXPECT_NE(s.message().find("contiguous"), std::string::npos) << s.message();
  s = Parse(Replace(text, "direction: 1 ", "direction: 0 "));
  EXPECT_NE(s.message().find("speed_model.cutoff_hz.direction"), std::string::npos)
      << s.message();
  s = Parse(Replace(text, "increments: [0.5, ", "increments: [-0.5, "));
  EXPECT_NE(s.message().find("speed_model.cutoff_hz.increments[0]"),
            std::string::npos) << s.message();
}

TEST(DetectorConfigTest, SchemaVersionAndRequiredKeysAndSyntax) {
  const std::string text = FormatDetectorConfig(MakeConfig());
  Status s = Parse(Replace(text, "schema_version: 1", "schema_version: 2"));
  EXPECT_NE(s.message().find("key 'schema_version': unknown schema version 2"),
            std::string::npos) << s.message();
  // A newer file fails on its version, not on a key this version lacks.
  s = Parse(Replace(text, "schema_version: 1", "schema_version: 7\nnew_key: 1"));
  EXPECT_NE(s.message().find("unknown schema version 7"), std::string::npos)
      << s.message();
  s = Parse(Replace(text, "schema_version: 1", "version: 1"));
  EXPECT_NE(s.message().find("key 'schema_version': missing"), std::string::npos)
      << s.message();
  s = Parse("signal: {sample_rate_hz: 100}\n");
  EXPECT_NE(s.message().find("key 'schema_version': missing"), std::string::npos)
      << s.message();
  s = Parse(Replace(text, "  value_m2_s2:", "  # value_m2_s2:"));
  EXPECT_NE(s.message().find("key 'threshold.value_m2_s2': missing"),
            std::string::npos) << s.message();
  s = Parse("schema_version: 1\nsignal: {sample_rate_hz: 100\n");
  EXPECT_NE(s.message().find("not valid YAML"), std::string::npos) << s.message();
  s = Parse("");
  EXPECT_FALSE(s.ok());
}

// MakeConfig with the IMU channel's block.
DetectorConfig MakeImuConfig() {
  DetectorConfig c = MakeConfig();
  c.imu.residual.gravity_mps2 = 9.81;
  c.imu.residual.bias_horizon_s = 20.0 / 3.0;
  c.imu.latency_s = 0.004;
  c.imu.bin_width_mps = c.bin_width_mps;
  c.imu.bin_median_m2_s4 = {2.1e-3, 1.0 / 300.0};
  c.imu.bin_extrapolated = {0, 1};
  c.imu.threshold = 3.0 + 1.0 / 7.0;
  c.imu.joint_threshold = 1.0 + 1.0 / 9.0;
  c.imu.healthy_windows = 1234;
  c.imu.velocity_tail.log10_ratio = {-2.5, -1.0 / 3.0, -1.0 / 3.0, 0.125};
  c.imu.imu_tail.log10_ratio = {-1.75, -0.5, 0.0};
  return c;
}

TEST(DetectorConfigTest, ImuBlockRoundTripsExactly) {
  const DetectorConfig in = MakeImuConfig();
  ASSERT_TRUE(in.Validate().ok()) << in.Validate().message();
  const std::string text = FormatDetectorConfig(in);
  EXPECT_NE(text.find("\nimu:  #"), std::string::npos) << text;
  DetectorConfig out;
  const Status status = Parse(text, &out);
  ASSERT_TRUE(status.ok()) << status.message();
  ASSERT_TRUE(out.has_imu());
  EXPECT_EQ(out.imu.residual.gravity_mps2, 9.81);
  EXPECT_EQ(out.imu.residual.bias_horizon_s, 20.0 / 3.0);
  EXPECT_EQ(out.imu.latency_s, 0.004);
  EXPECT_EQ(out.imu.bin_width_mps, 0.1);
  EXPECT_EQ(out.imu.bin_median_m2_s4, in.imu.bin_median_m2_s4);
  EXPECT_EQ(out.imu.bin_extrapolated, in.imu.bin_extrapolated);
  EXPECT_EQ(out.imu.threshold, in.imu.threshold);
  EXPECT_EQ(out.imu.joint_threshold, in.imu.joint_threshold);
  EXPECT_EQ(out.imu.healthy_windows, 1234);
  EXPECT_EQ(out.imu.velocity_tail.log10_ratio, in.imu.velocity_tail.log10_ratio);
  EXPECT_EQ(out.imu.imu_tail.log10_ratio, in.imu.imu_tail.log10_ratio);
  EXPECT_EQ(out.imu.imu_tail.step_decades, 0.125);
  EXPECT_EQ(FormatDetectorConfig(out), text);
  // Every key line of the block carries a comment.
  const std::string block = text.substr(text.find("\nimu:"),
                                        text.find("\nprovenance:") - text.find("\nimu:"));
  for (const char* key : {"gravity_mps2:", "bias_horizon_s:", "latency_s:",
                          "threshold:", "joint_threshold:", "healthy_windows:",
                          "tail_step_decades:", "velocity_tail_log10:", "imu_tail_log10:"}) {
    const auto at = block.find(std::string("  ") + key);
    ASSERT_NE(at, std::string::npos) << key;
    const std::string line = block.substr(at, block.find('\n', at) - at);
    EXPECT_NE(line.find("  # "), std::string::npos) << line;
  }
}

TEST(DetectorConfigTest, ConfigWithoutImuBlockHasTheChannelOff) {
  DetectorConfig out;
  ASSERT_TRUE(Parse(FormatDetectorConfig(MakeConfig()), &out).ok());
  EXPECT_FALSE(out.has_imu());
  EXPECT_EQ(FormatDetectorConfig(out).find("\nimu:"), std::string::npos);
  // The example documents the block and loads it.
  DetectorConfig example;
  ASSERT_TRUE(LoadDetectorConfig(std::string(LOSTPLOT_SOURCE_DIR) +
                                     "/configs/detector/example.yaml",
                                 &example)
                  .ok());
  ASSERT_TRUE(example.has_imu());
  EXPECT_EQ(example.imu.bin_median_m2_s4.size(), 4u);
  EXPECT_EQ(example.imu.bin_extrapolated[3], 1);
  EXPECT_EQ(example.imu.latency_s, 0.0);
}

TEST(DetectorConfigTest, ImuBlockErrorsNameTheKey) {
  const std::string text = FormatDetectorConfig(MakeImuConfig());
  struct Case {
    const char* from;
    const char* to;
    const char* expected;
  };
  for (const Case& c : {
           Case{"  latency_s: 0.004", "  latency_s: 0.004\n  colour: red",
                "key 'imu.colour'"},
           Case{"  latency_s: 0.004", "  latency_s: 0.004\n  latency_s: 0.1",
                "latency_s"},
           Case{"  latency_s: 0.004", "  latency_s: 2", "key 'imu.latency_s'"},
           Case{"  gravity_mps2: 9.81", "  gravity_mps2: 1.6",
                "key 'imu.gravity_mps2'"},
           Case{"  bias_horizon_s: ", "  bias_horizon_s: 0 #", "key 'imu.bias_horizon_s'"},
           Case{"  joint_threshold: ", "  joint_thresh: ", "key 'imu.joint_thresh'"},
           Case{"  imu_tail_log10: [-1.75, -0.5, 0]", "  imu_tail_log10: [-1.75, -2, 0]",
                "key 'imu.imu_tail_log10'"},
           Case{"  velocity_tail_log10: ", "  velocity_tail: ", "key 'imu.velocity_tail'"},
           Case{"median_score_m2_s4: 0.0021", "median_score_m2_s4: -1",
                "key 'imu.bins[0].median_score_m2_s4'"},
           Case{"median_score_m2_s4: 0.0021", "median_score_m2_s4: 0.0021, x: 1",
                "key 'imu.bins[0].x'"},
           Case{"{speed_min_mps: 0.1, speed_max_mps: 0.2, median",
                "{speed_min_mps: 0.2, speed_max_mps: 0.3, median",
                "imu.bins[1]"},
           Case{"  bins:\n    - {speed_min_mps: 0, speed_max_mps: 0.1, median_score",
                "  bins: []\n  old:\n    - {speed_min_mps: 0, speed_max_mps: 0.1, median_score",
                "imu"},
       }) {
    const Status s = Parse(Replace(text, c.from, c.to));
    EXPECT_FALSE(s.ok()) << c.to;
    EXPECT_EQ(s.code(), StatusCode::kConfigError) << c.to;
    EXPECT_NE(s.message().find(c.expected), std::string::npos)
        << c.to << ": " << s.message();
    EXPECT_NE(s.message().find("test.yaml"), std::string::npos) << s.message();
  }
  // The threshold is required.
  std::string without = text;
  const auto at = without.find("  threshold: ");
  without.erase(at, without.find('\n', at) + 1 - at);
  const Status s = Parse(without);
  EXPECT_NE(s.message().find("imu.threshold"), std::string::npos) << s.message();
}

TEST(DetectorConfigTest, SampleRateMismatchGivesBothRates) {
  const DetectorConfig c = MakeConfig();
  EXPECT_TRUE(CheckSampleRate(c, 100.4, "in.csv").ok());
  const Status s = CheckSampleRate(c, 200.0, "in.csv");
  EXPECT_EQ(s.code(), StatusCode::kConfigError);
  EXPECT_NE(s.message().find("in.csv: sample rate 200 Hz"), std::string::npos)
      << s.message();
  EXPECT_NE(s.message().find("config's 100 Hz"), std::string::npos) << s.message();
}

TEST(DetectorConfigTest, BinLookupClampsAndReportsExtrapolation) {
  const DetectorConfig c = MakeConfig();
  EXPECT_EQ(c.BinIndex(0.0), 0);
  EXPECT_EQ(c.BinIndex(0.15), 1);
  EXPECT_EQ(c.BinIndex(-1.0), 0);
  EXPECT_EQ(c.BinIndex(7.0), 2);
  EXPECT_FALSE(c.IsExtrapolated(0.05));
  EXPECT_TRUE(c.IsExtrapolated(0.25));  // Bin 2 is extrapolated.
  EXPECT_TRUE(c.IsExtrapolated(0.31));  // Beyond the table.
  // Per-bin: own threshold, else the global one.
  EXPECT_EQ(c.BinThreshold(0), c.bins[0].threshold_m2_s2);
  EXPECT_EQ(c.BinThreshold(1), c.threshold_m2_s2);
}

TEST(DetectorConfigTest, SaveIsAtomicAndRefusesInvalidConfigs) {
  testing::TempDir dir;
  DetectorConfig c = MakeConfig();
  ASSERT_TRUE(SaveDetectorConfig(dir.File("c.yaml"), c).ok());
  DetectorConfig back;
  ASSERT_TRUE(LoadDetectorConfig(dir.File("c.yaml"), &back).ok());
  EXPECT_EQ(back.threshold_m2_s2, c.threshold_m2_s2);
  // An invalid config is not written, and the old file stays whole.
  c.bins[0].cutoff_hz = -1.0;
  const Status s = SaveDetectorConfig(dir.File("c.yaml"), c);
  EXPECT_NE(s.message().find("bins[0].cutoff_hz"), std::string::npos) << s.message();
  ASSERT_TRUE(LoadDetectorConfig(dir.File("c.yaml"), &back).ok());
  // An unwritable place leaves nothing behind.
  EXPECT_FALSE(SaveDetectorConfig(dir.File("missing/c.yaml"), MakeConfig()).ok());
  EXPECT_FALSE(testing::FileExists(dir.File("missing/c.yaml")));
  // A missing file is a config error naming it.
  const Status missing = LoadDetectorConfig(dir.File("nope.yaml"), &back);
  EXPECT_EQ(missing.code(), StatusCode::kConfigError);
  EXPECT_NE(missing.message().find("nope.yaml"), std::string::npos);
}

}  // namespace
}  // namespace lostplot
