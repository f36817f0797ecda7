// lostplot detect: run the online detector over a log, or live over stdin.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "commands.h"
#include "lostplot/calib/calibrator.h"
#include "lostplot/base/file_io.h"
#include "lostplot/base/json_writer.h"
#include "lostplot/calib/labels.h"
#include "lostplot/detector/detector.h"
#include "lostplot/detector/detector_config.h"
#include "lostplot/base/number_format.h"
#include "lostplot/detector/sample_rate_monitor.h"
#include "lostplot/detector/stream.h"

namespace lostplot::cli {
namespace {

struct DetectArgs {
  std::string input;
  InputOptions input_options;
  std::string config_path;
  std::string output = "-";
  std::string json;
};

// Flagged windows merged into events.
struct FlagEvent {
  double start_s = 0.0, end_s = 0.0, peak_score = 0.0, peak_t_s = 0.0;
  int windows = 0;
};

// Counts and events over the decisions of one run.
class Tally {
 public:
  explicit Tally(double hop_s) : hop_s_(hop_s) {}

  void Add(const Decision& d) {
    ++decisions_;
    if (d.status == DecisionStatus::kWarmUp) ++warm_up_;
    if (d.status == DecisionStatus::kDropout) ++dropouts_;
    if (d.status == DecisionStatus::kInvalid) ++invalid_;
    if (d.status == DecisionStatus::kWrongRate) ++wrong_rate_;
    if (!d.scored()) {
      open_ = false;
      return;
    }
    ++windows_;
    if (d.status == DecisionStatus::kExtrapolated) ++extrapolated_;
    if (!d.flagged) {
      open_ = false;
      return;
    }
    ++flagged_;
    if (open_ && d.t_end_s - events_.back().end_s <= 1.5 * hop_s_) {
      FlagEvent& e = events_.back();
      e.end_s = d.t_end_s;
      ++e.windows;
      if (d.score_m2_s2 > e.peak_score) {
        e.peak_score = d.score_m2_s2;
        e.peak_t_s = d.t_end_s;
      }
    } else {
      events_.push_back({d.t_end_s - hop_s_, d.t_end_s, d.score_m2_s2,
                         d.t_end_s, 1});
      open_ = true;
    }
  }

  // `live` adds the count of wrong_rate decisions (file mode refuses a
  // stream at the wrong rate instead).
  std::string Json(const std::string& input, const std::string& config,
                   long long rejected, long long malformed, bool live = false) const {
    JsonWriter j;
    j.BeginObject();
    j.Key("input").String(input);
    j.Key("config").String(config);
    j.Key("windows").Int(windows_);
    j.Key("flagged").Int(flagged_);
    j.Key("flagged_fraction").Number(windows_ ? double(flagged_) / windows_ : 0.0);
    j.Key("extrapolated_windows").Int(extrapolated_);
    j.Key("decisions").Int(decisions_);
    j.Key("warm_up_decisions").Int(warm_up_);
    j.Key("dropouts").Int(dropouts_);
    j.Key("invalid_decisions").Int(invalid_);
    if (live) j.Key("wrong_rate_decisions").Int(wrong_rate_);
    j.Key("rejected_samples").Int(rejected);
    j.Key("malformed_lines").Int(malformed);
    j.Key("events").BeginArray();
    for (const FlagEvent& e : events_) {
      j.BeginObject();
      j.Key("start_s").Number(e.start_s);
      j.Key("end_s").Number(e.end_s);
      j.Key("peak_score").Number(e.peak_score);
      j.Key("peak_t_s").Number(e.peak_t_s);
      j.Key("windows").Int(e.windows);
      j.EndObject();
    }
    j.EndArray();
    j.EndObject();
    return j.str();
  }

  std::string Line(const std::string& input) const {
    char fraction[32];
    std::snprintf(fraction, sizeof(fraction), "%.3f",
                  windows_ ? 100.0 * flagged_ / windows_ : 0.0);
    return "detect: " + input + ": " + std::to_string(windows_) + " windows, " +
           std::to_string(flagged_) + " flagged (" + fraction + " %), " +
           std::to_string(events_.size()) + " events, " +
           std::to_string(extrapolated_) + " extrapolated, " +
           std::to_string(dropouts_) + " dropouts" +
           (invalid_ ? ", " + std::to_string(invalid_) + " invalid" : "") +
           (wrong_rate_ ? ", " + std::to_string(wrong_rate_) + " wrong_rate" : "");
  }

  long long wrong_rate() const { return wrong_rate_; }

 private:
  double hop_s_;
  long long decisions_ = 0, windows_ = 0, flagged_ = 0, extrapolated_ = 0;
  long long warm_up_ = 0, dropouts_ = 0, invalid_ = 0, wrong_rate_ = 0;
  bool open_ = false;
  std::vector<FlagEvent> events_;
};

std::string Header(bool with_label) {
  return std::string("t_end,speed_mps,bin,cutoff_hz,score,threshold,flagged,status") +
         (with_label ? ",label\n" : "\n");
}

// One output row; unscored decisions leave the numeric fields empty.
void AppendRow(const Decision& d, bool with_label, int label, std::string* out) {
  AppendNumber(d.t_end_s, out);
  *out += ',';
  if (d.scored()) {
    AppendNumber(d.speed_mps, out);
    *out += ',';
    AppendInt(d.bin, out);
    *out += ',';
    AppendNumber(d.cutoff_hz, out);
    *out += ',';
    AppendNumber(d.score_m2_s2, out);
    *out += ',';
    AppendNumber(d.threshold_m2_s2, out);
    *out += ',';
  } else {
    *out += ",,,,,";
  }
  *out += d.flagged ? '1' : '0';
  *out += ',';
  *out += DecisionStatusName(d.status);
  if (with_label) {
    *out += ',';
    AppendInt(label, out);
  }
  *out += '\n';
}

Status RunFile(const DetectArgs& args, const DetectorConfig& config) {
  VelocityStream stream;
  Status status = LoadStream(args.input, args.input_options, &stream);
  if (!status.ok()) return status;
  const double rate_hz = ResolveRate(stream, 0.0);
  status = CheckSampleRate(config, rate_hz, args.input);
  if (!status.ok()) return status;
  std::unique_ptr<Detector> detector;
  status = Detector::Create(config, &detector);
  if (!status.ok()) return status;
  const bool with_label = stream.has_label() || stream.has_truth();
  const calib::WindowLabeler labeler(stream, calib::LabelOptions{});
  std::string out = Header(with_label);
  out.reserve(stream.size() / std::max(1, detector->analyzer().hop_samples()) * 80);
  Tally tally(config.signal.hop_s);
  long long rejected = 0;
  for (std::size_t i = 0; i < stream.size(); ++i) {
    const Detector::PushResult r = detector->Push(
        stream.t_s[i], stream.vx_mps[i], stream.vy_mps[i], stream.vz_mps[i]);
    if (r == Detector::PushResult::kRejected) ++rejected;
    if (r != Detector::PushResult::kDecision) continue;
    const Decision& d = detector->decision();
    tally.Add(d);
    AppendRow(d, with_label, with_label ? labeler.LabelEnding(d.t_end_s) : 0,
              &out);
  }
  // Both outputs whole, or neither replaced.
  const std::string json =
      args.json.empty() ? std::string()
                        : tally.Json(args.input, args.config_path, rejected, 0);
  status = WriteOutputs({{args.output.empty() ? "-" : args.output, out},
                         {args.json, json}});
  if (!status.ok()) return status;
  Info(tally.Line(args.input));
  return Status::Ok();
}

// RunFile on a stream CSV read in chunks (issue 17: memory bounded by the
// chunk and the detector; the rows go to the output as they come, a file
// through its temporary file). Inputs with label or truth columns, whose
// labels need the whole log, and inputs whose intervals cannot be counted
// set *whole and are left to RunFile. The sample rate is checked against
// the median rate of the whole input at its end, before anything is
// replaced.
Status RunFileChunked(const DetectArgs& args, const DetectorConfig& config,
                      bool* whole) {
  *whole = false;
  std::unique_ptr<StreamCsvReader> reader;
  Status status = StreamCsvReader::Open(args.input, &reader);
  if (!status.ok()) return status;
  VelocityStream chunk;
  status = reader->Read(ChunkRows(), &chunk);
  if (!status.ok()) return status;
  if (chunk.has_label() || chunk.has_truth()) {
    *whole = true;
    return Status::Ok();
  }
  std::unique_ptr<Detector> detector;
  status = Detector::Create(config, &detector);
  if (!status.ok()) return status;
  std::unique_ptr<StreamedOutput> output;
  status = StreamedOutput::Open(args.output.empty() ? "-" : args.output,
                                &output);
  if (!status.ok()) return status;
  std::string out = Header(false);
  Tally tally(config.signal.hop_s);
  IntervalMedian median;
  long long rejected = 0;
  while (chunk.size() > 0) {
    for (std::size_t i = 0; i < chunk.size(); ++i) {
      median.Add(chunk.t_s[i]);
      const Detector::PushResult r = detector->Push(
          chunk.t_s[i], chunk.vx_mps[i], chunk.vy_mps[i], chunk.vz_mps[i]);
      if (r == Detector::PushResult::kRejected) ++rejected;
      if (r != Detector::PushResult::kDecision) continue;
      const Decision& d = detector->decision();
      tally.Add(d);
      AppendRow(d, false, 0, &out);
    }
    if (out.size() >= (1 << 20)) {
      status = output->Write(out);
      if (!status.ok()) return status;
      out.clear();
    }
    status = reader->Read(ChunkRows(), &chunk);
    if (!status.ok()) return status;
  }
  if (median.overflowed()) {
    *whole = true;
    return Status::Ok();
  }
  status = CheckSampleRate(config, NominalRateHz(median.RateHz()),
                           args.input);
  if (!status.ok()) return status;
  status = output->Write(out);
  if (status.ok()) status = output->Flush();
  if (!status.ok()) return status;
  // The rows are on disk; the JSON, then the rows' rename (a failure before
  // it leaves both files as they were).
  if (!args.json.empty()) {
    status = WriteOutput(args.json,
                         tally.Json(args.input, args.config_path, rejected, 0));
    if (!status.ok()) return status;
  }
  status = output->Commit();
  if (!status.ok()) return status;
  Info(tally.Line(args.input));
  return Status::Ok();
}

// An error that a live stream reports and goes on after.
void ErrorLine(const std::string& message) {
  std::cerr << "lostplot: error: " << EscapeBytes(message) << '\n';
}

// Live mode: CSV lines from stdin, one decision per line on stdout, flushed.
Status RunLive(const DetectArgs& args, const DetectorConfig& config) {
  if (!(args.output.empty() || args.output == "-")) {
    return Status::Invalid(
        "with IN '-' decisions go to standard output as they happen; "
        "redirect it instead of -o " + args.output);
  }
  std::unique_ptr<Detector> detector;
  Status status = Detector::Create(config, &detector);
  if (!status.ok()) return status;
  detector->set_max_speed_mps(args.input_options.max_speed_mps);
  // The parser takes any velocity: one beyond --max-speed, NaN or infinite
  // is the detector's "invalid" decision, so that the stream goes on.
  InputLimits limits;
  limits.max_speed_mps = std::numeric_limits<double>::infinity();
  limits.non_finite_velocity = true;
  StreamCsvParser parser("<stdin>", limits);
  // The rate, checked as file mode checks it, over about a window of
  // intervals (at least 8, at most 32).
  const int intervals = std::clamp(detector->analyzer().window_samples() - 1, 8, 32);
  SampleRateMonitor rate(config.signal.sample_rate_hz, intervals);
  Tally tally(config.signal.hop_s);
  // Labels of the window ending at each decision, by the labelling rule.
  std::unique_ptr<LiveWindowLabeler> labels;
  bool with_label = false, wrong_rate = false;
  long long rejected = 0, malformed = 0;
  std::string line, row_text;
  std::size_t line_number = 0;
  while (std::getline(std::cin, line)) {
    ++line_number;
    StreamCsvParser::LineKind kind;
    StreamRow row;
    status = parser.ParseLine(line, line_number, &kind, &row);
    if (!status.ok()) {
      // Reported and skipped: the stream goes on.
      ++malformed;
      Warning(status.message() + " (line skipped)");
      continue;
    }
    if (kind == StreamCsvParser::LineKind::kHeader) {
      with_label = parser.has_label() || parser.has_truth();
      labels = std::make_unique<LiveWindowLabeler>(
          LabelOptions(),
          parser.has_label() ? LabelSource::kColumn
                             : (with_label ? LabelSource::kTruth : LabelSource::kNone),
          config.signal.sample_rate_hz);
      const std::string header = Header(with_label);
      std::fwrite(header.data(), 1, header.size(), stdout);
      std::fflush(stdout);
      continue;
    }
    if (kind != StreamCsvParser::LineKind::kRow) continue;
    if (with_label) {
      labels->Add(row.t_s, row.label,
                  VelocityErrorMps(row.v_mps[0], row.v_mps[1], row.v_mps[2],
                                   row.v_true_mps[0], row.v_true_mps[1],
                                   row.v_true_mps[2]));
    }
    const Detector::PushResult r = detector->Push(row.t_s, row.v_mps);
    const std::string where = "<stdin>:" + std::to_string(line_number);
    if (r == Detector::PushResult::kRejected) {
      ++rejected;
      Warning(where + ": sample rejected (time not after the previous one)");
      continue;
    }
    if (rate.Push(row.t_s)) {
      // Checked as file mode checks it, but the stream goes on: an error
      // line at each change to a mismatch, and every decision "wrong_rate"
      // (not scored) until the rate matches again.
      const bool was_wrong = wrong_rate;
      wrong_rate = rate.state() == SampleRateMonitor::State::kMismatch;
      if (wrong_rate) {
        ErrorLine(CheckSampleRate(config, rate.rate_hz(), where).message() +
                  " (the median of the last " + std::to_string(intervals) +
                  " sample intervals); decisions are 'wrong_rate', not scored, until it does");
      } else if (was_wrong) {
        Info(where + ": sample rate " + FormatNumber(rate.rate_hz()) +
             " Hz matches the config's again; decisions are scored");
      }
    }
    if (r != Detector::PushResult::kDecision) continue;
    Decision d = detector->decision();
    if (d.status == DecisionStatus::kInvalid) {
      const bool finite = std::isfinite(row.v_mps[0]) && std::isfinite(row.v_mps[1]) &&
                          std::isfinite(row.v_mps[2]);
      Warning(where + ": velocity (" + ShortNumber(row.v_mps[0]) + ", " +
              ShortNumber(row.v_mps[1]) + ", " + ShortNumber(row.v_mps[2]) + ") m/s is " +
              (finite ? "outside the physical range of " +
                            ShortNumber(args.input_options.max_speed_mps) +
                            " m/s per axis (--max-speed)"
                      : std::string("not finite")) +
              ": decision 'invalid', window restarted");
    } else if (wrong_rate) {
      MarkUnscored(DecisionStatus::kWrongRate, &d);
    }
    tally.Add(d);
    row_text.clear();
    AppendRow(d, with_label, with_label ? labels->LabelEnding(d.t_end_s) : 0,
              &row_text);
    std::fwrite(row_text.data(), 1, row_text.size(), stdout);
    std::fflush(stdout);
  }
  if (!parser.has_header()) {
    return Status::Input("<stdin>: no header row (t,vx,vy,vz) before the end "
                         "of the stream");
  }
  if (!args.json.empty()) {
    status = WriteOutput(args.json,
                         tally.Json("-", args.config_path, rejected, malformed, true));
    if (!status.ok()) return status;
  }
  Info(tally.Line("<stdin>") +
       (malformed ? ", " + std::to_string(malformed) + " malformed lines skipped"
                  : std::string()));
  if (tally.wrong_rate() > 0) {
    return Status::Config("<stdin>: " + std::to_string(tally.wrong_rate()) +
                          " decisions were 'wrong_rate' (not scored): the stream's "
                          "sample rate did not match the config's " +
                          FormatNumber(config.signal.sample_rate_hz) + " Hz");
  }
  return Status::Ok();
}

}  // namespace

void AddDetectCommand(CLI::App* app, Runner* runner) {
  auto args = std::make_shared<DetectArgs>();
  CLI::App* command = app->add_subcommand(
      "detect", "Flag estimator failures in a velocity log with a config");
  command->footer(
      "One row per decision (every hop): t_end (s), speed_mps, bin, cutoff_hz,\n"
      "score ((m/s)^2 over [cutoff, fs/2]), threshold, flagged (0/1), status\n"
      "(ok, warm-up, dropout, extrapolated, invalid, wrong_rate; unscored rows\n"
      "leave the numbers empty), plus label when the input has labels or truth\n"
      "columns.\n"
      "IN '-' reads CSV lines from standard input and writes each decision the\n"
      "moment its window completes; malformed lines are reported and skipped, a\n"
      "velocity beyond --max-speed (per axis), NaN or infinite gives an\n"
      "'invalid' decision (counted) and restarts the window, and while the\n"
      "median rate of the last intervals differs from the config's by over 1 %\n"
      "an error line is written and decisions are 'wrong_rate' (not scored;\n"
      "the exit code is then 4 at the end).");
  command->add_option("input", args->input, "Velocity log, or - for stdin")
      ->required();
  AddInputOptions(command, &args->input_options);
  command->add_option("--config", args->config_path, "Detector config YAML")
      ->required();
  command->add_option("-o,--output", args->output,
                      "Windows CSV (default: standard output)");
  command->add_option("--json", args->json,
                      "Summary JSON: windows, flagged fraction, events");
  command->callback([args, runner] {
    *runner = [args]() -> Status {
      Status status = CheckOutputPaths(
          {{"input", args->input}, {"--config", args->config_path}},
          {{"-o", args->output.empty() ? "-" : args->output},
           {"--json", args->json}});
      if (!status.ok()) return status;
      DetectorConfig config;
      status = LoadDetectorConfig(args->config_path, &config);
      if (!status.ok()) return status;
      if (args->input == "-") return RunLive(*args, config);
      if (StreamsInChunks(args->input, args->input_options)) {
        bool whole = true;
        status = RunFileChunked(*args, config, &whole);
        if (!status.ok() || !whole) return status;
      }
      return RunFile(*args, config);
    };
  });
}

}  // namespace lostplot::cli
