// `lostplot serve` end to end: three estimators at 30, 100 and 200 Hz
// interleaved (one faulted) over stdin and over UDP on 127.0.0.1, decisions
// against `lostplot detect`; self-calibration against `lostplot calibrate`;
// bad commands, a failing reload, floods, a killed and restarted service,
// and the README's Service example.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <string>
#include <vector>

#include "lostplot/detector/detector_config.h"
#include "lostplot/base/number_format.h"
#include "serve_test_util.h"
#include "synthetic_streams.h"
#include "test_util.h"

namespace lostplot::testing {
namespace {

struct Estimator {
  std::string name;
  double rate_hz;
  VelocityStream stream;    // what is served
  std::string stream_path;  // its CSV
  std::string config_path;  // calibrated on other healthy data
};

std::string Exe() { return std::string("'") + LOSTPLOT_EXE + "'"; }

// Calibrates `name` at `rate_hz` from a healthy stream into dir/name.yaml.
std::string CalibrateHealthy(const TempDir& dir, const std::string& name, double rate_hz,
                             unsigned seed) {
  SyntheticSpec spec;
  spec.rate_hz = rate_hz;
  spec.duration_s = 90.0;
  spec.seed = seed;
  const std::string healthy = dir.File(name + "_healthy.csv");
  WriteText(healthy, StreamCsv(MakeSyntheticStream(spec)));
  const std::string config = dir.File(name + ".yaml");
  const CommandResult r =
      RunLostplot("calibrate -q '" + healthy + "' --name " + name + " -o '" + config + "'");
  EXPECT_EQ(r.exit_code, 0) << r.err;
  return config;
}

std::vector<Estimator> MakeEstimators(const TempDir& dir) {
  std::vector<Estimator> e = {{"rovio", 30.0, {}, "", ""},
                              {"dlio", 100.0, {}, "", ""},
                              {"rio", 200.0, {}, "", ""}};
  for (std::size_t i = 0; i < e.size(); ++i) {
    SyntheticSpec spec;
    spec.rate_hz = e[i].rate_hz;
    spec.duration_s = 40.0;
    spec.seed = 100 + static_cast<unsigned>(i);
    if (e[i].name == "dlio") {
      spec.fault_start_s = 20.0;
      spec.fault_end_s = 28.0;
    }
    e[i].stream = MakeSyntheticStream(spec);
    e[i].stream_path = dir.File(e[i].name + ".csv");
    WriteText(e[i].stream_path, StreamCsv(e[i].stream));
    e[i].config_path = CalibrateHealthy(dir, e[i].name, e[i].rate_hz, 200 + i);
  }
  return e;
}

// Every sample of every estimator, in time order, as service lines.
std::vector<std::string> Interleave(const std::vector<Estimator>& estimators) {
  struct Item {
    double t;
    std::size_t e, i;
  };
  std::vector<Item> items;
  for (std::size_t e = 0; e < estimators.size(); ++e) {
    for (std::size_t i = 0; i < estimators[e].stream.size(); ++i) {
      items.push_back({estimators[e].stream.t_s[i], e, i});
    }
  }
  std::stable_sort(items.begin(), items.end(),
                   [](const Item& a, const Item& b) { return a.t < b.t; });
  std::vector<std::string> lines;
  for (const Item& it : items) {
    lines.push_back(ServiceLine(estimators[it.e].name, estimators[it.e].stream, it.i));
  }
  return lines;
}

std::string ServiceYaml(const std::vector<Estimator>& estimators, const std::string& input,
                        const std::string& per_estimator = "") {
  std::string yaml = "schema_version: 1\ninput:\n" + input + "estimators:\n";
  for (const Estimator& e : estimators) {
    yaml += "  - name: " + e.name + "\n    config: " + e.config_path + "\n" + per_estimator;
  }
  return yaml;
}

std::vector<std::string> SplitCsv(const std::string& line) {
  std::vector<std::string> f;
  std::size_t start = 0;
  while (true) {
    const auto comma = line.find(',', start);
    f.push_back(line.substr(start, comma - start));
    if (comma == std::string::npos) return f;
    start = comma + 1;
  }
}

// Compares serve's decisions of `name` with `lostplot detect` over the
// estimator's stream, window for window; returns the count compared.
std::size_t ExpectSameAsDetect(const std::string& serve_out, const Estimator& e,
                               const std::string& config_path) {
  const CommandResult d =
      RunLostplot("detect -q '" + e.stream_path + "' --config '" + config_path + "'");
  EXPECT_EQ(d.exit_code, 0) << d.err;
  std::vector<std::string> rows = Lines(d.out);
  rows.erase(rows.begin());  // header
  const std::vector<std::string> served = LinesOf(serve_out, "decision", e.name);
  EXPECT_EQ(served.size(), rows.size()) << e.name;
  const std::size_t n = std::min(served.size(), rows.size());
  int mismatches = 0;
  for (std::size_t i = 0; i < n && mismatches < 5; ++i) {
    const std::vector<std::string> f = SplitCsv(rows[i]);
    const std::string score = JsonField(served[i], "score_m2_s2");
    const bool same = JsonField(served[i], "t") == f[0] &&
                      (score == "null" ? f[4].empty() : score == f[4]) &&
                      JsonField(served[i], "flagged") == (f[6] == "1" ? "true" : "false") &&
                      JsonField(served[i], "status") == f[7];
    if (!same) {
      ++mismatches;
      ADD_FAILURE() << e.name << " window " << i << ": serve " << served[i] << " vs detect "
                    << rows[i];
    }
  }
  return n;
}

TEST(ServeCliTest, StdinThreeEstimatorsMatchDetectWindowForWindow) {
  TempDir dir;
  const std::vector<Estimator> estimators = MakeEstimators(dir);
  std::string input;
  for (const std::string& line : Interleave(estimators)) input += line;
  input += "!status\n";
  WriteText(dir.File("in.txt"), input);
  WriteText(dir.File("service.yaml"),
            ServiceYaml(estimators, "  on_full: block\n",
                        "    stale_timeout_s: 30\n    hysteresis: {degrade_after: 3, "
                        "recover_after: 10}\n"));
  const CommandResult r = RunCommand(Exe() + " serve --config '" + dir.File("service.yaml") +
                                     "' < '" + dir.File("in.txt") + "'");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  for (const Estimator& e : estimators) {
    EXPECT_GT(ExpectSameAsDetect(r.out, e, e.config_path), 350u) << e.name;
  }
  // The faulted estimator degrades during its fault and recovers after it.
  const std::vector<std::string> states = LinesOf(r.out, "state", "dlio");
  bool degraded_in_fault = false, recovered_after = false;
  for (const std::string& s : states) {
    const double t = std::stod(JsonField(s, "t"));
    if (JsonField(s, "to") == "degraded" && t >= 20.0 && t < 28.0) degraded_in_fault = true;
    if (JsonField(s, "to") == "healthy" && t >= 28.0) recovered_after = true;
  }
  EXPECT_TRUE(degraded_in_fault) << r.out.substr(0, 2000);
  EXPECT_TRUE(recovered_after);
  const std::vector<std::string> status = LinesOf(r.out, "status");
  ASSERT_FALSE(status.empty());
  EXPECT_EQ(JsonField(status.front(), "dropped"), "0");
  EXPECT_EQ(JsonField(status.front(), "malformed"), "0");
  EXPECT_TRUE(LinesOf(r.out, "error").empty()) << r.out.substr(0, 1000);
}

TEST(ServeCliTest, UdpOnLoopbackMatchesDetectAndReportsStale) {
  TempDir dir;
  const std::vector<Estimator> estimators = MakeEstimators(dir);
  std::vector<Estimator> served = estimators;
  served.push_back({"silent", 100.0, {}, "", estimators[1].config_path});
  WriteText(dir.File("service.yaml"),
            ServiceYaml(served, "  source: udp\n  udp_port: 0\n  queue_capacity: 100000\n",
                        "    stale_timeout_s: 0.3\n"));
  Background serve(Exe() + " serve --config '" + dir.File("service.yaml") + "' > '" +
                   dir.File("out.jsonl") + "' 2> '" + dir.File("err.txt") + "'");
  const std::string start = WaitForText(dir.File("out.jsonl"), "\"udp_port\":", 10.0);
  const std::string port_text = JsonField(Lines(start).at(0), "udp_port");
  ASSERT_FALSE(port_text.empty() || port_text == "null") << start << ReadText(dir.File("err.txt"));
  UdpSender sender(std::stoi(port_text));
  // Batches of lines per datagram, paced so that the socket never overflows.
  const std::vector<std::string> lines = Interleave(estimators);
  std::string datagram;
  int sent = 0;
  for (std::size_t i = 0; i < lines.size(); ++i) {
    datagram += lines[i];
    if (datagram.size() > 1200 || i + 1 == lines.size()) {
      sender.Send(datagram);
      datagram.clear();
      if (++sent % 20 == 0) std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
  }
  // The silent estimator went stale; a sample brings it back.
  std::string out = WaitForText(dir.File("out.jsonl"), "\"estimator\":\"silent\",\"t\":null,\"from\":\"healthy\",\"to\":\"stale\"", 10.0);
  sender.Send("silent,1,0,0,0\n");
  out = WaitForText(dir.File("out.jsonl"), "\"from\":\"stale\",\"to\":\"healthy\"", 10.0);
  sender.Send("!status\n");
  out = WaitForText(dir.File("out.jsonl"), "\"type\":\"status\"", 10.0);
  serve.Signal(SIGTERM);
  EXPECT_EQ(serve.Wait(10.0), 0) << ReadText(dir.File("err.txt"));
  out = ReadText(dir.File("out.jsonl"));
  const std::vector<std::string> status = LinesOf(out, "status");
  ASSERT_FALSE(status.empty()) << out.substr(0, 1000);
  EXPECT_EQ(JsonField(status.front(), "dropped"), "0");
  EXPECT_EQ(JsonField(status.front(), "lines"), std::to_string(lines.size() + 2));
  for (const Estimator& e : estimators) {
    EXPECT_GT(ExpectSameAsDetect(out, e, e.config_path), 350u) << e.name;
  }
  EXPECT_FALSE(LinesOf(out, "state", "silent").empty());
}

// The learned config of the serve run against `lostplot calibrate` on the
// same stream(s): the same table and cut-offs (the detectable rule reads its
// tail statistics at the histogram's grid in both), the threshold within
// the bound.
void ExpectMatchesCalibrate(const std::string& learned_path, const std::string& calibrate_args,
                            double bound) {
  DetectorConfig learned, reference;
  Status s = LoadDetectorConfig(learned_path, &learned);
  ASSERT_TRUE(s.ok()) << s.message();
  TempDir dir;
  const CommandResult r = RunLostplot("calibrate -q " + calibrate_args + " -o '" +
                                      dir.File("c.yaml") + "'");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  s = LoadDetectorConfig(dir.File("c.yaml"), &reference);
  ASSERT_TRUE(s.ok()) << s.message();
  ASSERT_EQ(learned.bins.size(), reference.bins.size());
  for (std::size_t b = 0; b < learned.bins.size(); ++b) {
    EXPECT_EQ(learned.bins[b].cutoff_hz, reference.bins[b].cutoff_hz) << "bin " << b;
    EXPECT_EQ(learned.bins[b].healthy_windows, reference.bins[b].healthy_windows) << "bin " << b;
  }
  EXPECT_EQ(learned.threshold_pooling, reference.threshold_pooling);
  EXPECT_EQ(learned.pooling_flights, reference.pooling_flights);
  const double diff = learned.threshold_m2_s2 / reference.threshold_m2_s2 - 1.0;
  EXPECT_LE(std::fabs(diff), bound);
  std::printf("[ learn ] cut-off %g Hz (calibrate %g Hz), threshold %.6g vs calibrate %.6g: "
              "relative difference %.3g (bound %.3g), %s over %lld flights\n",
              learned.bins[0].cutoff_hz, reference.bins[0].cutoff_hz, learned.threshold_m2_s2,
              reference.threshold_m2_s2, diff, bound,
              ThresholdPoolingName(learned.threshold_pooling),
              static_cast<long long>(learned.pooling_flights));
}

TEST(ServeCliTest, SelfCalibrationMatchesCalibrateAndSwitchesWithoutLoss) {
  TempDir dir;
  const std::string initial = CalibrateHealthy(dir, "a", 100.0, 5);
  // Two healthy flights, the second 1000 s later (a dropout between them).
  SyntheticSpec spec;
  spec.rate_hz = 100.0;
  spec.duration_s = 60.0;
  spec.seed = 31;
  const VelocityStream flight1 = MakeSyntheticStream(spec);
  spec.seed = 32;
  spec.t0_s = 1000.0;
  const VelocityStream flight2 = MakeSyntheticStream(spec);
  WriteText(dir.File("f1.csv"), StreamCsv(flight1));
  WriteText(dir.File("f2.csv"), StreamCsv(flight2));
  // `!flight` between them: two flights to the next-flight rule, as
  // calibrate's two inputs.
  // After learning: a third flight, with the commit in the middle of it.
  spec.seed = 33;
  spec.t0_s = 2000.0;
  spec.duration_s = 30.0;
  const VelocityStream flight3 = MakeSyntheticStream(spec);
  WriteText(dir.File("f3.csv"), StreamCsv(flight3));
  std::string input = "!healthy,a,on\n";
  for (std::size_t i = 0; i < flight1.size(); ++i) input += ServiceLine("a", flight1, i);
  input += "!flight,a\n";
  for (std::size_t i = 0; i < flight2.size(); ++i) input += ServiceLine("a", flight2, i);
  input += "!healthy,a,off\n";
  const std::size_t commit_at = 1234;
  for (std::size_t i = 0; i < flight3.size(); ++i) {
    input += ServiceLine("a", flight3, i);
    if (i == commit_at) input += "!commit,a\n";
  }
  WriteText(dir.File("in.txt"), input);
  WriteText(dir.File("service.yaml"),
            "schema_version: 1\ninput:\n  on_full: block\nestimators:\n  - name: a\n"
            "    config: a.yaml\n    learned_config: a.learned.yaml\n    stale_timeout_s: 60\n"
            "    learn:\n      enabled: true\n      stats: a.stats\n");
  const CommandResult r = RunCommand(Exe() + " serve --config '" + dir.File("service.yaml") +
                                     "' < '" + dir.File("in.txt") + "'");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::vector<std::string> commits = LinesOf(r.out, "commit", "a");
  ASSERT_EQ(commits.size(), 1u) << r.out.substr(0, 3000);
  EXPECT_NEAR(std::stod(JsonField(commits[0], "relative_error_bound")), 0.0116, 1e-4);
  const double bound = std::stod(JsonField(commits[0], "threshold_error_bound"));
  EXPECT_NEAR(bound, 0.0116, 1e-4);  // The pooling factor's threshold included.
  EXPECT_EQ(JsonField(commits[0], "out_of_range_quantiles"), "0");
  EXPECT_EQ(JsonField(commits[0], "marginal_cutoff_bins"), "0");
  EXPECT_EQ(JsonField(commits[0], "threshold_pooling"), "next_flight");
  EXPECT_EQ(JsonField(commits[0], "pooling_flights"), "2");
  ExpectMatchesCalibrate(dir.File("a.learned.yaml"),
                         "'" + dir.File("f1.csv") + "' '" + dir.File("f2.csv") + "'", bound);
  // Provenance: the learned flight time and windows per bin.
  const std::string learned_text = ReadText(dir.File("a.learned.yaml"));
  EXPECT_NE(learned_text.find("live:a (learned 120 s of flight"), std::string::npos);
  EXPECT_NE(ReadText(dir.File("a.stats")).find("lostplot_calibration_stats 2"), std::string::npos);
  // The switch: decisions after it equal detect's with the learned config.
  const std::vector<std::string> configs = LinesOf(r.out, "config", "a");
  ASSERT_EQ(configs.size(), 2u);
  EXPECT_EQ(JsonField(configs[1], "reason"), "commit");
  const std::string switch_t = JsonField(configs[1], "after_t");
  EXPECT_EQ(switch_t, FormatNumber(flight3.t_s[commit_at]));
  const CommandResult d = RunLostplot("detect -q '" + dir.File("f3.csv") + "' --config '" +
                                      dir.File("a.learned.yaml") + "'");
  ASSERT_EQ(d.exit_code, 0) << d.err;
  std::vector<std::string> rows = Lines(d.out);
  std::vector<std::string> expected;
  for (std::size_t i = 1; i < rows.size(); ++i) {
    if (std::stod(SplitCsv(rows[i])[0]) > flight3.t_s[commit_at]) expected.push_back(rows[i]);
  }
  std::vector<std::string> after;
  for (const std::string& line : LinesOf(r.out, "decision", "a")) {
    const double t = std::stod(JsonField(line, "t"));
    if (t > flight3.t_s[commit_at] && t >= 2000.0) after.push_back(line);
  }
  ASSERT_EQ(after.size(), expected.size());
  ASSERT_GT(after.size(), 100u);
  for (std::size_t i = 0; i < after.size(); ++i) {
    const std::vector<std::string> f = SplitCsv(expected[i]);
    EXPECT_EQ(JsonField(after[i], "t"), f[0]) << i;
    EXPECT_EQ(JsonField(after[i], "status"), f[7]) << i;
    EXPECT_EQ(JsonField(after[i], "flagged"), f[6] == "1" ? "true" : "false") << i;
    const double score = std::stod(JsonField(after[i], "score_m2_s2"));
    EXPECT_NEAR(score, std::stod(f[4]), 1e-12 * std::stod(f[4])) << i;
  }
}

TEST(ServeCliTest, LearnFlagLearnsTheWholeRunAndCommitsAtTheEnd) {
  TempDir dir;
  CalibrateHealthy(dir, "a", 200.0, 6);
  SyntheticSpec spec;
  spec.rate_hz = 200.0;
  spec.duration_s = 80.0;
  spec.seed = 41;
  const VelocityStream flight = MakeSyntheticStream(spec);
  WriteText(dir.File("f.csv"), StreamCsv(flight));
  std::string input;
  for (std::size_t i = 0; i < flight.size(); ++i) input += ServiceLine("a", flight, i);
  WriteText(dir.File("in.txt"), input);
  WriteText(dir.File("service.yaml"),
            "schema_version: 1\ninput:\n  on_full: block\nestimators:\n  - name: a\n"
            "    config: a.yaml\n    learned_config: a.learned.yaml\n    stale_timeout_s: 60\n");
  const CommandResult r = RunCommand(Exe() + " serve --learn --config '" +
                                     dir.File("service.yaml") + "' < '" + dir.File("in.txt") + "'");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::vector<std::string> commits = LinesOf(r.out, "commit", "a");
  ASSERT_EQ(commits.size(), 1u);
  // One flight: the windows' quantile, and the commit line says why.
  EXPECT_EQ(JsonField(commits[0], "threshold_pooling"), "windows");
  EXPECT_NE(JsonField(commits[0], "pooling_note").find("fewer than two flights"),
            std::string::npos) << commits[0];
  ExpectMatchesCalibrate(dir.File("a.learned.yaml"), "'" + dir.File("f.csv") + "'",
                         std::stod(JsonField(commits[0], "threshold_error_bound")));
}

TEST(ServeCliTest, BadCommandsAndAFailingReloadKeepTheServiceRunning) {
  TempDir dir;
  const std::string config_a = CalibrateHealthy(dir, "a", 100.0, 7);
  const std::string config_200 = CalibrateHealthy(dir, "b", 200.0, 8);
  WriteText(dir.File("broken.yaml"), "schema_version: 1\nsample_rate_hz: -5\n");
  SyntheticSpec spec;
  spec.rate_hz = 100.0;
  spec.duration_s = 20.0;
  spec.seed = 51;
  const VelocityStream flight = MakeSyntheticStream(spec);
  Estimator e{"a", 100.0, flight, dir.File("f.csv"), config_a};
  WriteText(e.stream_path, StreamCsv(flight));
  std::string input;
  const char* bad[] = {"!fly,a",          "!healthy,zzz,on", "!healthy,a,maybe",
                       "!healthy,a,on",   "!commit,a",       "!reload,a," /* empty path */,
                       "!status,now",     "{\"cmd\":\"commit\"}",
                       "a,1,2",           "zzz,1,0,0,0",     "a,nan,0,0,0"};
  for (std::size_t i = 0; i < flight.size(); ++i) {
    input += ServiceLine("a", flight, i);
    if (i == 500) {
      for (const char* line : bad) input += std::string(line) + "\n";
      input += "!reload,a," + dir.File("missing.yaml") + "\n";
      input += "!reload,a," + dir.File("broken.yaml") + "\n";
      input += "!reload,a," + config_200 + "\n";
      input += ServiceLine("a", flight, i - 3);  // out of order
      input += std::string(700, 'x') + "\n";      // too long
    }
  }
  input += "!status\n";
  WriteText(dir.File("in.txt"), input);
  WriteText(dir.File("service.yaml"),
            "schema_version: 1\ninput:\n  on_full: block\nestimators:\n  - name: a\n    config: " +
                config_a + "\n    stale_timeout_s: 60\n");
  const CommandResult r = RunCommand(Exe() + " serve --config '" + dir.File("service.yaml") +
                                     "' < '" + dir.File("in.txt") + "'");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::vector<std::string> errors = LinesOf(r.out, "error");
  std::map<std::string, int> kinds;
  for (const std::string& line : errors) ++kinds[JsonField(line, "kind")];
  EXPECT_EQ(kinds["malformed"], 8) << r.out.substr(0, 4000);  // 6 bad lines + nan + too long
  EXPECT_EQ(kinds["command"], 2);   // unknown estimator; a cannot learn
  EXPECT_EQ(kinds["commit"], 1);    // commit without learning
  EXPECT_EQ(kinds["unknown_estimator"], 1);
  EXPECT_EQ(kinds["reload"], 3);    // missing, invalid, other sample rate
  EXPECT_EQ(kinds["out_of_order"], 1);
  bool names_key = false, keeps_old = false;
  for (const std::string& line : errors) {
    const std::string message = JsonField(line, "message");
    if (message.find("sample_rate_hz") != std::string::npos) names_key = true;
    if (message.find("keeping " + config_a) != std::string::npos) keeps_old = true;
  }
  EXPECT_TRUE(names_key);
  EXPECT_TRUE(keeps_old);
  // Nothing changed the decisions: still detect's with the original config.
  EXPECT_GT(ExpectSameAsDetect(r.out, e, config_a), 150u);
  const std::vector<std::string> status = LinesOf(r.out, "status");
  ASSERT_FALSE(status.empty());
  EXPECT_EQ(JsonField(status.front(), "config"), config_a);
  EXPECT_EQ(JsonField(status.front(), "switches"), "0");
}

TEST(ServeCliTest, FloodsAreBoundedAndCounted) {
  TempDir dir;
  const std::string config_a = CalibrateHealthy(dir, "a", 100.0, 9);
  std::string input;
  const int n = 200000;
  for (int i = 0; i < n; ++i) {
    input += "a," + std::to_string(i * 0.01) + ",0.5,0.01,0\n";
  }
  WriteText(dir.File("flood.txt"), input);
  WriteText(dir.File("service.yaml"),
            "schema_version: 1\nemit_decisions: false\ninput:\n  queue_capacity: 4\n"
            "  on_full: drop\nestimators:\n  - name: a\n    config: " + config_a +
                "\n    stale_timeout_s: 60\n");
  // Over stdin with a drop policy: the reader outruns the detectors.
  const CommandResult r = RunCommand(Exe() + " serve --config '" + dir.File("service.yaml") +
                                     "' < '" + dir.File("flood.txt") + "'");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::vector<std::string> status = LinesOf(r.out, "status");
  ASSERT_FALSE(status.empty()) << r.out;
  const long received = std::stol(JsonField(status.back(), "received"));
  const long dropped = std::stol(JsonField(status.back(), "dropped"));
  const long lines = std::stol(JsonField(status.back(), "lines"));
  EXPECT_EQ(received, n);
  EXPECT_GT(dropped, 0);
  EXPECT_EQ(lines + dropped, received);
  std::printf("[ flood ] stdin: %ld lines, %ld handled, %ld dropped (queue of 4)\n", received,
              lines, dropped);

  // Over UDP, one line per datagram as fast as possible.
  WriteText(dir.File("udp.yaml"),
            "schema_version: 1\nemit_decisions: false\ninput:\n  source: udp\n  udp_port: 0\n"
            "  queue_capacity: 4\nestimators:\n  - name: a\n    config: " + config_a +
                "\n    stale_timeout_s: 60\n");
  Background serve(Exe() + " serve --config '" + dir.File("udp.yaml") + "' > '" +
                   dir.File("udp.jsonl") + "'");
  const std::string start = WaitForText(dir.File("udp.jsonl"), "\"udp_port\":", 10.0);
  UdpSender sender(std::stoi(JsonField(Lines(start).at(0), "udp_port")));
  for (int i = 0; i < 50000; ++i) sender.Send("a," + std::to_string(i * 0.01) + ",0.5,0.01,0\n");
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  sender.Send("!status\n");
  const std::string out = WaitForText(dir.File("udp.jsonl"), "\"type\":\"status\"", 10.0);
  serve.Signal(SIGTERM);
  EXPECT_EQ(serve.Wait(10.0), 0);
  const std::vector<std::string> udp_status = LinesOf(ReadText(dir.File("udp.jsonl")), "status");
  ASSERT_FALSE(udp_status.empty()) << out;
  const long udp_received = std::stol(JsonField(udp_status.back(), "received"));
  const long udp_dropped = std::stol(JsonField(udp_status.back(), "dropped"));
  EXPECT_EQ(std::stol(JsonField(udp_status.back(), "lines")) + udp_dropped, udp_received);
  EXPECT_GT(udp_received, 0);
  std::printf("[ flood ] udp: 50000 sent, %ld received, %ld dropped by the queue\n",
              udp_received, udp_dropped);
}

TEST(ServeCliTest, KilledAndRestartedServiceKeepsTheLastWrittenConfig) {
  TempDir dir;
  CalibrateHealthy(dir, "a", 100.0, 10);
  WriteText(dir.File("service.yaml"),
            "schema_version: 1\ninput:\n  source: udp\n  udp_port: 0\nestimators:\n  - name: a\n"
            "    config: a.yaml\n    learned_config: a.learned.yaml\n    stale_timeout_s: 60\n"
            "    learn: {enabled: true}\n");
  SyntheticSpec spec;
  spec.rate_hz = 100.0;
  spec.duration_s = 40.0;
  spec.seed = 61;
  const VelocityStream flight = MakeSyntheticStream(spec);
  std::string learned;
  {
    Background serve(Exe() + " serve --config '" + dir.File("service.yaml") + "' > '" +
                     dir.File("out1.jsonl") + "'");
    const std::string start = WaitForText(dir.File("out1.jsonl"), "\"udp_port\":", 10.0);
    UdpSender sender(std::stoi(JsonField(Lines(start).at(0), "udp_port")));
    sender.Send("!healthy,a,on\n");
    std::string datagram;
    for (std::size_t i = 0; i < flight.size(); ++i) {
      datagram += ServiceLine("a", flight, i);
      if (datagram.size() > 1200) {
        sender.Send(datagram);
        datagram.clear();
        std::this_thread::sleep_for(std::chrono::microseconds(200));
      }
    }
    sender.Send(datagram);
    sender.Send("!commit,a\n");
    WaitForText(dir.File("out1.jsonl"), "\"type\":\"commit\"", 10.0);
    learned = ReadText(dir.File("a.learned.yaml"));
    ASSERT_FALSE(learned.empty());
    // Commits over and over while the process is killed.
    for (int i = 0; i < 40; ++i) sender.Send("!commit,a\n");
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
    serve.Signal(SIGKILL);
    serve.Wait(10.0);
  }
  // The file is whole: some commit's output, as valid as the first one.
  DetectorConfig config, first;
  Status status = LoadDetectorConfig(dir.File("a.learned.yaml"), &config);
  ASSERT_TRUE(status.ok()) << status.message();
  ASSERT_TRUE(ParseDetectorConfig(learned, "first", &first).ok());
  EXPECT_EQ(config.threshold_m2_s2, first.threshold_m2_s2);
  EXPECT_EQ(config.bins.size(), first.bins.size());
  // A restart uses the learned config.
  Background again(Exe() + " serve --config '" + dir.File("service.yaml") + "' > '" +
                   dir.File("out2.jsonl") + "'");
  const std::string out = WaitForText(dir.File("out2.jsonl"), "\"type\":\"config\"", 10.0);
  again.Signal(SIGTERM);
  EXPECT_EQ(again.Wait(10.0), 0);
  const std::vector<std::string> configs = LinesOf(out, "config", "a");
  ASSERT_FALSE(configs.empty()) << out;
  EXPECT_EQ(JsonField(configs[0], "path"), dir.File("a.learned.yaml"));
}

TEST(ServeCliTest, MemoryIsFixedAfterStart) {
  // GIVEN three learning estimators at 200 Hz, WHEN the service takes 1 s
  // and then 5 min of their input, THEN its peak memory is the same.
  TempDir dir;
  const std::string config = CalibrateHealthy(dir, "c", 200.0, 11);
  std::string yaml = "schema_version: 1\ninput: {on_full: block}\nestimators:\n";
  for (const char* name : {"a", "b", "c"}) {
    yaml += std::string("  - name: ") + name + "\n    config: " + config +
            "\n    stale_timeout_s: 600\n    learn: {enabled: true}\n";
  }
  WriteText(dir.File("service.yaml"), yaml);
  SyntheticSpec spec;
  spec.rate_hz = 200.0;
  spec.duration_s = 300.0;
  spec.seed = 81;
  const VelocityStream s = MakeSyntheticStream(spec);
  std::string input = "!healthy,*,on\n", short_input;
  for (std::size_t i = 0; i < s.size(); ++i) {
    for (const char* name : {"a", "b", "c"}) input += ServiceLine(name, s, i);
    if (i == 200) short_input = input;
  }
  WriteText(dir.File("short.txt"), short_input + "!status\n");
  WriteText(dir.File("long.txt"), input + "!status\n");
  long rss_kb[2] = {0, 0};
  for (int run = 0; run < 2; ++run) {
    Background serve(Exe() + " serve --config '" + dir.File("service.yaml") + "' < '" +
                     dir.File(run == 0 ? "short.txt" : "long.txt") + "' > '" +
                     dir.File("out.jsonl") + "'");
    ASSERT_EQ(serve.Wait(60.0, &rss_kb[run]), 0);
  }
  const std::vector<std::string> status = LinesOf(ReadText(dir.File("out.jsonl")), "status");
  ASSERT_FALSE(status.empty());
  EXPECT_EQ(JsonField(status.back(), "lines"), std::to_string(3 * s.size() + 2));
  std::printf("[ memory ] peak RSS after 1 s of input %ld kB, after 5 min %ld kB\n", rss_kb[0],
              rss_kb[1]);
  EXPECT_GT(rss_kb[0], 3 * 15000);  // the three estimators' statistics
  EXPECT_LE(rss_kb[1], rss_kb[0] + 1024);
}

TEST(ServeCliTest, ReadmeServiceExampleRuns) {
  const std::string readme = ReadText(std::string(LOSTPLOT_SOURCE_DIR) + "/README.md");
  const auto section = readme.find("## Service");
  ASSERT_NE(section, std::string::npos) << "README has no Service section";
  const auto begin = readme.find("```sh\n", section);
  const auto end = readme.find("```\n", begin + 6);
  ASSERT_NE(begin, std::string::npos);
  const std::string script = readme.substr(begin + 6, end - begin - 6);
  TempDir dir;
  SyntheticSpec spec;
  spec.rate_hz = 100.0;
  spec.duration_s = 60.0;
  spec.seed = 71;
  WriteText(dir.File("healthy.csv"), StreamCsv(MakeSyntheticStream(spec)));
  spec.seed = 72;
  spec.fault_start_s = 30.0;
  spec.fault_end_s = 40.0;
  WriteText(dir.File("flight.csv"), StreamCsv(MakeSyntheticStream(spec)));
  WriteText(dir.File("example.sh"), "set -e\n" + script);
  std::string exe_dir = LOSTPLOT_EXE;
  exe_dir = exe_dir.substr(0, exe_dir.find_last_of('/'));
  const CommandResult r = RunCommand("cd '" + dir.path() + "' && PATH='" + exe_dir +
                                     "':$PATH sh example.sh");
  ASSERT_EQ(r.exit_code, 0) << r.err << r.out;
  EXPECT_FALSE(LinesOf(r.out, "state", "dlio").empty()) << r.out.substr(0, 2000);
  EXPECT_FALSE(LinesOf(ReadText(dir.File("learn.jsonl")), "commit", "dlio").empty());
  EXPECT_EQ(JsonField(LinesOf(r.out, "config", "dlio").at(0), "path"), "dlio.learned.yaml");
  EXPECT_FALSE(LinesOf(r.out, "status").empty());
}

}  // namespace
}  // namespace lostplot::testing
