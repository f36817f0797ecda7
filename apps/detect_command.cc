// lostplot detect: run the online detector over a log, or live over stdin.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <deque>
#include <iostream>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "commands.h"
#include "lostplot/calib/calibrator.h"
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

  std::string Json(const std::string& input, const std::string& config,
                   long long rejected, long long malformed) const {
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
           (invalid_ ? ", " + std::to_string(invalid_) + " invalid" : "");
  }

 private:
  double hop_s_;
  long long decisions_ = 0, windows_ = 0, flagged_ = 0, extrapolated_ = 0;
  long long warm_up_ = 0, dropouts_ = 0, invalid_ = 0;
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
  Tally tally(config.hop_s);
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
// chunk and the detector). Inputs with label or truth columns, whose labels
// need the whole log, and inputs whose intervals cannot be counted set
// *whole and are left to RunFile. The sample rate is checked against the
// median rate of the whole input at its end, before anything is written.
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
  std::string out = Header(false);
  Tally tally(config.hop_s);
  IntervalMedian median;
  long long rejected = 0;
  while (chunk.size() > 0) {
    out.reserve(out.size() +
                chunk.size() /
                    std::max(1, detector->analyzer().hop_samples()) * 80);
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
    status = reader->Read(ChunkRows(), &chunk);
    if (!status.ok()) return status;
  }
  if (median.overflowed()) {
    *whole = true;
    return Status::Ok();
  }
  status = CheckSampleRate(config, RoundMedianRate(median.RateHz()),
                           args.input);
  if (!status.ok()) return status;
  // Write the JSON first: both files are whole or absent on failure.
  if (!args.json.empty()) {
    status = WriteOutput(args.json,
                         tally.Json(args.input, args.config_path, rejected, 0));
    if (!status.ok()) return status;
  }
  status = WriteOutput(args.output, out);
  if (!status.ok()) return status;
  Info(tally.Line(args.input));
  return Status::Ok();
}

// The label of the last label window from the samples seen so far (live).
class LiveLabels {
 public:
  LiveLabels(double window_s, double threshold_mps)
      : window_s_(window_s), threshold_mps_(threshold_mps) {}

  void Add(const StreamRow& row, bool truth) {
    double error = 0.0;
    if (truth) {
      const double dx = row.v_mps[0] - row.v_true_mps[0];
      const double dy = row.v_mps[1] - row.v_true_mps[1];
      const double dz = row.v_mps[2] - row.v_true_mps[2];
      error = std::sqrt(dx * dx + dy * dy + dz * dz);
    }
    samples_.push_back({row.t_s, row.label, error});
    while (samples_.size() > 1 &&
           samples_.front().t_s < row.t_s - 4.0 * window_s_) {
      samples_.pop_front();
    }
  }

  int LabelEnding(double t_end_s, bool truth) const {
    const double epsilon = 1e-6 * window_s_;
    long long n = 0, faulty = 0, unknown = 0;
    double sum = 0.0;
    for (const Sample& s : samples_) {
      if (!(s.t_s > t_end_s - window_s_ + epsilon && s.t_s <= t_end_s + epsilon)) {
        continue;
      }
      ++n;
      sum += s.error;
      if (s.label == kLabelFaulty) ++faulty;
      if (s.label == kLabelUnknown) ++unknown;
    }
    if (n == 0) return kLabelUnknown;
    if (truth) return sum / n > threshold_mps_ ? kLabelFaulty : kLabelHealthy;
    if (2 * faulty > n) return kLabelFaulty;
    if (2 * unknown > n) return kLabelUnknown;
    return kLabelHealthy;
  }

 private:
  struct Sample {
    double t_s;
    int8_t label;
    double error;
  };
  double window_s_, threshold_mps_;
  std::deque<Sample> samples_;
};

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
  // The parser takes any finite velocity: one beyond --max-speed is the
  // detector's "invalid" decision, so that the stream goes on.
  InputLimits limits;
  limits.max_speed_mps = std::numeric_limits<double>::infinity();
  StreamCsvParser parser("<stdin>", limits);
  // The rate, checked as file mode checks it, over about a window of
  // intervals (at least 8, at most 32).
  SampleRateMonitor rate(config.sample_rate_hz,
                         std::clamp(detector->analyzer().window_samples() - 1, 8, 32));
  Tally tally(config.hop_s);
  LiveLabels labels(calib::LabelOptions{}.window_s,
                    calib::LabelOptions{}.error_threshold_mps);
  bool with_label = false, truth = false;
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
      truth = !parser.has_label() && parser.has_truth();
      const std::string header = Header(with_label);
      std::fwrite(header.data(), 1, header.size(), stdout);
      std::fflush(stdout);
      continue;
    }
    if (kind != StreamCsvParser::LineKind::kRow) continue;
    if (with_label) labels.Add(row, truth);
    const Detector::PushResult r = detector->Push(row.t_s, row.v_mps);
    if (r == Detector::PushResult::kRejected) {
      ++rejected;
      Warning("<stdin>:" + std::to_string(line_number) +
              ": sample rejected (non-finite or not after the previous one)");
      continue;
    }
    if (rate.Push(row.t_s) && rate.state() == SampleRateMonitor::State::kMismatch) {
      // As file mode: refused, here at the line where the rate became known.
      status = CheckSampleRate(config, rate.rate_hz(), "<stdin>:" + std::to_string(line_number));
      return Status::Config(status.message() +
                            " (the rate is the median of the last sample intervals)");
    }
    if (r != Detector::PushResult::kDecision) continue;
    const Decision& d = detector->decision();
    if (d.status == DecisionStatus::kInvalid) {
      Warning("<stdin>:" + std::to_string(line_number) + ": velocity (" +
              ShortNumber(row.v_mps[0]) + ", " + ShortNumber(row.v_mps[1]) + ", " +
              ShortNumber(row.v_mps[2]) + ") m/s is outside the physical range of " +
              ShortNumber(args.input_options.max_speed_mps) +
              " m/s per axis (--max-speed): decision 'invalid', window restarted");
    }
    tally.Add(d);
    row_text.clear();
    AppendRow(d, with_label, with_label ? labels.LabelEnding(d.t_end_s, truth) : 0,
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
                         tally.Json("-", args.config_path, rejected, malformed));
    if (!status.ok()) return status;
  }
  Info(tally.Line("<stdin>") +
       (malformed ? ", " + std::to_string(malformed) + " malformed lines skipped"
                  : std::string()));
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
      "(ok, warm-up, dropout, extrapolated, invalid; unscored rows leave the\n"
      "numbers empty), plus label when the input has labels or truth columns.\n"
      "IN '-' reads CSV lines from standard input and writes each decision the\n"
      "moment its window completes; malformed lines are reported and skipped, a\n"
      "velocity beyond --max-speed gives an 'invalid' decision (counted) and\n"
      "restarts the window, and a median rate unlike the config's is refused\n"
      "(exit 4) as in file mode.");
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
