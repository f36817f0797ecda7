// End-to-end tests of `lostplot calibrate`, `detect` (file and live stdin),
// `evaluate` and `label` through the executable, with every error path and
// the atomic outputs.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <string>

#include "lostplot/calib/evaluator.h"
#include "lostplot/base/sha256.h"
#include "lostplot/detector/detector_config.h"
#include "lostplot/detector/stream.h"
#include "test_util.h"

namespace lostplot {
namespace {

using testing::RunLostplot;

// A 100 Hz flight: speed sweeping 0.05..0.8 m/s, 1 Hz motion and white
// noise; `faulty` adds noise bursts of 1.5 s every 10 s, labelled 1.
VelocityStream Flight(double seconds, unsigned seed, bool faulty,
                      double rate_hz = 100.0) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> n01(0.0, 1.0);
  VelocityStream s;
  const int count = static_cast<int>(seconds * rate_hz);
  if (faulty) s.label.reserve(count);
  for (int i = 0; i < count; ++i) {
    const double t = 5.0 + i / rate_hz;
    const double phase = std::fabs(std::fmod((t - 5.0) / 40.0, 2.0) - 1.0);
    const double speed = 0.05 + 0.75 * (1.0 - phase);
    const bool burst = faulty && std::fmod(t - 5.0, 10.0) >= 6.0 &&
                       std::fmod(t - 5.0, 10.0) < 7.5;
    const double sigma = burst ? 0.08 : 0.003;
    s.Append(t, speed + 0.05 * std::sin(2 * M_PI * t) + sigma * n01(rng),
             0.05 * std::cos(2 * M_PI * 0.7 * t) + sigma * n01(rng),
             sigma * n01(rng));
    if (faulty) s.label.push_back(burst ? kLabelFaulty : kLabelHealthy);
  }
  return s;
}

std::string Q(const std::string& path) { return "'" + path + "'"; }

class CalibCliTest : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_TRUE(WriteStreamCsv(dir_.File("a.csv"), Flight(80, 1, false)).ok());
    ASSERT_TRUE(WriteStreamCsv(dir_.File("b.csv"), Flight(60, 2, false)).ok());
    ASSERT_TRUE(WriteStreamCsv(dir_.File("f.csv"), Flight(80, 3, true)).ok());
    const auto r = RunLostplot("calibrate " + Q(dir_.File("a.csv")) + " " +
                               Q(dir_.File("b.csv")) + " --name synth -o " +
                               Q(dir_.File("c.yaml")));
    ASSERT_EQ(r.exit_code, 0) << r.err;
    calibrate_out_ = r.out;
  }
  std::string File(const std::string& name) const { return dir_.File(name); }

  testing::TempDir dir_;
  std::string calibrate_out_;
};

TEST_F(CalibCliTest, CalibrateWritesAConfigWithProvenanceAndPrintsTheTable) {
  DetectorConfig c;
  const Status s = LoadDetectorConfig(File("c.yaml"), &c);
  ASSERT_TRUE(s.ok()) << s.message();
  EXPECT_EQ(c.estimator, "synth");
  EXPECT_EQ(c.signal.sample_rate_hz, 100.0);
  EXPECT_EQ(c.cutoff.rule, CutoffRule::kDetectable);  // The default.
  ASSERT_EQ(c.provenance.inputs.size(), 2u);
  std::string sha;
  ASSERT_TRUE(Sha256File(File("a.csv"), &sha).ok());
  EXPECT_EQ(c.provenance.inputs[0].sha256, sha);
  EXPECT_EQ(sha.size(), 64u);
  EXPECT_FALSE(c.provenance.created_utc.empty());
  // The table: bins, then the threshold and its FP rate on the data.
  EXPECT_NE(calibrate_out_.find("healthy  cutoff_hz"), std::string::npos)
      << calibrate_out_;
  EXPECT_NE(calibrate_out_.find("healthy calibration windows ("),
            std::string::npos) << calibrate_out_;
  EXPECT_NE(calibrate_out_.find("detectable cut-off"), std::string::npos) << calibrate_out_;
  // The next-flight threshold flags at most the nominal rate of the
  // calibration data (every flight respects it), within one window.
  const double n = static_cast<double>(c.provenance.healthy_windows);
  EXPECT_LE(c.provenance.calibration_flagged_fraction * n, 0.015 * n + 1.0);
  // The paper's rule flags the nominal rate of its own data exactly.
  ASSERT_EQ(RunLostplot("calibrate -q " + Q(File("a.csv")) + " " + Q(File("b.csv")) +
                        " --cutoff relative --threshold-pooling windows -o " + Q(File("p.yaml")))
                .exit_code,
            0);
  DetectorConfig p;
  ASSERT_TRUE(LoadDetectorConfig(File("p.yaml"), &p).ok());
  EXPECT_EQ(p.cutoff.rule, CutoffRule::kRelative);
  EXPECT_LE(std::fabs(p.provenance.calibration_flagged_fraction * n - 0.015 * n), 1.0);
}

TEST_F(CalibCliTest, DetectableCutoffSaysWhichRuleChose) {
  // The default: the per-flight minimax regret over the two flights.
  EXPECT_NE(calibrate_out_.find("chosen by the per-flight minimax regret over 2 flights"),
            std::string::npos)
      << calibrate_out_;
  // The previous default stays selectable; the config's rule is detectable.
  const auto r = RunLostplot("calibrate " + Q(File("a.csv")) + " " + Q(File("b.csv")) +
                             " --no-held-out-check --cutoff detectable-envelope -o " +
                             Q(File("e.yaml")));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("chosen by the envelope rule"), std::string::npos) << r.out;
  DetectorConfig c;
  ASSERT_TRUE(LoadDetectorConfig(File("e.yaml"), &c).ok());
  EXPECT_EQ(c.cutoff.rule, CutoffRule::kDetectable);
  // One flight: the envelope rule (the quantile of all windows), whatever asked.
  const auto one = RunLostplot("calibrate " + Q(File("a.csv")) + " -o " + Q(File("o.yaml")));
  ASSERT_EQ(one.exit_code, 0) << one.err;
  EXPECT_NE(one.out.find("chosen by the envelope rule"), std::string::npos) << one.out;
  const auto bad = RunLostplot("calibrate " + Q(File("a.csv")) +
                               " --cutoff detectable-envelope:3 -o " + Q(File("x.yaml")));
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_NE(bad.err.find("--cutoff detectable-envelope takes no value"), std::string::npos)
      << bad.err;
  // merge of the two flights' statistics chooses calibrate's cut-off, by the same rule.
  for (const char* f : {"a", "b"}) {
    const auto st = RunLostplot("calibrate -q " + Q(File(std::string(f) + ".csv")) +
                                " --stats-out " + Q(File(std::string(f) + ".stats")));
    ASSERT_EQ(st.exit_code, 0) << st.err;
  }
  const auto merged = RunLostplot("merge " + Q(File("a.stats")) + " " + Q(File("b.stats")) +
                                  " -o " + Q(File("m.yaml")));
  ASSERT_EQ(merged.exit_code, 0) << merged.err;
  DetectorConfig exact, from_stats;
  ASSERT_TRUE(LoadDetectorConfig(File("c.yaml"), &exact).ok());
  ASSERT_TRUE(LoadDetectorConfig(File("m.yaml"), &from_stats).ok());
  EXPECT_EQ(from_stats.bins.front().cutoff_hz, exact.bins.front().cutoff_hz);
  EXPECT_NE(merged.err.find("Hz chosen by the per-flight minimax regret over 2 flights"),
            std::string::npos)
      << merged.err;
}

TEST_F(CalibCliTest, CalibrateOptionsReachTheConfig) {
  auto r = RunLostplot("calibrate -q " + Q(File("a.csv")) +
                       " --cutoff fixed:25 --fp-rate 0.05 --bin-width 0.2 "
                       "--per-bin-threshold --rate 100 --window-s 2 --hop-s 0.2 "
                       "--nperseg 150 -o " + Q(File("fixed.yaml")));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(r.out, "");  // -q prints no table
  DetectorConfig c;
  ASSERT_TRUE(LoadDetectorConfig(File("fixed.yaml"), &c).ok());
  EXPECT_EQ(c.cutoff.rule, CutoffRule::kFixed);
  for (const SpeedBin& bin : c.bins) EXPECT_EQ(bin.cutoff_hz, 25.0);
  EXPECT_EQ(c.fp_rate, 0.05);
  EXPECT_EQ(c.bin_width_mps, 0.2);
  EXPECT_EQ(c.threshold_rule, ThresholdRule::kPerBin);
  EXPECT_EQ(c.signal.window_s, 2.0);
  EXPECT_EQ(c.signal.hop_s, 0.2);
  EXPECT_EQ(c.signal.segment_length, 150);
  r = RunLostplot("calibrate -q " + Q(File("a.csv")) +
                  " --cutoff absolute:1e-7 --speed-model -o " + Q(File("abs.yaml")));
  if (r.exit_code == 6) GTEST_SKIP() << "built without Ceres";
  ASSERT_EQ(r.exit_code, 0) << r.err;
  ASSERT_TRUE(LoadDetectorConfig(File("abs.yaml"), &c).ok());
  EXPECT_EQ(c.cutoff.rule, CutoffRule::kAbsolute);
  EXPECT_EQ(c.cutoff.power_m2_s2, 1e-7);
  EXPECT_TRUE(c.speed_model.present);
  EXPECT_EQ(c.fallback, FallbackMethod::kSpeedModel);
}

TEST_F(CalibCliTest, CalibrateHeldOutCheckAndFlightsPooling) {
  // The set-up calibrated on a.csv and b.csv: the held-out check is printed
  // and recorded per input.
  EXPECT_NE(calibrate_out_.find("held-out check"), std::string::npos)
      << calibrate_out_;
  DetectorConfig c;
  ASSERT_TRUE(LoadDetectorConfig(File("c.yaml"), &c).ok());
  ASSERT_EQ(c.provenance.inputs.size(), 2u);
  for (const InputProvenance& in : c.provenance.inputs) {
    EXPECT_GE(in.held_out_flagged_fraction, 0.0) << in.path;
    EXPECT_LE(in.held_out_flagged_fraction, 0.2) << in.path;
  }
  // The default threshold is meant for the next flight.
  EXPECT_EQ(c.threshold_pooling, ThresholdPooling::kNextFlight);
  EXPECT_EQ(c.cutoff.rule, CutoffRule::kDetectable);
  EXPECT_NE(calibrate_out_.find("expected on a new flight"), std::string::npos) << calibrate_out_;
  // GIVEN a third healthy flight, noisier (an unlike flight)
  VelocityStream loud = Flight(80, 4, false);
  std::mt19937 rng(5);
  std::normal_distribution<double> n01(0.0, 1.0);
  for (std::size_t i = 0; i < loud.size(); ++i) loud.vz_mps[i] += 0.006 * n01(rng);
  ASSERT_TRUE(WriteStreamCsv(File("loud.csv"), loud).ok());
  const std::string inputs =
      Q(File("a.csv")) + " " + Q(File("b.csv")) + " " + Q(File("loud.csv"));
  // WHEN calibrating with flights pooling
  auto r = RunLostplot("calibrate " + inputs +
                       " --threshold-pooling flights -o " + Q(File("fl.yaml")));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  // THEN the config and the table say so, and the threshold is above the
  // windows-pooled one by the recorded factor
  EXPECT_NE(r.out.find("pooled over flights: 3 flights"), std::string::npos)
      << r.out;
  EXPECT_NE(r.err.find("the flights differ more than their windows"),
            std::string::npos) << r.err;
  DetectorConfig f, w;
  ASSERT_TRUE(LoadDetectorConfig(File("fl.yaml"), &f).ok());
  EXPECT_EQ(f.threshold_pooling, ThresholdPooling::kFlights);
  EXPECT_EQ(f.pooling_flights, 3);
  EXPECT_GT(f.flight_factor, 1.0);
  r = RunLostplot("calibrate -q " + inputs + " --threshold-pooling windows --no-held-out-check -o " +
                  Q(File("w.yaml")));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  ASSERT_TRUE(LoadDetectorConfig(File("w.yaml"), &w).ok());
  EXPECT_TRUE(std::isnan(w.provenance.inputs[0].held_out_flagged_fraction));
  EXPECT_DOUBLE_EQ(f.threshold_m2_s2, w.threshold_m2_s2 * f.flight_factor);
  // AND bad values are refused, naming the option
  r = RunLostplot("calibrate " + inputs + " --threshold-pooling rooms -o " +
                  Q(File("bad.yaml")));
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.err.find("--threshold-pooling must be next-flight, windows or flights, got "
                       "'rooms'"),
            std::string::npos) << r.err;
  EXPECT_FALSE(testing::FileExists(File("bad.yaml")));
  // AND the same flight twice is an input error naming both files
  r = RunLostplot("calibrate " + Q(File("a.csv")) + " " + Q(File("a.csv")) + " -o " +
                  Q(File("twice.yaml")));
  EXPECT_EQ(r.exit_code, 3) << r.err;
  EXPECT_NE(r.err.find("identical to"), std::string::npos) << r.err;
  EXPECT_FALSE(testing::FileExists(File("twice.yaml")));
  // AND a single flight falls back to the windows' quantile with a warning
  r = RunLostplot("calibrate -q " + Q(File("a.csv")) + " -o " + Q(File("one.yaml")));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.err.find("warning: calibrate: fewer than two inputs"), std::string::npos) << r.err;
  DetectorConfig one;
  ASSERT_TRUE(LoadDetectorConfig(File("one.yaml"), &one).ok());
  EXPECT_EQ(one.threshold_pooling, ThresholdPooling::kWindows);
  // AND a constant velocity has no power above any cut-off: exit 3
  VelocityStream flat;
  for (int i = 0; i < 3000; ++i) flat.Append(i * 0.01, 1.0, 0.0, 0.0);
  ASSERT_TRUE(WriteStreamCsv(File("flat.csv"), flat).ok());
  r = RunLostplot("calibrate " + Q(File("flat.csv")) + " -o " + Q(File("flat.yaml")));
  EXPECT_EQ(r.exit_code, 3) << r.err;
  EXPECT_NE(r.err.find("no healthy power above any candidate cut-off"), std::string::npos)
      << r.err;
}

TEST_F(CalibCliTest, HeldOutScriptLeavesEachFlightOutAndSummarises) {
  // scripts/heldout (docs/GUIDE.md, "Held-out check") over three flights, one left
  // out at a time, with the faulty flight for recall.
  const std::string script =
      std::string(LOSTPLOT_SOURCE_DIR) + "/scripts/heldout";
  const std::string env = std::string("LOSTPLOT='") + LOSTPLOT_EXE + "' ";
  ASSERT_TRUE(WriteStreamCsv(File("c.csv"), Flight(70, 6, false)).ok());
  auto r = testing::RunCommand(
      env + Q(script) + " -l 1 -c '--per-bin-threshold' -f " + Q(File("f.csv")) +
      " " + Q(File("a.csv")) + " " + Q(File("b.csv")) + " " + Q(File("c.csv")));
  ASSERT_EQ(r.exit_code, 0) << r.err << r.out;
  EXPECT_NE(r.out.find("3 units, 3 splits leaving 1 out; calibrate "
                       "--per-bin-threshold"),
            std::string::npos) << r.out;
  EXPECT_NE(r.out.find("flagged on held-out flights: mean "), std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find("(3 held-out runs)"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("faulty flights (3 splits): recall "), std::string::npos)
      << r.out;
  // Units joined by commas count as one; bad arguments are refused.
  r = testing::RunCommand(env + Q(script) + " " + Q(File("a.csv")) + "," +
                          Q(File("b.csv")) + " " + Q(File("c.csv")));
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.err.find("need more than 2 units, got 2"), std::string::npos)
      << r.err;
  r = testing::RunCommand(env + Q(script) + " -l 1 " + Q(File("a.csv")) + " " +
                          Q(File("nope.csv")));
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.err.find("nope.csv: no such file"), std::string::npos) << r.err;
}

TEST_F(CalibCliTest, CalibrateLeavesOutFaultyWindowsAndReportsErrors) {
  auto r = RunLostplot("calibrate " + Q(File("f.csv")) + " -o " + Q(File("f.yaml")));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  DetectorConfig c;
  ASSERT_TRUE(LoadDetectorConfig(File("f.yaml"), &c).ok());
  EXPECT_GT(c.provenance.excluded_faulty_windows, 100);
  EXPECT_NE(r.out.find(std::to_string(c.provenance.excluded_faulty_windows) +
                       " labelled faulty and left out"),
            std::string::npos) << r.out;
  // Bad command lines: exit 2.
  r = RunLostplot("calibrate " + Q(File("a.csv")) + " --cutoff median -o x.yaml");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("--cutoff 'median'"), std::string::npos) << r.err;
  r = RunLostplot("calibrate " + Q(File("a.csv")) + " --cutoff relative:2");
  EXPECT_EQ(r.exit_code, 2);
  r = RunLostplot("calibrate " + Q(File("a.csv")) + " --fp-rate 0.9");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("--fp-rate"), std::string::npos) << r.err;
  r = RunLostplot("calibrate");
  EXPECT_EQ(r.exit_code, 2);
  // Unreadable input: exit 3, naming it.
  r = RunLostplot("calibrate " + Q(File("none.csv")) + " -o " + Q(File("n.yaml")));
  EXPECT_EQ(r.exit_code, 3);
  EXPECT_NE(r.err.find("none.csv"), std::string::npos) << r.err;
  EXPECT_FALSE(testing::FileExists(File("n.yaml")));
  // Inputs at different rates: exit 3 with both rates.
  ASSERT_TRUE(WriteStreamCsv(File("fast.csv"), Flight(20, 4, false, 200.0)).ok());
  r = RunLostplot("calibrate " + Q(File("a.csv")) + " " + Q(File("fast.csv")) +
                  " -o " + Q(File("n.yaml")));
  EXPECT_EQ(r.exit_code, 3);
  EXPECT_NE(r.err.find("sample rate 200 Hz"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("100 Hz"), std::string::npos) << r.err;
  // An output that cannot be written: exit 5, nothing left behind.
  r = RunLostplot("calibrate " + Q(File("a.csv")) + " -o " + Q(File("no/c.yaml")));
  EXPECT_EQ(r.exit_code, 5);
  EXPECT_FALSE(testing::FileExists(File("no")));
}

TEST_F(CalibCliTest, DetectWritesOneRowPerDecisionAndASummary) {
  const auto r = RunLostplot("detect " + Q(File("f.csv")) + " --config " +
                             Q(File("c.yaml")) + " -o " + Q(File("w.csv")) +
                             " --json " + Q(File("s.json")));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::string csv = testing::ReadText(File("w.csv"));
  EXPECT_EQ(csv.substr(0, csv.find('\n')),
            "t_end,speed_mps,bin,cutoff_hz,score,threshold,flagged,status,label");
  EXPECT_NE(csv.find(",,,,,0,warm-up,"), std::string::npos);
  EXPECT_NE(csv.find(",1,ok,1\n"), std::string::npos);  // a caught fault
  const testing::CsvTable table = testing::ReadCsvTable(File("w.csv"));
  // 8000 samples: 9 warm-up decisions, then (8000 - 100) / 10 + 1 windows.
  EXPECT_EQ(table.rows.size(), 9u + 791u);
  const std::string json = testing::ReadText(File("s.json"));
  for (const char* key : {"\"windows\":791", "\"flagged_fraction\":",
                          "\"events\":[{\"start_s\":", "\"peak_score\":"}) {
    EXPECT_NE(json.find(key), std::string::npos) << key << " in " << json;
  }
  EXPECT_NE(r.err.find("791 windows"), std::string::npos) << r.err;
  // An unlabelled input has no label column.
  const auto plain = RunLostplot("detect -q " + Q(File("a.csv")) + " --config " +
                                 Q(File("c.yaml")));
  ASSERT_EQ(plain.exit_code, 0) << plain.err;
  EXPECT_EQ(plain.out.substr(0, plain.out.find('\n')),
            "t_end,speed_mps,bin,cutoff_hz,score,threshold,flagged,status");
}

TEST_F(CalibCliTest, DetectErrorsAndAtomicOutputs) {
  // Missing or malformed config: exit 4, naming the key.
  auto r = RunLostplot("detect " + Q(File("a.csv")) + " --config " + Q(File("x.yaml")));
  EXPECT_EQ(r.exit_code, 4);
  EXPECT_NE(r.err.find("x.yaml"), std::string::npos) << r.err;
  testing::WriteText(File("bad.yaml"), testing::ReadText(File("c.yaml")) + "colour: red\n");
  r = RunLostplot("detect " + Q(File("a.csv")) + " --config " + Q(File("bad.yaml")));
  EXPECT_EQ(r.exit_code, 4);
  EXPECT_NE(r.err.find("key 'colour': unknown key"), std::string::npos) << r.err;
  // Sample-rate mismatch: exit 4 with both rates.
  ASSERT_TRUE(WriteStreamCsv(File("fast.csv"), Flight(5, 4, false, 200.0)).ok());
  r = RunLostplot("detect " + Q(File("fast.csv")) + " --config " + Q(File("c.yaml")));
  EXPECT_EQ(r.exit_code, 4);
  EXPECT_NE(r.err.find("sample rate 200 Hz does not match the config's 100 Hz"),
            std::string::npos) << r.err;
  // Malformed input: exit 3 with the line.
  testing::WriteText(File("m.csv"), "t,vx,vy,vz\n0,0,0,0\n0.01,zz,0,0\n");
  r = RunLostplot("detect " + Q(File("m.csv")) + " --config " + Q(File("c.yaml")));
  EXPECT_EQ(r.exit_code, 3);
  EXPECT_NE(r.err.find("m.csv:3"), std::string::npos) << r.err;
  // Missing --config: exit 2.
  EXPECT_EQ(RunLostplot("detect " + Q(File("a.csv"))).exit_code, 2);
  // Unwritable output: exit 5, no partial file, no temporary left.
  r = RunLostplot("detect " + Q(File("a.csv")) + " --config " + Q(File("c.yaml")) +
                  " -o " + Q(File("no/w.csv")));
  EXPECT_EQ(r.exit_code, 5);
  EXPECT_FALSE(testing::FileExists(File("no")));
  r = RunLostplot("detect " + Q(File("a.csv")) + " --config " + Q(File("c.yaml")) +
                  " -o " + Q(File("w2.csv")) + " --json " + Q(File("no/s.json")));
  EXPECT_EQ(r.exit_code, 5);
  EXPECT_FALSE(testing::FileExists(File("w2.csv")));
  const auto ls = testing::RunCommand("ls -a " + Q(dir_.path()));
  EXPECT_EQ(ls.out.find(".tmp"), std::string::npos) << ls.out;
}

TEST_F(CalibCliTest, DetectLiveFromStdinFlushesEachDecisionAndSkipsBadLines) {
  // The same stream through stdin, with a malformed line in the middle.
  const std::string text = testing::ReadText(File("a.csv"));
  std::size_t cut = 0;
  for (int i = 0; i < 3001; ++i) cut = text.find('\n', cut) + 1;
  testing::WriteText(File("head.csv"), text.substr(0, cut) + "12.34,oops,0,0\n");
  testing::WriteText(File("tail.csv"), text.substr(cut));
  const auto file = RunLostplot("detect -q " + Q(File("a.csv")) + " --config " +
                                Q(File("c.yaml")));
  ASSERT_EQ(file.exit_code, 0);
  // Decisions of the first part must come out while the input is paused:
  // stamp each output line with the time it arrived.
  const std::string exe = LOSTPLOT_EXE;
  const auto live = testing::RunCommand(
      "{ cat " + Q(File("head.csv")) + "; sleep 1.5; cat " + Q(File("tail.csv")) +
      "; } | " + Q(exe) + " detect - --config " + Q(File("c.yaml")) +
      " --json " + Q(File("live.json")) +
      " | while IFS= read -r line; do echo \"$(date +%s%N) $line\"; done");
  ASSERT_EQ(live.exit_code, 0) << live.err;
  EXPECT_NE(live.err.find("<stdin>:3002"), std::string::npos) << live.err;
  EXPECT_NE(live.err.find("line skipped"), std::string::npos) << live.err;
  // Strip the stamps: the decisions equal the file mode's.
  std::string rows;
  long long first_ns = -1, last_head_ns = -1, last_ns = -1;
  std::size_t begin = 0;
  int n = 0;
  while (begin < live.out.size()) {
    const std::size_t end = live.out.find('\n', begin);
    const std::string line = live.out.substr(begin, end - begin);
    begin = end + 1;
    const std::size_t space = line.find(' ');
    const long long ns = std::stoll(line.substr(0, space));
    rows += line.substr(space + 1) + "\n";
    if (first_ns < 0) first_ns = ns;
    if (n == 300) last_head_ns = ns;  // a decision from the first 30 s
    last_ns = ns;
    ++n;
  }
  EXPECT_EQ(rows, file.out);
  ASSERT_GT(last_head_ns, 0);
  EXPECT_GT(last_ns - last_head_ns, 1.0e9) << "decisions were not flushed";
  EXPECT_NE(testing::ReadText(File("live.json")).find("\"malformed_lines\":1"),
            std::string::npos);
  // Live-mode errors: -o a file (exit 2), wrong rate (exit 4), no header (3).
  auto r = testing::RunCommand("cat " + Q(File("a.csv")) + " | " + Q(exe) +
                               " detect - --config " + Q(File("c.yaml")) +
                               " -o " + Q(File("w.csv")));
  EXPECT_EQ(r.exit_code, 2);
  ASSERT_TRUE(WriteStreamCsv(File("fast.csv"), Flight(5, 4, false, 200.0)).ok());
  r = testing::RunCommand("cat " + Q(File("fast.csv")) + " | " + Q(exe) +
                          " detect - --config " + Q(File("c.yaml")));
  EXPECT_EQ(r.exit_code, 4);
  // At the line where the rate became known (the first 33 samples).
  EXPECT_NE(r.err.find("<stdin>:34: sample rate 200 Hz"), std::string::npos) << r.err;
  r = testing::RunCommand("printf '' | " + Q(exe) + " detect - --config " +
                          Q(File("c.yaml")));
  EXPECT_EQ(r.exit_code, 3);
  EXPECT_NE(r.err.find("no header"), std::string::npos) << r.err;
}

TEST_F(CalibCliTest, EvaluateReportsMetricsEqualToTheDetectorsWindows) {
  const auto r = RunLostplot("evaluate " + Q(File("f.csv")) + " --config " +
                             Q(File("c.yaml")) + " --sweep-cutoff 4,10,25,60" +
                             " --pr-curve " + Q(File("pr.csv")) + " --json " +
                             Q(File("m.json")));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::string json = testing::ReadText(File("m.json"));
  for (const char* key :
       {"\"windows\":", "\"positives\":", "\"precision\":", "\"recall\":",
        "\"f1\":", "\"false_positive_rate\":", "\"pr_auc\":",
        "\"best_f1\":{\"threshold\":", "\"events\":{\"count\":8,\"detected\":",
        "\"median_latency_s\":", "\"p90_latency_s\":",
        "\"sweep\":[{\"rule\":\"fixed\",\"cutoff_hz\":4,\"th_f1\":",
        "{\"rule\":\"relative\",\"cutoff_hz\":null,\"fraction\":0.005",
        "{\"rule\":\"absolute\",\"cutoff_hz\":null,\"power_m2_s2\":1e-05",
        "\"note\":\"above fs/2\""}) {
    EXPECT_NE(json.find(key), std::string::npos) << key << " in " << json;
  }
  // The printed table.
  EXPECT_NE(r.out.find("rule      f_co [Hz]   th_f1"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("relative       0.5%"), std::string::npos) << r.out;
  // pr_auc equals AveragePrecision over detect's scores and labels.
  ASSERT_EQ(RunLostplot("detect -q " + Q(File("f.csv")) + " --config " +
                        Q(File("c.yaml")) + " -o " + Q(File("w.csv")))
                .exit_code,
            0);
  const testing::CsvTable w = testing::ReadCsvTable(File("w.csv"));
  std::vector<double> scores;
  std::vector<int8_t> labels;
  for (const auto& row : w.rows) {
    if (std::isnan(row[w.Column("score")])) continue;
    scores.push_back(row[w.Column("score")]);
    labels.push_back(static_cast<int8_t>(row[w.Column("label")]));
  }
  const double ap = calib::AveragePrecision(scores, labels);
  const auto at = json.find("\"pr_auc\":") + 9;
  EXPECT_NEAR(std::stod(json.substr(at)), ap, 1e-12);
  // The synthetic faults are loud: recall and PR-AUC are high (the default
  // rule 0.77 here, the paper's above 0.8).
  EXPECT_GT(ap, 0.75);
  const auto rec = json.find("\"recall\":") + 9;
  EXPECT_GT(std::stod(json.substr(rec)), 0.7);
  const std::string pr = testing::ReadText(File("pr.csv"));
  EXPECT_EQ(pr.substr(0, pr.find('\n')), "threshold,precision,recall");
  EXPECT_NE(pr.find("\n,1,0\n"), std::string::npos);  // the final point
}

TEST_F(CalibCliTest, EvaluateUsesTruthColumnsAndReportsErrors) {
  // Truth columns instead of a label column.
  VelocityStream s = Flight(40, 5, true);
  s.vx_true_mps = s.vx_mps;
  s.vy_true_mps = s.vy_mps;
  s.vz_true_mps = s.vz_mps;
  for (std::size_t i = 0; i < s.size(); ++i) {
    if (s.label[i] == kLabelFaulty) s.vx_true_mps[i] += 0.5;
  }
  s.label.clear();
  ASSERT_TRUE(WriteStreamCsv(File("t.csv"), s).ok());
  auto r = RunLostplot("evaluate " + Q(File("t.csv")) + " --config " +
                       Q(File("c.yaml")) + " --json -");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("\"positives\":"), std::string::npos) << r.out;
  EXPECT_NE(r.err.find("rule"), std::string::npos);  // table to stderr
  // No labels: exit 3.
  r = RunLostplot("evaluate " + Q(File("a.csv")) + " --config " + Q(File("c.yaml")));
  EXPECT_EQ(r.exit_code, 3);
  EXPECT_NE(r.err.find("no labels"), std::string::npos) << r.err;
  // Missing --config: exit 2; bad config: exit 4; rate mismatch: exit 4.
  EXPECT_EQ(RunLostplot("evaluate " + Q(File("f.csv"))).exit_code, 2);
  EXPECT_EQ(RunLostplot("evaluate " + Q(File("f.csv")) + " --config " +
                        Q(File("none.yaml"))).exit_code, 4);
  ASSERT_TRUE(WriteStreamCsv(File("fast.csv"), Flight(5, 4, true, 200.0)).ok());
  r = RunLostplot("evaluate " + Q(File("fast.csv")) + " --config " + Q(File("c.yaml")));
  EXPECT_EQ(r.exit_code, 4);
  EXPECT_NE(r.err.find("200 Hz"), std::string::npos) << r.err;
  // Unwritable JSON: exit 5, nothing left.
  r = RunLostplot("evaluate " + Q(File("f.csv")) + " --config " + Q(File("c.yaml")) +
                  " --json " + Q(File("no/m.json")));
  EXPECT_EQ(r.exit_code, 5);
  EXPECT_FALSE(testing::FileExists(File("no")));
  EXPECT_EQ(RunLostplot("evaluate " + Q(File("f.csv")) + " --config " +
                        Q(File("c.yaml")) + " --sweep-cutoff 4,x").exit_code, 2);
}

TEST_F(CalibCliTest, LabelFromTruthAndFromConsensus) {
  VelocityStream s = Flight(10, 6, false);
  s.vx_true_mps = s.vx_mps;
  s.vy_true_mps = s.vy_mps;
  s.vz_true_mps = s.vz_mps;
  for (std::size_t i = 300; i < 500; ++i) s.vx_true_mps[i] += 0.5;
  ASSERT_TRUE(WriteStreamCsv(File("truth.csv"), s).ok());
  auto r = RunLostplot("label " + Q(File("truth.csv")) + " --truth -o " +
                       Q(File("labelled.csv")));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  VelocityStream labelled;
  ASSERT_TRUE(ReadStreamCsv(File("labelled.csv"), &labelled).ok());
  ASSERT_EQ(labelled.label.size(), s.size());
  EXPECT_EQ(labelled.label[299], kLabelHealthy);
  EXPECT_EQ(labelled.label[300], kLabelFaulty);
  EXPECT_EQ(labelled.label[499], kLabelFaulty);
  EXPECT_EQ(labelled.label[500], kLabelHealthy);
  EXPECT_TRUE(labelled.has_truth());
  EXPECT_NE(r.err.find("200 faulty"), std::string::npos) << r.err;
  // No truth columns: exit 3.
  r = RunLostplot("label " + Q(File("a.csv")) + " --truth");
  EXPECT_EQ(r.exit_code, 3);
  EXPECT_NE(r.err.find("no truth columns"), std::string::npos) << r.err;

  // Consensus: three estimators at 100, 50 and 100 Hz; the second is off by
  // 1 m/s during seconds 5-7 of its flight.
  VelocityStream a = Flight(20, 7, false), b, c = a;
  for (std::size_t i = 0; i < a.size(); i += 2) {
    const bool off = a.t_s[i] >= 10.0 && a.t_s[i] < 12.0;
    b.Append(a.t_s[i] + 0.001, a.vx_mps[i] + (off ? 1.0 : 0.0), a.vy_mps[i],
             a.vz_mps[i]);
  }
  ASSERT_TRUE(WriteStreamCsv(File("ea.csv"), a).ok());
  ASSERT_TRUE(WriteStreamCsv(File("eb.csv"), b).ok());
  ASSERT_TRUE(WriteStreamCsv(File("ec.csv"), c).ok());
  r = RunLostplot("label --consensus " + Q(File("ea.csv")) + " " + Q(File("eb.csv")) +
                  " " + Q(File("ec.csv")) + " -o " + Q(File("la.csv")) + " -o " +
                  Q(File("lb.csv")) + " -o " + Q(File("lc.csv")));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  VelocityStream lb;
  ASSERT_TRUE(ReadStreamCsv(File("lb.csv"), &lb).ok());
  int faulty = 0;
  for (std::size_t i = 0; i < lb.size(); ++i) {
    if (lb.label[i] == kLabelFaulty) {
      ++faulty;
      EXPECT_GE(lb.t_s[i], 9.95);
      EXPECT_LT(lb.t_s[i], 12.05);
    }
  }
  EXPECT_NEAR(faulty, 100, 6);  // 2 s at 50 Hz
  EXPECT_TRUE(testing::FileExists(File("la.csv")));
  EXPECT_TRUE(testing::FileExists(File("lc.csv")));
  // Usage errors: exit 2.
  EXPECT_EQ(RunLostplot("label --consensus " + Q(File("ea.csv")) + " " +
                        Q(File("eb.csv")) + " -o x -o y").exit_code, 2);
  r = RunLostplot("label --consensus " + Q(File("ea.csv")) + " " + Q(File("eb.csv")) +
                  " " + Q(File("ec.csv")) + " -o " + Q(File("only.csv")));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_FALSE(testing::FileExists(File("only.csv")));
  EXPECT_EQ(RunLostplot("label " + Q(File("truth.csv"))).exit_code, 2);
  EXPECT_EQ(RunLostplot("label " + Q(File("truth.csv")) + " --truth --consensus " +
                        Q(File("ea.csv"))).exit_code, 2);
}

TEST(CalibCliHelpTest, EverySubcommandDocumentsItsFlags) {
  const struct {
    const char* command;
    std::vector<const char*> flags;
  } cases[] = {
      {"calibrate", {"--name", "--cutoff", "--fp-rate", "--bin-width",
                     "--per-bin-threshold", "--rate", "--window-s", "--hop-s",
                     "--nperseg", "--speed-model", "-o"}},
      {"detect", {"--config", "-o", "--json"}},
      {"evaluate", {"--config", "--sweep-cutoff", "--pr-curve", "--json"}},
      {"label", {"--truth", "--consensus", "-o"}},
  };
  for (const auto& c : cases) {
    const auto r = RunLostplot(std::string(c.command) + " --help");
    EXPECT_EQ(r.exit_code, 0) << c.command;
    for (const char* flag : c.flags) {
      EXPECT_NE(r.out.find(flag), std::string::npos) << c.command << " " << flag;
    }
  }
}

}  // namespace
}  // namespace lostplot
