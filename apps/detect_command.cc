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
#include "lostplot/detector/black_box_detector.h"
#include "lostplot/detector/labels.h"
#include "lostplot/detector/detector.h"
#include "lostplot/detector/imu_consistency.h"
#include "lostplot/base/fixed_ring.h"
#include "lostplot/detector/imu_delay_line.h"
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
  // IMU-to-estimator latency, s; NaN takes the config's imu.latency_s.
  double imu_latency_s = std::numeric_limits<double>::quiet_NaN();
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

  void Add(const Decision& d) { Add(d, d.flagged, d.score_m2_s2); }

  // A decision whose flag and event peak value are given (the black box's
  // combined decision and score).
  void Add(const Decision& d, bool flagged, double peak) {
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
    if (!flagged) {
      open_ = false;
      return;
    }
    ++flagged_;
    if (open_ && d.t_end_s - events_.back().end_s <= 1.5 * hop_s_) {
      FlagEvent& e = events_.back();
      e.end_s = d.t_end_s;
      ++e.windows;
      if (peak > e.peak_score) {
        e.peak_score = peak;
        e.peak_t_s = d.t_end_s;
      }
    } else {
      events_.push_back({d.t_end_s - hop_s_, d.t_end_s, peak, d.t_end_s, 1});
      open_ = true;
    }
  }

  // `live` adds the count of wrong_rate decisions (file mode refuses a
  // stream at the wrong rate instead).
  // Counts of the IMU channel's decisions (black-box runs only).
  void AddImu(const BlackBoxDecision& b) {
    imu_on_ = true;
    if (!b.velocity.scored()) return;
    if (std::isfinite(b.imu_ratio)) ++imu_scored_;
    if (b.imu_ratio > 1.0) ++imu_flagged_;
    if (b.velocity.flagged) ++velocity_flagged_;
  }

  std::string Json(const std::string& input, const std::string& config,
                   long long rejected, long long malformed, bool live = false) const {
    JsonWriter j;
    j.BeginObject();
    j.Key("input").String(input);
    j.Key("config").String(config);
    if (imu_on_) {
      // Only with the IMU channel on, so that velocity-only runs keep their
      // output byte for byte.
      j.Key("channel").String("black_box");
      j.Key("imu_scored_windows").Int(imu_scored_);
      j.Key("imu_flagged").Int(imu_flagged_);
      j.Key("velocity_flagged").Int(velocity_flagged_);
    }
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
  bool imu_on_ = false;
  long long imu_scored_ = 0, imu_flagged_ = 0, velocity_flagged_ = 0;
  std::vector<FlagEvent> events_;
};

std::string Header(bool with_label, bool with_imu = false) {
  return std::string("t_end,speed_mps,bin,cutoff_hz,score,threshold,flagged,status") +
         (with_imu ? ",imu_score,imu_ratio,velocity_ratio,combined,"
                     "joint_threshold,velocity_flagged"
                   : "") +
         (with_label ? ",label\n" : "\n");
}

// One output row; unscored decisions leave the numeric fields empty. With
// `imu` the flag is the black box's combined decision and the IMU channel's
// columns follow the status.
void AppendRow(const Decision& d, bool with_label, int label, std::string* out,
               const BlackBoxDecision* imu = nullptr, double joint_threshold = 0.0) {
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
  *out += (imu ? imu->flagged : d.flagged) ? '1' : '0';
  *out += ',';
  *out += DecisionStatusName(d.status);
  if (imu != nullptr) {
    // Empty where the channel cannot score (NaN).
    for (double v : {imu->imu_score_m2_s4, imu->imu_ratio, imu->velocity_ratio,
                     imu->combined}) {
      *out += ',';
      if (d.scored() && std::isfinite(v)) AppendNumber(v, out);
    }
    *out += ',';
    AppendNumber(joint_threshold, out);
    *out += ',';
    *out += d.flagged ? '1' : '0';
  }
  if (with_label) {
    *out += ',';
    AppendInt(label, out);
  }
  *out += '\n';
}

// Writes a file run's windows and JSON (both whole, or neither replaced)
// and its summary line, with `note` after it.
Status WriteFileOutputs(const DetectArgs& args, const Tally& tally,
                        const std::string& out, long long rejected,
                        const std::string& note) {
  const std::string json =
      args.json.empty() ? std::string()
                        : tally.Json(args.input, args.config_path, rejected, 0);
  const Status status = WriteOutputs(
      {{args.output.empty() ? "-" : args.output, out}, {args.json, json}});
  if (!status.ok()) return status;
  Info(tally.Line(args.input) + note);
  return Status::Ok();
}

// The IMU-to-estimator latency of this run: --imu-latency, else the
// config's.
double ImuLatencyS(const DetectArgs& args, const DetectorConfig& config) {
  return std::isnan(args.imu_latency_s) ? config.imu.latency_s : args.imu_latency_s;
}

// Says why the IMU channel is off: the config lacks the imu block, or else
// the input lacks the columns.
void SayImuOff(const std::string& reason) {
  Info("detect: the IMU channel is off (" + reason + ")");
}

// Whether the IMU channel scores `stream` (PrepareImuChannel); says why
// when it is off.
Status PrepareDetectImu(const DetectArgs& args, const DetectorConfig& config,
                        VelocityStream* stream, bool* on) {
  std::string off_reason;
  LOSTPLOT_RETURN_IF_ERROR(PrepareImuChannel(args.input, args.config_path, config,
                                             ImuLatencyS(args, config), stream, on,
                                             &off_reason));
  if (!*on) SayImuOff(off_reason);
  return Status::Ok();
}

// RunFile with the black-box detector (both channels).
Status RunFileBlackBox(const DetectArgs& args, const DetectorConfig& config,
                       const VelocityStream& stream) {
  std::unique_ptr<BlackBoxDetector> detector;
  Status status = BlackBoxDetector::Create(config, config.imu, &detector);
  if (!status.ok()) return status;
  const bool with_label = stream.has_label() || stream.has_truth();
  const WindowLabeler labeler(stream, LabelOptions{});
  const ImuColumnValues imu(stream);
  std::string out = Header(with_label, true);
  out.reserve(stream.size() / std::max(1, static_cast<int>(config.signal.hop_s *
                                                           config.signal.sample_rate_hz)) *
              160);
  Tally tally(config.signal.hop_s);
  long long rejected = 0;
  for (std::size_t i = 0; i < stream.size(); ++i) {
    const double v[3] = {stream.vx_mps[i], stream.vy_mps[i], stream.vz_mps[i]};
    const Detector::PushResult r = detector->Push(stream.t_s[i], v, imu.At(i));
    if (r == Detector::PushResult::kRejected) ++rejected;
    if (r != Detector::PushResult::kDecision) continue;
    const BlackBoxDecision& b = detector->decision();
    tally.Add(b.velocity, b.flagged, b.combined);
    tally.AddImu(b);
    AppendRow(b.velocity, with_label,
              with_label ? labeler.LabelEnding(b.velocity.t_end_s) : 0, &out, &b,
              config.imu.joint_threshold);
  }
  return WriteFileOutputs(args, tally, out, rejected, ", IMU channel on");
}

Status RunFile(const DetectArgs& args, const DetectorConfig& config) {
  VelocityStream stream;
  Status status = LoadStream(args.input, args.input_options, &stream);
  if (!status.ok()) return status;
  bool imu_on = false;
  status = PrepareDetectImu(args, config, &stream, &imu_on);
  if (!status.ok()) return status;
  const double rate_hz = ResolveRate(stream, 0.0);
  status = CheckSampleRate(config, rate_hz, args.input);
  if (!status.ok()) return status;
  if (imu_on) return RunFileBlackBox(args, config, stream);
  std::unique_ptr<Detector> detector;
  status = Detector::Create(config, &detector);
  if (!status.ok()) return status;
  const bool with_label = stream.has_label() || stream.has_truth();
  const WindowLabeler labeler(stream, LabelOptions{});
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
  return WriteFileOutputs(args, tally, out, rejected, "");
}

// The velocity detector of RunFileChunked and RunBinaryChunked over the
// chunks of one input, its rows written as they come; with `imu_on` the
// black box (both channels) on chunks with the IMU channel's columns, as
// RunFileBlackBox runs it (the IMU latency 0: ShiftImuColumns then changes
// nothing).
class ChunkedDetection {
 public:
  ChunkedDetection(const DetectArgs& args, const DetectorConfig& config, bool imu_on = false)
      : args_(args), config_(config), imu_on_(imu_on), tally_(config.signal.hop_s) {}

  Status Open() {
    if (imu_on_) {
      LOSTPLOT_RETURN_IF_ERROR(BlackBoxDetector::Create(config_, config_.imu, &black_box_));
    } else {
      LOSTPLOT_RETURN_IF_ERROR(Detector::Create(config_, &detector_));
    }
    LOSTPLOT_RETURN_IF_ERROR(
        StreamedOutput::Open(args_.output.empty() ? "-" : args_.output, &output_));
    out_ = Header(false, imu_on_);
    return Status::Ok();
  }

  Status Add(const VelocityStream& chunk) {
    if (imu_on_) {
      AddBlackBox(chunk);
    } else {
      for (std::size_t i = 0; i < chunk.size(); ++i) {
        median_.Add(chunk.t_s[i]);
        const Detector::PushResult r = detector_->Push(
            chunk.t_s[i], chunk.vx_mps[i], chunk.vy_mps[i], chunk.vz_mps[i]);
        if (r == Detector::PushResult::kRejected) ++rejected_;
        if (r != Detector::PushResult::kDecision) continue;
        const Decision& d = detector_->decision();
        tally_.Add(d);
        AppendRow(d, false, 0, &out_);
      }
    }
    rows_ += chunk.size();
    if (out_.size() >= (1 << 20)) {
      LOSTPLOT_RETURN_IF_ERROR(output_->Write(out_));
      out_.clear();
    }
    return Status::Ok();
  }

  // Whether the intervals could not be counted (Finish then sets *whole).
  bool overflowed() const { return median_.overflowed(); }

  // After the last chunk: the IMU columns' first error (RunFile finds it
  // after the whole input is read, before the rate), the sample rate
  // checked against the whole input's median rate, then the outputs. Sets
  // *whole (writing nothing) when the intervals could not be counted.
  Status Finish(bool* whole) {
    if (median_.overflowed()) {
      *whole = true;
      return Status::Ok();
    }
    LOSTPLOT_RETURN_IF_ERROR(imu_error_);
    LOSTPLOT_RETURN_IF_ERROR(
        CheckSampleRate(config_, NominalRateHz(median_.RateHz()), args_.input));
    Status status = output_->Write(out_);
    if (status.ok()) status = output_->Flush();
    if (!status.ok()) return status;
    // The rows are on disk; the JSON, then the rows' rename (a failure
    // before it leaves both files as they were).
    if (!args_.json.empty()) {
      LOSTPLOT_RETURN_IF_ERROR(WriteOutput(
          args_.json, tally_.Json(args_.input, args_.config_path, rejected_, 0)));
    }
    LOSTPLOT_RETURN_IF_ERROR(output_->Commit());
    Info(tally_.Line(args_.input) + (imu_on_ ? ", IMU channel on" : ""));
    return Status::Ok();
  }

 private:
  // The black box over `chunk` (PrepareImuChannel's checks of its rows
  // first; after an error only the rate is still counted).
  void AddBlackBox(const VelocityStream& chunk) {
    if (imu_error_.ok()) imu_error_ = CheckImuRows(chunk, rows_);
    if (!imu_error_.ok()) {
      for (std::size_t i = 0; i < chunk.size(); ++i) median_.Add(chunk.t_s[i]);
      return;
    }
    const ImuColumnValues imu(chunk);
    for (std::size_t i = 0; i < chunk.size(); ++i) {
      median_.Add(chunk.t_s[i]);
      const double v[3] = {chunk.vx_mps[i], chunk.vy_mps[i], chunk.vz_mps[i]};
      const Detector::PushResult r = black_box_->Push(chunk.t_s[i], v, imu.At(i));
      if (r == Detector::PushResult::kRejected) ++rejected_;
      if (r != Detector::PushResult::kDecision) continue;
      const BlackBoxDecision& b = black_box_->decision();
      tally_.Add(b.velocity, b.flagged, b.combined);
      tally_.AddImu(b);
      AppendRow(b.velocity, false, 0, &out_, &b, config_.imu.joint_threshold);
    }
  }

  const DetectArgs& args_;
  const DetectorConfig& config_;
  const bool imu_on_;
  std::unique_ptr<Detector> detector_;
  std::unique_ptr<BlackBoxDetector> black_box_;
  std::unique_ptr<StreamedOutput> output_;
  std::string out_;
  Tally tally_;
  IntervalMedian median_;
  long long rejected_ = 0;
  std::size_t rows_ = 0;
  Status imu_error_;
};

// RunFile on a stream CSV read in chunks (issue 17: memory bounded by the
// chunk and the detector; the rows go to the output as they come, a file
// through its temporary file), the IMU channel too (its columns and the
// config's imu block, at latency 0). Inputs with label or truth columns,
// whose labels need the whole log, an IMU latency, and inputs whose
// intervals cannot be counted set *whole and are left to RunFile. The
// sample rate is checked against the median rate of the whole input at its
// end, before anything is replaced.
Status RunFileChunked(const DetectArgs& args, const DetectorConfig& config,
                      bool* whole) {
  *whole = false;
  std::unique_ptr<StreamCsvReader> reader;
  Status status = StreamCsvReader::Open(args.input, &reader);
  if (!status.ok()) return status;
  VelocityStream chunk;
  status = reader->Read(ChunkRows(), &chunk);
  if (!status.ok()) return status;
  // The IMU channel streams with its columns and the config's imu block at
  // latency 0 (a latency shifts each row's IMU by a whole-stream step,
  // ShiftImuColumns: read whole); some columns only are RunFile's error.
  std::string imu_missing;
  const bool imu_columns = HasImuColumns(chunk, &imu_missing);
  const bool imu_on = imu_columns && config.has_imu();
  if (chunk.has_label() || chunk.has_truth() || !imu_missing.empty() ||
      (imu_on && ImuLatencyS(args, config) != 0.0)) {
    *whole = true;
    return Status::Ok();
  }
  ChunkedDetection detection(args, config, imu_on);
  LOSTPLOT_RETURN_IF_ERROR(detection.Open());
  while (chunk.size() > 0) {
    LOSTPLOT_RETURN_IF_ERROR(detection.Add(chunk));
    status = reader->Read(ChunkRows(), &chunk);
    if (!status.ok()) return status;
  }
  // Intervals that cannot be counted: RunFile reads it again and says the
  // IMU line itself.
  if (detection.overflowed()) {
    *whole = true;
    return Status::Ok();
  }
  if (!imu_on) SayImuOff(ImuOffReason(args.input, args.config_path, config));
  return detection.Finish(whole);
}

// RunFile on a binary log whose selection streams (StreamBinary: its
// velocity in chunks, the IMU channel off or, without the config's imu
// block, unused), in the memory of the chunks and
// the detector; the notes and the IMU line come after the reading, in the
// order RunFile says them. Sets *whole when the log is to be read whole.
Status RunBinaryChunked(const DetectArgs& args, const DetectorConfig& config,
                        bool* whole) {
  ChunkedDetection detection(args, config);
  LOSTPLOT_RETURN_IF_ERROR(detection.Open());
  std::vector<std::string> notes;
  // Without the config's imu block the IMU columns are not used (the
  // velocity detector): a log whose IMU channel stays on streams too.
  const Status status = StreamBinary(
      args.input, args.input_options, config.has_imu(),
      [&](const VelocityStream& chunk) { return detection.Add(chunk); }, &notes, whole);
  *whole = *whole || (status.ok() && detection.overflowed());
  if (*whole) return Status::Ok();
  SayReadNotes(notes);  // As RunFile says them, before an output error.
  LOSTPLOT_RETURN_IF_ERROR(status);
  SayImuOff(ImuOffReason(args.input, args.config_path, config));
  return detection.Finish(whole);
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
  // The black box, used when the header has the IMU columns.
  std::unique_ptr<BlackBoxDetector> black_box;
  if (config.has_imu()) {
    status = BlackBoxDetector::Create(config, config.imu, &black_box);
    if (!status.ok()) return status;
    black_box->set_max_speed_mps(args.input_options.max_speed_mps);
  }
  // Index into the row's extras of each IMU channel column, in
  // kAttitudeColumns, kImuColumns order; -1 when absent.
  int imu_extra[10];
  bool imu_on = false, imu_bad_run = false;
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
  // The IMU latency, as file mode applies it (ShiftImuColumns): rows wait
  // in `delayed` until the shifted IMU covers them (ImuDelayLine), so each
  // decision comes that much stream time later.
  // The delay line and `delayed` are rings sized for the config's rate
  // (ImuDelayLine::CapacityFor); rows beyond that are kept (the ring grows)
  // and said in a warning.
  ImuDelayLine delay(ImuLatencyS(args, config), config.signal.sample_rate_hz);
  struct LiveRow {
    StreamRow row;
    std::size_t line_number = 0;
    double imu[10] = {};  // kAttitudeColumns, then kImuColumns.
    bool in_line = false;  // Its IMU passes the delay line.
  };
  FixedRing<LiveRow> delayed(delay.capacity());
  int delay_grown = 0;
  double delayed_t_s = -std::numeric_limits<double>::infinity();
  // One data row: labels, the detector, the rate check, the decision.
  auto process = [&](const LiveRow& live) {
    const StreamRow& row = live.row;
    if (with_label) {
      labels->Add(row.t_s, row.label,
                  VelocityErrorMps(row.v_mps[0], row.v_mps[1], row.v_mps[2],
                                   row.v_true_mps[0], row.v_true_mps[1],
                                   row.v_true_mps[2]));
    }
    const std::string where = "<stdin>:" + std::to_string(live.line_number);
    Detector::PushResult r;
    if (imu_on) {
      ImuSampleInput imu;
      double* fields[10] = {&imu.world_q_body[0], &imu.world_q_body[1],
                            &imu.world_q_body[2], &imu.world_q_body[3],
                            &imu.f_body_mps2[0],  &imu.f_body_mps2[1],
                            &imu.f_body_mps2[2],  &imu.w_body_rps[0],
                            &imu.w_body_rps[1],   &imu.w_body_rps[2]};
      int bad = -1;
      for (int k = 0; k < 10; ++k) {
        *fields[k] = live.imu[k];
        if (bad < 0 && !std::isfinite(*fields[k])) bad = k;
      }
      // Said once per run of such rows, not on every row.
      if (bad >= 0 && !imu_bad_run) {
        Warning(where + ": column " +
                (bad < 4 ? kAttitudeColumns[bad] : kImuColumns[bad - 4]) +
                " is empty or not finite: the IMU channel restarts (velocity "
                "goes on) until a row has all of them");
      }
      imu_bad_run = bad >= 0;
      r = black_box->Push(row.t_s, row.v_mps, imu);
    } else {
      r = detector->Push(row.t_s, row.v_mps);
    }
    if (r == Detector::PushResult::kRejected) {
      ++rejected;
      Warning(where + ": sample rejected (time not after the previous one)");
      return;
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
    if (r != Detector::PushResult::kDecision) return;
    BlackBoxDecision b;
    if (imu_on) b = black_box->decision();
    Decision d = imu_on ? b.velocity : detector->decision();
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
      b.flagged = false;
    }
    row_text.clear();
    if (imu_on) {
      b.velocity = d;
      tally.Add(d, b.flagged, b.combined);
      tally.AddImu(b);
      AppendRow(d, with_label, with_label ? labels->LabelEnding(d.t_end_s) : 0,
                &row_text, &b, config.imu.joint_threshold);
    } else {
      tally.Add(d);
      AppendRow(d, with_label, with_label ? labels->LabelEnding(d.t_end_s) : 0,
                &row_text);
    }
    std::fwrite(row_text.data(), 1, row_text.size(), stdout);
    std::fflush(stdout);
  };
  // The rows the delay line has made ready, with their shifted IMU.
  // The waiting rows, in input order, as far as their IMU is ready.
  auto drain = [&] {
    while (!delayed.empty()) {
      LiveRow& live = delayed.front();
      if (live.in_line) {
        if (delay.ready() == 0) break;
        double shifted[6];
        delay.Pop(shifted);
        std::copy(shifted, shifted + 6, live.imu + 4);
      }
      process(live);
      delayed.pop_front();
    }
  };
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
      int present = 0;
      std::string missing;
      for (int k = 0; k < 10; ++k) {
        const char* name = k < 4 ? kAttitudeColumns[k] : kImuColumns[k - 4];
        const auto& names = parser.extra_names();
        const auto it = std::find(names.begin(), names.end(), name);
        imu_extra[k] = it == names.end() ? -1 : static_cast<int>(it - names.begin());
        if (imu_extra[k] >= 0) {
          ++present;
        } else {
          missing += (missing.empty() ? "" : ",") + std::string(name);
        }
      }
      if (present > 0 && present < 10) {
        return Status::Input("<stdin>:" + std::to_string(line_number) +
                             ": the IMU channel needs the column(s) " + missing +
                             " beside the ones present");
      }
      imu_on = black_box != nullptr && present == 10;
      if (!imu_on) {
        SayImuOff(ImuOffReason("<stdin>", args.config_path, config));
      } else if (delay.latency_s() != 0.0) {
        const std::string l = FormatNumber(std::fabs(delay.latency_s()));
        Info("detect: IMU latency " + FormatNumber(delay.latency_s()) + " s applied as in file "
             "mode: " +
             (delay.latency_s() > 0.0
                  ? "each decision is written when the row " + l + " s after its window's "
                    "end has come in (the IMU of its last samples arrives that much later)"
                  : "the first " + l + " s of rows wait for the first IMU that covers them") +
             "; the last rows are decided at the end of the input");
      }
      labels = std::make_unique<LiveWindowLabeler>(
          LabelOptions(),
          parser.has_label() ? LabelSource::kColumn
                             : (with_label ? LabelSource::kTruth : LabelSource::kNone),
          config.signal.sample_rate_hz);
      const std::string header = Header(with_label, imu_on);
      std::fwrite(header.data(), 1, header.size(), stdout);
      std::fflush(stdout);
      continue;
    }
    if (kind != StreamCsvParser::LineKind::kRow) continue;
    LiveRow live;
    live.row = row;
    live.row.extras = nullptr;
    live.line_number = line_number;
    if (imu_on) {
      for (int k = 0; k < 10; ++k) live.imu[k] = (*row.extras)[imu_extra[k]];
    }
    if (!imu_on || delay.latency_s() == 0.0) {
      process(live);
      continue;
    }
    // Rows wait in input order; those the detector will reject (a time not
    // after the previous one) wait too but pass the delay line by.
    live.in_line = row.t_s > delayed_t_s;
    if (live.in_line) {
      delayed_t_s = row.t_s;
      delay.Push(row.t_s, live.imu + 4);
    }
    delayed.push_back(live);
    if (delay.grown() + delayed.grown() > delay_grown) {
      delay_grown = delay.grown() + delayed.grown();
      Warning("<stdin>:" + std::to_string(line_number) + ": more rows wait for the IMU latency " +
              FormatNumber(delay.latency_s()) + " s than the " +
              std::to_string(ImuDelayLine::CapacityFor(delay.latency_s(),
                                                       config.signal.sample_rate_hz)) +
              " sized for the config's " + FormatNumber(config.signal.sample_rate_hz) +
              " Hz: the rows come faster than that; they are all kept (the queue grows to " +
              std::to_string(std::max(delay.max_capacity(), delayed.capacity())) + " rows)");
    }
    drain();
  }
  // The end of the input: the rows still waiting hold the last covered
  // IMU value, as file mode's last rows do.
  delay.Finish();
  drain();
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
      "the exit code is then 4 at the end).\n"
      "The IMU channel (detector/IMU_CONSISTENCY.md) is on when the config has\n"
      "an imu block and the input the columns qw,qx,qy,qz,ax,ay,az,wx,wy,wz:\n"
      "flagged is then the black box's decision (combined > joint_threshold)\n"
      "and after status come imu_score ((m/s^2)^2), imu_ratio, velocity_ratio\n"
      "(each channel's score over its own threshold), combined (-log10 of the\n"
      "joint healthy tail probability of the two ratios, decades),\n"
      "joint_threshold and velocity_flagged (the velocity channel alone); the\n"
      "JSON adds channel, imu_scored_windows, imu_flagged, velocity_flagged and\n"
      "its events' peak_score is the combined score. Otherwise the output is\n"
      "the velocity channel's alone and a line says the channel is off.\n"
      "An IMU latency (--imu-latency, else imu.latency_s) shifts the IMU's\n"
      "stamps; with IN '-' each decision then waits for the row that much later\n"
      "(the same rows as file mode, that much stream time later).");
  command->add_option("input", args->input, "Velocity log, or - for stdin")
      ->required();
  AddInputOptions(command, &args->input_options);
  command->add_option("--config", args->config_path, "Detector config YAML")
      ->required();
  command->add_option("-o,--output", args->output,
                      "Windows CSV (default: standard output)");
  command->add_option("--json", args->json,
                      "Summary JSON: windows, flagged fraction, events");
  command->add_option("--imu-latency", args->imu_latency_s,
                      "IMU-to-estimator latency subtracted from the IMU's "
                      "stamps, s, [-1, 1] (default: the config's imu.latency_s)")
      ->check(CLI::Range(-1.0, 1.0));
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
      } else if (BinaryStreamsInChunks(args->input, args->input_options)) {
        bool whole = true;
        status = RunBinaryChunked(*args, config, &whole);
        if (!status.ok() || !whole) return status;
      }
      return RunFile(*args, config);
    };
  });
}

}  // namespace lostplot::cli
