// Hostile input (issue 20), end to end through the lostplot executable and
// serve's stdin: a diverged estimator's absurd numbers, pipes read once,
// live streams at the wrong rate, duplicate YAML keys, faults after the
// flight, non-positive campaign durations, options without effect,
// truncated binary logs, raw bytes and byte-order marks, unknown
// subcommands. Each case asserts the exit code, that the message names the
// file, line or key and the value, and that no existing file changed.
//
// LOSTPLOT_UNDER_TEST=/path/to/lostplot runs the cases against another
// build (for example main's, to count the cases it fails).
#include <gtest/gtest.h>

#include <sys/stat.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <map>
#include <regex>
#include <string>
#include <vector>

#include "lostplot/base/number_format.h"
#include "service/serve_test_util.h"
#include "service/synthetic_streams.h"
#include "test_util.h"

namespace lostplot::testing {
namespace {

std::string Exe() {
  const char* other = std::getenv("LOSTPLOT_UNDER_TEST");
  return std::string("'") + (other != nullptr && *other ? other : LOSTPLOT_EXE) + "'";
}

// Runs lostplot with `arguments`; stdin from `stdin_file` (or /dev/null).
CommandResult Lp(const std::string& arguments, const std::string& stdin_file = "") {
  return RunCommand(Exe() + " " + arguments + " <'" +
                    (stdin_file.empty() ? std::string("/dev/null") : stdin_file) + "'");
}

std::string Q(const std::string& path) { return "'" + path + "'"; }

// Remembers the content of files (or their absence) and checks that
// nothing changed.
class Unchanged {
 public:
  explicit Unchanged(std::vector<std::string> paths) : paths_(std::move(paths)) {
    for (const std::string& p : paths_) before_[p] = State(p);
  }
  void Check() const {
    for (const std::string& p : paths_) {
      EXPECT_EQ(State(p), before_.at(p)) << p << " changed";
    }
  }

 private:
  static std::string State(const std::string& path) {
    struct stat info;
    if (::stat(path.c_str(), &info) != 0) return "<absent>";
    if (S_ISDIR(info.st_mode)) return "<folder>";
    return ReadText(path);
  }
  std::vector<std::string> paths_;
  std::map<std::string, std::string> before_;
};

void ExpectMessage(const CommandResult& r, int exit_code,
                   const std::vector<std::string>& parts) {
  EXPECT_EQ(r.exit_code, exit_code) << r.err;
  for (const std::string& part : parts) {
    EXPECT_NE(r.err.find(part), std::string::npos) << "no '" << part << "' in: " << r.err;
  }
  // Never a crash, never hundreds of digits.
  EXPECT_EQ(r.err.find("internal error"), std::string::npos) << r.err;
  EXPECT_FALSE(std::regex_search(r.err, std::regex("[0-9]{25}"))) << r.err;
}

// A 100 Hz healthy stream (40 s), its config, and a service config.
class HostileInput : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new TempDir();
    SyntheticSpec spec;
    spec.duration_s = 40.0;
    spec.seed = 7;
    stream_ = new VelocityStream(MakeSyntheticStream(spec));
    WriteText(File("healthy.csv"), StreamCsv(*stream_));
    const CommandResult r = RunCommand(std::string("'") + LOSTPLOT_EXE + "' calibrate -q " +
                                       Q(File("healthy.csv")) + " --name dlio -o " +
                                       Q(File("dlio.yaml")));
    ASSERT_EQ(r.exit_code, 0) << r.err;
    WriteText(File("service.yaml"),
              "schema_version: 1\ninput: {on_full: block}\nestimators:\n"
              "  - name: dlio\n    config: " + File("dlio.yaml") + "\n");
  }
  static void TearDownTestSuite() {
    delete stream_;
    delete dir_;
  }
  static std::string File(const std::string& name) { return dir_->File(name); }

  // The healthy CSV with line `line` (1-based, header is line 1) replaced.
  static std::string WithLine(int line, const std::string& text) {
    std::vector<std::string> lines = Lines(StreamCsv(*stream_));
    lines[line - 1] = text;
    std::string out;
    for (const std::string& l : lines) out += l + "\n";
    return out;
  }

  // Service input lines of every `every`-th sample of the 100 Hz stream
  // (100 / every Hz) with from_s <= t < to_s.
  static std::string ServiceLines(int every, double to_s, double from_s = 0.0) {
    std::string out;
    for (std::size_t i = 0; i < stream_->size() && stream_->t_s[i] < to_s; i += every) {
      if (stream_->t_s[i] >= from_s) out += ServiceLine("dlio", *stream_, i);
    }
    return out;
  }

  static TempDir* dir_;
  static VelocityStream* stream_;
};
TempDir* HostileInput::dir_ = nullptr;
VelocityStream* HostileInput::stream_ = nullptr;

// 1. A diverged estimator's 1e20 m/s: no crash; an input error naming the
// file, line, column and value, in every command, nothing written.
TEST_F(HostileInput, AbsurdVelocityIsAnInputErrorInEveryCommand) {
  const std::string bad = File("diverged.csv");
  WriteText(bad, WithLine(1001, "9.99,1e20,0,0"));
  const std::string out = File("out.keep");
  WriteText(out, "keep\n");
  Unchanged files({bad, out, File("dlio.yaml")});
  const std::vector<std::string> where = {bad + ":1001:", "column 'vx'", "1e+20", "10000"};
  for (const std::string& command :
       {"calibrate -q " + Q(bad) + " -o " + Q(out),
        "calibrate -q " + Q(bad) + " --speed-model -o " + Q(out),
        "evaluate -q " + Q(bad) + " --config " + Q(File("dlio.yaml")) + " --json " + Q(out),
        "evaluate -q " + Q(bad) + " --config " + Q(File("dlio.yaml")) + " --baselines --json " +
            Q(out),
        "psd -q " + Q(bad) + " -o " + Q(out), "psd -q --sliding " + Q(bad) + " -o " + Q(out),
        "detect -q " + Q(bad) + " --config " + Q(File("dlio.yaml")) + " -o " + Q(out),
        "report -q " + Q(bad) + " --config " + Q(File("dlio.yaml")) + " -o " + Q(out)}) {
    SCOPED_TRACE(command);
    const CommandResult r = Lp(command);
    if (r.exit_code == 6) continue;  // report without its front end
    ExpectMessage(r, 3, where);
  }
  files.Check();
}

// The range is configurable: --max-speed 5 refuses a 6 m/s sample that the
// default accepts.
TEST_F(HostileInput, MaxSpeedIsConfigurable) {
  const std::string fast = File("fast.csv");
  WriteText(fast, WithLine(501, "4.99,6,0,0"));
  EXPECT_EQ(Lp("psd -q " + Q(fast)).exit_code, 0);
  ExpectMessage(Lp("psd -q --max-speed 5 " + Q(fast)), 3,
                {fast + ":501:", "column 'vx'", "6 m/s", "[-5, 5]"});
  ExpectMessage(Lp("psd -q --max-speed -1 " + Q(fast)), 2, {"--max-speed"});
}

// Values beyond a double are said to be so (not "non-numeric"); times in
// nanoseconds are out of the physical range.
TEST_F(HostileInput, OutOfDoubleRangeAndNanosecondTimes) {
  const std::string huge = File("huge.csv");
  WriteText(huge, WithLine(12, "0.11,1e400,0,0"));
  ExpectMessage(Lp("psd -q " + Q(huge)), 3,
                {huge + ":12:", "column 'vx'", "'1e400'", "beyond the range of a double"});
  const std::string ns = File("ns.csv");
  WriteText(ns, "t,vx,vy,vz\n1700000000000000000,0,0,0\n");
  ExpectMessage(Lp("psd -q " + Q(ns)), 3, {ns + ":2:", "column 't'", "1.7e+18"});
  const std::string big = File("big.csv");
  WriteText(big, WithLine(3, "0.02,1.7976931348623157e308,0,0"));
  ExpectMessage(Lp("calibrate -q " + Q(big)), 3, {big + ":3:", "1.79769e+308"});
}

// 1, live: `detect -` and `serve` go on with a counted "invalid" decision.
TEST_F(HostileInput, LiveAbsurdVelocityGivesAnInvalidDecision) {
  const std::string in = File("live_bad.csv");
  WriteText(in, WithLine(1501, "14.99,1e20,0,0"));
  const std::string json = File("live.json");
  const CommandResult r =
      Lp("detect - --config " + Q(File("dlio.yaml")) + " --json " + Q(json), in);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.err.find("<stdin>:1501:"), std::string::npos) << r.err;
  EXPECT_NE(r.out.find(",invalid"), std::string::npos);
  EXPECT_NE(ReadText(json).find("\"invalid_decisions\":1"), std::string::npos) << ReadText(json);

  std::string lines = ServiceLines(1, 20.0);
  const std::size_t at = lines.find("dlio,10,");
  ASSERT_NE(at, std::string::npos);
  lines.insert(at, "dlio,9.995,1e20,0,0\n");
  WriteText(File("serve_bad.txt"), lines + "!status\n");
  const CommandResult s =
      Lp("serve --config " + Q(File("service.yaml")), File("serve_bad.txt"));
  ASSERT_EQ(s.exit_code, 0) << s.err;
  const auto errors = LinesOf(s.out, "error");
  ASSERT_EQ(errors.size(), 1u) << s.out.substr(0, 2000);
  EXPECT_EQ(JsonField(errors[0], "kind"), "invalid");
  EXPECT_EQ(JsonField(errors[0], "line"), "1001");
  const auto status = LinesOf(s.out, "status");
  ASSERT_FALSE(status.empty());
  EXPECT_EQ(JsonField(status.back(), "invalid"), "1");
  EXPECT_GT(LinesOf(s.out, "decision").size(), 150u);  // it went on
}

// 2. A FIFO is read once: a slow writer neither hangs nor garbles it.
TEST_F(HostileInput, NamedPipesAreReadOnce) {
  const CommandResult want = Lp("psd -q " + Q(File("healthy.csv")));
  ASSERT_EQ(want.exit_code, 0) << want.err;
  const std::string fifo = File("pipe.csv");
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  const CommandResult got = RunCommand("(sleep 1; cat " + Q(File("healthy.csv")) + " > " +
                                       Q(fifo) + ") & timeout 10 " + Exe() + " psd -q " +
                                       Q(fifo) + "; wait");
  ASSERT_EQ(got.exit_code, 0) << got.err;
  EXPECT_EQ(got.out, want.out);
  const CommandResult inspect = RunCommand("(cat " + Q(File("healthy.csv")) + " > " + Q(fifo) +
                                           ") & timeout 10 " + Exe() + " inspect " + Q(fifo) +
                                           "; wait");
  ASSERT_EQ(inspect.exit_code, 0) << inspect.err;
  EXPECT_NE(inspect.out.find("samples: 4000"), std::string::npos) << inspect.out;
  // Standard input as a file name, too (where the machine has /dev/stdin: a
  // bare chroot's own /dev may not).
  if (access("/dev/stdin", R_OK) != 0) {
    std::printf("[ skip ] /dev/stdin is absent here: not read as a file name\n");
  } else {
    const CommandResult stdin_psd = Lp("psd -q /dev/stdin", File("healthy.csv"));
    ASSERT_EQ(stdin_psd.exit_code, 0) << stdin_psd.err;
    EXPECT_EQ(stdin_psd.out, want.out);
  }
}

// 3. `detect -` at the wrong rate (file mode refuses it, exit 4): an error
// line naming the line and both rates, every decision "wrong_rate" (not
// scored) while it lasts, the stream goes on to its end, and exit 4 at the
// end; the JSON counts them. The right rate has none.
TEST_F(HostileInput, LiveDetectReportsTheWrongRateAndGoesOn) {
  const std::vector<std::string> rows = Lines(StreamCsv(*stream_));
  for (int every : {10, 2, 1}) {
    SCOPED_TRACE(every);
    std::string csv = "t,vx,vy,vz\n";
    for (std::size_t i = 0; i < stream_->size(); i += every) csv += rows[i + 1] + "\n";
    const std::string in = File("slow.csv");
    WriteText(in, csv);
    const std::string json = File("slow.json");
    const CommandResult file = Lp("detect -q " + Q(in) + " --config " + Q(File("dlio.yaml")));
    const CommandResult live =
        Lp("detect - --config " + Q(File("dlio.yaml")) + " --json " + Q(json), in);
    const auto decisions = Lines(live.out);
    ASSERT_GT(decisions.size(), 10u) << live.err;
    // It went on to the end of the stream.
    const std::size_t last = (stream_->size() - 1) / every * every;
    const double last_t = stream_->t_s[last];
    const double end_t = std::stod(decisions.back().substr(0, decisions.back().find(',')));
    EXPECT_GT(end_t, last_t - 0.11) << decisions.back();
    int wrong = 0, scored = 0;
    for (const std::string& d : decisions) {
      wrong += d.find(",,,,,0,wrong_rate") != std::string::npos;
      scored += d.find(",ok") != std::string::npos || d.find(",extrapolated") != std::string::npos;
    }
    if (every == 1) {
      EXPECT_EQ(file.exit_code, 0) << file.err;
      EXPECT_EQ(live.exit_code, 0) << live.err;
      EXPECT_EQ(wrong, 0);
      EXPECT_GT(scored, 300);
      EXPECT_NE(ReadText(json).find("\"wrong_rate_decisions\":0"), std::string::npos);
      continue;
    }
    EXPECT_EQ(file.exit_code, 4) << file.err;
    ExpectMessage(live, 4,
                  {"lostplot: error: <stdin>:", "sample rate " + std::to_string(100 / every) + " Hz",
                   "config's 100 Hz", "'wrong_rate'",
                   std::to_string(wrong) + " decisions were 'wrong_rate'"});
    // The error line names the line where the rate became known: after 32
    // intervals (33 samples, the header is line 1).
    EXPECT_NE(live.err.find("<stdin>:34: sample rate"), std::string::npos) << live.err;
    EXPECT_EQ(scored, 0);
    EXPECT_GT(wrong, 0);
    EXPECT_NE(ReadText(json).find("\"wrong_rate_decisions\":" + std::to_string(wrong)),
              std::string::npos)
        << ReadText(json);
  }
}

// A stream whose rate changes: 100 Hz, then 50 Hz from 15 s, then 100 Hz
// from 25 s. Scored before, wrong_rate within about 1.25 x 32 samples of
// the change, scored again after; exit 4 at the end.
TEST_F(HostileInput, LiveDetectFollowsARateChange) {
  const std::vector<std::string> rows = Lines(StreamCsv(*stream_));
  std::string csv = "t,vx,vy,vz\n";
  int line = 1, slow_from_line = 0;
  for (std::size_t i = 0; i < stream_->size(); ++i) {
    const double t = stream_->t_s[i];
    if (t >= 15.0 && t < 25.0 && i % 2 == 1) continue;
    csv += rows[i + 1] + "\n";
    ++line;
    if (slow_from_line == 0 && t >= 15.0) slow_from_line = line;
  }
  const std::string in = File("change.csv");
  WriteText(in, csv);
  const CommandResult r = Lp("detect - --config " + Q(File("dlio.yaml")), in);
  EXPECT_EQ(r.exit_code, 4) << r.err;
  const std::regex error("<stdin>:([0-9]+): sample rate 50 Hz does not match the config's 100 Hz");
  std::smatch m;
  ASSERT_TRUE(std::regex_search(r.err, m, error)) << r.err;
  const int at = std::stoi(m[1]);
  EXPECT_GT(at, slow_from_line);
  EXPECT_LE(at, slow_from_line + 41);
  EXPECT_NE(r.err.find("sample rate 100 Hz matches the config's again"), std::string::npos)
      << r.err;
  int ok_before = 0, wrong_between = 0, ok_between = 0, ok_after = 0, wrong_after = 0;
  for (const std::string& d : Lines(r.out)) {
    if (d.empty() || d[0] == 't') continue;
    const double t = std::stod(d.substr(0, d.find(',')));
    const bool ok = d.find(",ok") != std::string::npos || d.find(",extrapolated") != std::string::npos;
    const bool wrong = d.find(",wrong_rate") != std::string::npos;
    if (t < 15.0) ok_before += ok;
    if (t > 16.0 && t < 25.0) {
      wrong_between += wrong;
      ok_between += ok;
    }
    if (t > 27.0) {
      ok_after += ok;
      wrong_after += wrong;
    }
  }
  EXPECT_GT(ok_before, 100);
  EXPECT_GT(wrong_between, 40);  // a decision every 10 samples, 0.2 s at 50 Hz
  EXPECT_EQ(ok_between, 0);
  EXPECT_GT(ok_after, 100);
  EXPECT_EQ(wrong_after, 0);
}

// 2. Non-finite live samples: `detect -` and `serve` give an "invalid"
// decision per sample (counted in the JSON and the status), name the line,
// and go on; a non-finite time is a malformed line (reported, counted).
TEST_F(HostileInput, LiveNonFiniteVelocityGivesInvalidDecisions) {
  std::vector<std::string> lines = Lines(StreamCsv(*stream_));
  lines[1501 - 1] = "14.99,nan,0,0";
  lines[2001 - 1] = "19.99,0,-inf,0";
  lines[2501 - 1] = "24.99,0,0,1e400";
  lines[3001 - 1] = "29.99,0,0,2e4";
  lines[3501 - 1] = "nan,0,0,0";
  std::string csv;
  for (const std::string& l : lines) csv += l + "\n";
  const std::string in = File("live_nan.csv");
  WriteText(in, csv);
  const std::string json = File("live_nan.json");
  const CommandResult r =
      Lp("detect - --config " + Q(File("dlio.yaml")) + " --json " + Q(json), in);
  ExpectMessage(r, 0,
                {"<stdin>:1501: velocity (nan, 0, 0) m/s is not finite: decision 'invalid'",
                 "<stdin>:2001: velocity (0, -inf, 0) m/s is not finite",
                 "<stdin>:2501: velocity (0, 0, inf) m/s is not finite",
                 "<stdin>:3001: velocity (0, 0, 20000) m/s is outside the physical range",
                 "<stdin>:3501:", "column 't'", "(line skipped)"});
  int invalid = 0;
  for (const std::string& d : Lines(r.out)) invalid += d.find(",,,,,0,invalid") != std::string::npos;
  EXPECT_EQ(invalid, 4);
  const std::string summary = ReadText(json);
  EXPECT_NE(summary.find("\"invalid_decisions\":4"), std::string::npos) << summary;
  EXPECT_NE(summary.find("\"malformed_lines\":1"), std::string::npos) << summary;
  EXPECT_NE(summary.find("\"rejected_samples\":0"), std::string::npos) << summary;
  EXPECT_GT(Lines(r.out).size(), 350u);  // it went on

  // serve: CSV nan and inf, JSON null.
  std::string service_lines = ServiceLines(1, 20.0);
  for (const auto& [at, bad] :
       {std::make_pair(std::string("dlio,5,"), std::string("dlio,4.995,nan,0,0\n")),
        std::make_pair(std::string("dlio,10,"), std::string("dlio,9.995,0,inf,0\n")),
        std::make_pair(std::string("dlio,15,"),
                       std::string("{\"estimator\":\"dlio\",\"t\":14.995,\"vx\":null,"
                                   "\"vy\":0,\"vz\":0}\n"))}) {
    const std::size_t where = service_lines.find(at);
    ASSERT_NE(where, std::string::npos) << at;
    service_lines.insert(where, bad);
  }
  WriteText(File("serve_nan.txt"), service_lines + "!status\n");
  const CommandResult s = Lp("serve --config " + Q(File("service.yaml")), File("serve_nan.txt"));
  ASSERT_EQ(s.exit_code, 0) << s.err;
  const auto errors = LinesOf(s.out, "error");
  ASSERT_EQ(errors.size(), 3u) << s.out.substr(0, 2000);
  for (const std::string& e : errors) {
    EXPECT_EQ(JsonField(e, "kind"), "invalid") << e;
    EXPECT_NE(e.find("is not finite; decision 'invalid'"), std::string::npos) << e;
  }
  EXPECT_EQ(JsonField(errors[0], "line"), "501");
  int invalid_decisions = 0;
  for (const std::string& d : LinesOf(s.out, "decision")) {
    invalid_decisions += JsonField(d, "status") == "invalid";
  }
  EXPECT_EQ(invalid_decisions, 3);
  const auto status = LinesOf(s.out, "status");
  ASSERT_FALSE(status.empty());
  EXPECT_EQ(JsonField(status.back(), "invalid"), "3");
  EXPECT_EQ(JsonField(status.back(), "malformed"), "0");
  EXPECT_EQ(JsonField(status.back(), "health"), "healthy");
}

// 3. `serve` at the wrong rate: an error line and the health wrong_rate,
// never healthy by default; the right rate is never flagged so.
TEST_F(HostileInput, ServeChecksTheRate) {
  for (int every : {10, 2, 1}) {
    SCOPED_TRACE(every);
    WriteText(File("rate.txt"), ServiceLines(every, 20.0) + "!status\n");
    const CommandResult s = Lp("serve --config " + Q(File("service.yaml")), File("rate.txt"));
    ASSERT_EQ(s.exit_code, 0) << s.err;
    const auto errors = LinesOf(s.out, "error");
    const auto status = LinesOf(s.out, "status");
    ASSERT_FALSE(status.empty());
    if (every == 1) {
      EXPECT_TRUE(errors.empty()) << errors[0];
      EXPECT_EQ(JsonField(status.back(), "health"), "healthy");
      continue;
    }
    ASSERT_EQ(errors.size(), 1u) << s.out.substr(0, 3000);
    EXPECT_EQ(JsonField(errors[0], "kind"), "rate");
    EXPECT_NE(errors[0].find("sample rate " + std::to_string(100 / every) + " Hz"),
              std::string::npos)
        << errors[0];
    EXPECT_GT(std::stoll(JsonField(errors[0], "line")), 0);
    EXPECT_EQ(JsonField(status.back(), "health"), "wrong_rate");
    // Every decision after the error is wrong_rate (not scored), counted.
    const std::size_t error_at = s.out.find(errors[0]);
    int wrong = 0;
    for (const std::string& d : LinesOf(s.out.substr(error_at), "decision")) {
      EXPECT_EQ(JsonField(d, "status"), "wrong_rate") << d;
      EXPECT_EQ(JsonField(d, "score_m2_s2"), "null") << d;
      ++wrong;
    }
    EXPECT_GT(wrong, 0);
    EXPECT_EQ(JsonField(status.back(), "wrong_rate"), std::to_string(wrong));
    bool changed = false;
    for (const std::string& h : LinesOf(s.out, "state")) {
      changed = changed || JsonField(h, "to") == "wrong_rate";
    }
    EXPECT_TRUE(changed) << s.out.substr(0, 3000);
  }
}

// 4. A key given twice is an error naming both lines.
TEST_F(HostileInput, DuplicateYamlKeysNameBothLines) {
  std::string config = ReadText(File("dlio.yaml"));
  config += "estimator: other\n";
  const int last = static_cast<int>(Lines(config).size());
  int first = 0;
  const auto lines = Lines(config);
  for (std::size_t i = 0; i < lines.size(); ++i) {
    if (lines[i].rfind("estimator:", 0) == 0) {
      first = static_cast<int>(i) + 1;
      break;
    }
  }
  ASSERT_GT(first, 0);
  const std::string twice = File("twice.yaml");
  WriteText(twice, config);
  ExpectMessage(Lp("detect -q " + Q(File("healthy.csv")) + " --config " + Q(twice)), 4,
                {twice, "key 'estimator' given twice",
                 "lines " + std::to_string(first) + " and " + std::to_string(last)});
  // Nested keys, in the service config.
  const std::string service = File("service_twice.yaml");
  WriteText(service, "schema_version: 1\ninput:\n  on_full: block\n  on_full: drop\n"
                     "estimators:\n  - name: dlio\n    config: " + File("dlio.yaml") + "\n");
  ExpectMessage(Lp("serve --config " + Q(service)), 4,
                {service, "key 'input.on_full' given twice", "lines 3 and 4"});
}

// 6. Faults that start after the flight are refused, naming the fault file.
TEST_F(HostileInput, FaultsAfterTheFlightAreRefused) {
  const std::string root = LOSTPLOT_SOURCE_DIR;
  const std::string out = File("sim.csv");
  Unchanged files({out});
  ExpectMessage(Lp("simulate --scenario " + Q(root + "/configs/sim/hover.yaml") + " --fault " +
                    Q(root + "/configs/faults/spikes.yaml") + " --duration 10 -o " + Q(out)),
                4, {root + "/configs/faults/spikes.yaml: line ", "fault 'spikes'", "start_s 12",
                    "duration_s 10", "no fault would act"});
  files.Check();
  // One of two after the end: the run goes on, with a warning naming it.
  const CommandResult r = Lp("simulate -q --scenario " + Q(root + "/configs/sim/hover.yaml") +
                             " --fault " + Q(root + "/configs/faults/spikes.yaml") +
                             " --duration 20 -o " + Q(out));
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.err.find("spikes.yaml: line 17: fault 'spikes' starts at 22 s"), std::string::npos)
      << r.err;
}

// 7. A campaign group's duration_s must be positive; an error in a run
// names the campaign (and what it set) before the scenario; nothing is
// written.
TEST_F(HostileInput, CampaignDurationsAndErrorsNameTheCampaign) {
  const std::string root = LOSTPLOT_SOURCE_DIR;
  const std::string out = File("campaign_out");
  Unchanged files({out});
  for (const char* duration : {"-5", "0"}) {
    const std::string campaign = File("neg.yaml");
    WriteText(campaign, "schema_version: 1\ngroups:\n  - scenarios: [" + root +
                            "/configs/sim/hover.yaml]\n    duration_s: " + duration + "\n");
    ExpectMessage(Lp("campaign --config " + Q(campaign) + " -o " + Q(out)), 4,
                  {campaign + ": line 4: key 'groups[0].duration_s'", "must be positive",
                   duration});
  }
  const std::string campaign = File("short.yaml");
  WriteText(campaign, "schema_version: 1\ngroups:\n  - scenarios: [" + root +
                          "/configs/sim/hover.yaml]\n    duration_s: 3\n");
  const CommandResult r = Lp("campaign --config " + Q(campaign) + " -o " + Q(out));
  ExpectMessage(r, 4, {campaign + ": line 3: group 0 (which sets duration_s 3)", "duration_s"});
  EXPECT_EQ(r.err.find(campaign), r.err.find(": error: ") + 9) << r.err;
  // Faults after the flight that the campaign's duration cut off.
  const std::string cut = File("cut.yaml");
  WriteText(cut, "schema_version: 1\ngroups:\n  - scenarios: [" + root +
                     "/configs/sim/hover.yaml]\n    faults: [" + root +
                     "/configs/faults/spikes.yaml]\n    duration_s: 10\n");
  ExpectMessage(Lp("campaign --config " + Q(cut) + " -o " + Q(out)), 4,
                {cut + ": line 3: group 0 (which sets duration_s 10)", "start_s 12"});
  files.Check();
}

// Every run is checked before anything is written: a second scenario whose
// airframe does not load leaves no streams behind.
TEST_F(HostileInput, CampaignChecksEveryRunBeforeWriting) {
  const std::string root = LOSTPLOT_SOURCE_DIR;
  WriteText(File("broken.xml"), "<mujoco><worldbody><body name='body'>\n");
  std::string scenario = ReadText(root + "/configs/sim/hover.yaml");
  scenario = std::regex_replace(scenario, std::regex("airframe: x500"),
                                "airframe: " + File("broken.xml"));
  scenario = std::regex_replace(scenario, std::regex("name: hover"), "name: broken");
  WriteText(File("broken.yaml"), scenario);
  const std::string campaign = File("two.yaml");
  WriteText(campaign, "schema_version: 1\ngroups:\n  - scenarios: [" + root +
                          "/configs/sim/hover.yaml, " + File("broken.yaml") +
                          "]\n    duration_s: 8\n");
  const std::string out = File("two_out");
  Unchanged files({out});
  const CommandResult r = Lp("campaign --config " + Q(campaign) + " -o " + Q(out));
  EXPECT_NE(r.exit_code, 0);
  EXPECT_TRUE(r.exit_code == 4 || r.exit_code == 3) << r.err;
  EXPECT_NE(r.err.find("broken"), std::string::npos) << r.err;
  files.Check();
}

// Options that would have no effect are refused before anything runs.
TEST_F(HostileInput, OptionsWithoutEffectAreRefused) {
  const std::string out = File("noeffect.csv");
  const std::string stats = File("noeffect.stats");
  Unchanged files({out, stats});
  ExpectMessage(Lp("psd " + Q(File("healthy.csv")) + " --band 10:40 -o " + Q(out)), 2,
                {"--band", "--sliding"});
  ExpectMessage(Lp("psd --tail-hz 4 " + Q(File("healthy.csv")) + " -o " + Q(out)), 2,
                {"--tail-hz", "--sliding"});
  ExpectMessage(Lp("calibrate " + Q(File("healthy.csv")) + " -o " + Q(out) + " --stats-out " +
                    Q(stats)),
                2, {"--stats-out", "--output"});
  ExpectMessage(Lp("evaluate " + Q(File("healthy.csv")) + " --config " + Q(File("dlio.yaml")) +
                    " --json " + Q(out) + " --healthy " + Q(File("healthy.csv"))),
                2, {"--healthy", "--baselines"});
  files.Check();
}

// A truncated binary log is an input error (3), not a command-line one.
TEST_F(HostileInput, TruncatedBinaryLogsAreInputErrors) {
  const std::string root = LOSTPLOT_SOURCE_DIR;
  for (const char* seed : {"ulog/valid.ulg", "dataflash/valid.bin"}) {
    const std::string data = ReadText(root + "/tests/readers/fuzz_corpus/" + seed);
    ASSERT_GT(data.size(), 400u) << seed;
    for (std::size_t cut : {std::size_t{16}, std::size_t{100}, data.size() / 3}) {
      SCOPED_TRACE(std::string(seed) + " cut at " + std::to_string(cut));
      const std::string path = File(std::string("cut") + (seed[0] == 'u' ? ".ulg" : ".bin"));
      WriteText(path, data.substr(0, cut));
      const CommandResult r = Lp("psd -q " + Q(path));
      EXPECT_EQ(r.exit_code, 3) << r.err;
      EXPECT_NE(r.err.find(path), std::string::npos) << r.err;
    }
  }
  // A real log cut after its definitions, before any velocity message: the
  // log holds no velocity, which is the input's fault (was exit 2).
  const std::string real = SharedDataPath("px4_ulog_pyulog/sample_log_small.ulg");
  if (!FileExists(real)) {
    std::printf("[  SKIPPED ] %s absent: the real-log truncation case is left out\n",
                real.c_str());
    return;
  }
  const std::string data = ReadText(real);
  for (std::size_t cut : {std::size_t{61500}, std::size_t{64500}}) {
    const std::string path = File("real_cut.ulg");
    WriteText(path, data.substr(0, cut));
    ExpectMessage(Lp("psd -q " + Q(path)), 3, {path, "no topic holds velocity"});
  }
}

// Raw bytes are escaped in messages; a byte-order mark is named.
TEST_F(HostileInput, RawBytesAreEscapedAndBomIsNamed) {
  const std::string raw = File("raw.csv");
  WriteText(raw, "t,vx,vy,vz\n0,\x1b[31mred\x07,0,0\n");
  const CommandResult r = Lp("psd -q " + Q(raw));
  ExpectMessage(r, 3, {raw + ":2:", "column 'vx'", "\\x1B[31mred\\x07"});
  EXPECT_EQ(r.err.find('\x1b'), std::string::npos);
  EXPECT_EQ(r.err.find('\x07'), std::string::npos);
  const std::string bom = File("bom.csv");
  WriteText(bom, "\xEF\xBB\xBFt,vx,vy,vz\n0,0,0,0\n0.01,0,0,0\n");
  const CommandResult b = Lp("psd -q " + Q(bom));
  ExpectMessage(b, 3, {bom + ":1:", "missing column 't'", "byte-order mark", "\\xEF\\xBB\\xBF"});
}

// Range messages are short (no 309-digit largest double).
TEST_F(HostileInput, RangeMessagesAreShort) {
  const std::string root = LOSTPLOT_SOURCE_DIR;
  ExpectMessage(Lp("psd --rate -1 " + Q(File("healthy.csv"))), 2, {"--rate", "'-1'"});
  ExpectMessage(Lp("calibrate --rate 0 " + Q(File("healthy.csv"))), 2, {"--rate", "'0'"});
  ExpectMessage(Lp("simulate --scenario " + Q(root + "/configs/sim/hover.yaml") +
                    " --duration -5 -o " + Q(File("never.csv"))),
                2, {"--duration", "'-5'"});
  EXPECT_FALSE(FileExists(File("never.csv")));
  const std::string yaml = File("huge.yaml");
  std::string config = ReadText(File("dlio.yaml"));
  config = std::regex_replace(config, std::regex("sample_rate_hz: [0-9.]+"),
                              "sample_rate_hz: 1e400", std::regex_constants::format_first_only);
  WriteText(yaml, config);
  ExpectMessage(Lp("detect -q " + Q(File("healthy.csv")) + " --config " + Q(yaml)), 4,
                {yaml + ": line ", "sample_rate_hz", "beyond the range of a double"});
}

// A header as the last line without a newline (found by fuzz_smoke_test:
// an unsigned underflow reserved 2^64 samples, exit 1).
TEST_F(HostileInput, HeaderWithoutNewlineIsNoData) {
  const std::string header = File("header_only.csv");
  WriteText(header, "t,vx,vy,vz");
  ExpectMessage(Lp("psd -q " + Q(header)), 3, {header, "no data"});
}

// Integers read from a statistics file are range-checked before any
// conversion (issue 20): `merge` names the file, line, key and value.
TEST_F(HostileInput, StatisticsIntegersAreRangeChecked) {
  const std::string stats = File("good.stats");
  ASSERT_EQ(Lp("calibrate -q " + Q(File("healthy.csv")) + " --stats-out " + Q(stats)).exit_code, 0);
  const std::vector<std::string> lines = Lines(ReadText(stats));
  for (const auto& [key, value] : {std::make_pair(std::string("psd_bins"), std::string("1e300")),
                                   std::make_pair(std::string("windows"), std::string("nan")),
                                   std::make_pair(std::string("speed_bins"), std::string("-3")),
                                   std::make_pair(std::string("segment_length"), std::string("2.5"))}) {
    SCOPED_TRACE(key);
    std::string text;
    int at = 0;
    for (std::size_t i = 0; i < lines.size(); ++i) {
      const bool hit = lines[i].rfind(key + " ", 0) == 0;
      if (hit) at = static_cast<int>(i) + 1;
      text += (hit ? key + " " + value : lines[i]) + "\n";
    }
    ASSERT_GT(at, 0);
    const std::string bad = File("bad.stats");
    WriteText(bad, text);
    ExpectMessage(Lp("merge " + Q(bad) + " -o " + Q(File("merged.yaml"))), 3,
                  {bad + ": line " + std::to_string(at) + ": key '" + key + "'",
                   "expected a whole number", "'" + value + "'"});
  }
  EXPECT_FALSE(FileExists(File("merged.yaml")));
}

// Unknown subcommands are named as such.
TEST_F(HostileInput, UnknownSubcommandIsNamed) {
  ExpectMessage(Lp("frobnicate x.csv"), 2, {"unknown subcommand 'frobnicate'", "calibrate"});
  ExpectMessage(Lp("$(printf 'ps\\033d')"), 2, {"unknown subcommand 'ps\\x1Bd'"});
}

// serve: errors of control lines name their input line, and the service
// goes on.
TEST_F(HostileInput, ServeControlLineErrorsNameTheirLine) {
  WriteText(File("control.txt"), ServiceLines(1, 2.0) + "!healthy,no\xFFsuch,on\n" +
                                     "!healthy,dlio,on\n!commit,dlio\n" + ServiceLines(1, 3.0, 2.0) +
                                     "!status\n");
  const CommandResult s = Lp("serve --config " + Q(File("service.yaml")), File("control.txt"));
  ASSERT_EQ(s.exit_code, 0) << s.err;
  const auto errors = LinesOf(s.out, "error");
  ASSERT_EQ(errors.size(), 3u) << s.out.substr(0, 3000);
  EXPECT_EQ(JsonField(errors[0], "line"), "201");
  EXPECT_NE(errors[0].find("no\\\\xFFsuch"), std::string::npos) << errors[0];
  EXPECT_EQ(s.out.find('\xFF'), std::string::npos);
  EXPECT_EQ(JsonField(errors[1], "line"), "202");
  EXPECT_EQ(JsonField(errors[2], "line"), "203");
  EXPECT_FALSE(LinesOf(s.out, "status").empty());
}

}  // namespace
}  // namespace lostplot::testing
