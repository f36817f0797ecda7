#include "cli_common.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <iostream>
#include <memory>
#include <utility>

#include <sys/stat.h>

#include "lostplot/base/file_io.h"
#include "lostplot/base/number_format.h"
#include "lostplot/detector/imu_consistency.h"
#include "lostplot/readers/log_reader.h"

namespace lostplot::cli {

int ExitCodeFor(const Status& status) {
  switch (status.code()) {
    case StatusCode::kOk: return kExitOk;
    case StatusCode::kInvalidArgument: return kExitUsage;
    case StatusCode::kInputError: return kExitInput;
    case StatusCode::kConfigError: return kExitConfig;
    case StatusCode::kOutputError: return kExitOutput;
    case StatusCode::kUnavailable: return kExitUnavailable;
  }
  return kExitInternal;
}

Verbosity& GlobalVerbosity() {
  static Verbosity verbosity;
  return verbosity;
}

void Info(const std::string& message) {
  if (!GlobalVerbosity().quiet) std::cerr << EscapeBytes(message) << '\n';
}

void Detail(const std::string& message) {
  if (GlobalVerbosity().verbose) std::cerr << EscapeBytes(message) << '\n';
}

void Warning(const std::string& message) {
  std::cerr << "lostplot: warning: " << EscapeBytes(message) << '\n';
}

void AddInputOptions(CLI::App* command, InputOptions* options) {
  command->add_option("--topic", options->topic,
                      "Topic or message to read velocity from (see `lostplot "
                      "inspect`)");
  command->add_option("--instance", options->instance,
                      "Instance of a multi-instance topic (see `lostplot "
                      "inspect`)");
  command->add_flag("--from-poses", options->from_poses,
                    "Differentiate poses when the log holds no velocity");
  command->add_option("--frame", options->frame,
                      "Accept world-frame velocity without attitude: 'world'")
      ->check(CLI::IsMember({"body", "world"}));
  command->add_option("--imu-topic", options->imu_topic,
                      "IMU for the IMU channel (see `lostplot inspect`); "
                      "'none' leaves the channel off");
  command->add_option("--imu-instance", options->imu_instance,
                      "Instance of a multi-instance IMU");
  command->add_option("--attitude-topic", options->attitude_topic,
                      "Attitude for the IMU channel (default: the velocity's "
                      "own, else vehicle_attitude / ATT)");
  AddMaxSpeedOption(command, &options->max_speed_mps);
}

CLI::Validator PositiveFinite() {
  return CLI::Validator(
      [](std::string& text) -> std::string {
        double value;
        if (ParseNumber(text, &value) && std::isfinite(value) && value > 0.0) return "";
        return "must be a finite number > 0, got '" + EscapeBytes(text) + "'";
      },
      "POSITIVE");
}

void AddMaxSpeedOption(CLI::App* command, double* max_speed_mps) {
  command->add_option("--max-speed", *max_speed_mps,
                      "Largest |vx|, |vy|, |vz| an input may hold, m/s "
                      "(default 1e4); a sample beyond it is an input error")
      ->check(CLI::Range(1e-3, 1e7));
}

namespace {

readers::ReadOptions ReadOptionsOf(const InputOptions& options) {
  readers::ReadOptions read_options;
  read_options.topic = options.topic;
  read_options.instance = options.instance;
  read_options.from_poses = options.from_poses;
  read_options.accept_world_frame = options.frame == "world";
  read_options.imu_topic = options.imu_topic;
  read_options.imu_instance = options.imu_instance;
  read_options.attitude_topic = options.attitude_topic;
  read_options.limits = options.limits();
  return read_options;
}

}  // namespace

void SayReadNotes(const std::vector<std::string>& notes) {
  for (std::size_t i = 0; i < notes.size(); ++i) {
    const std::string& note = notes[i];
    if (note.find("WORLD-FRAME") != std::string::npos ||
        note.find("ignored") != std::string::npos ||
        note.find("IMU channel off: ") != std::string::npos ||
        note.find("truncated") != std::string::npos ||
        note.find("corrupt") != std::string::npos ||
        note.find("skipped") != std::string::npos ||
        note.find("dropped") != std::string::npos) {
      Warning(note);
    } else if (i == 0) {
      Info("read: " + note);
    } else {
      Detail("read: " + note);
    }
  }
}

Status LoadStream(const std::string& path, const InputOptions& options,
                  VelocityStream* stream) {
  // Every format by content (the stream CSV as it is); the readers say what
  // they did (rotations, skipped records) and the first note is a summary.
  std::vector<std::string> notes;
  const Status status = readers::ReadVelocity(path, ReadOptionsOf(options), stream, &notes);
  if (!status.ok()) return status;
  SayReadNotes(notes);
  return Status::Ok();
}

bool BinaryStreamsInChunks(const std::string& path, const InputOptions& options) {
  if (ChunkRows() == 0 || options.from_poses) return false;
  struct stat info;
  if (::stat(path.c_str(), &info) != 0 || !S_ISREG(info.st_mode)) return false;
  readers::LogFormat format;
  if (!readers::DetectFormat(path, &format).ok()) return false;
  return format == readers::LogFormat::kULog || format == readers::LogFormat::kDataFlash ||
         format == readers::LogFormat::kRos1Bag || format == readers::LogFormat::kMcap;
}

Status StreamBinary(const std::string& path, const InputOptions& options,
                    const readers::VelocityChunkSink& sink, std::vector<std::string>* notes,
                    bool* whole) {
  return StreamBinary(path, options, true, sink, notes, whole);
}

Status StreamBinary(const std::string& path, const InputOptions& options,
                    bool imu_columns_used, const readers::VelocityChunkSink& sink,
                    std::vector<std::string>* notes, bool* whole) {
  *whole = true;
  readers::LogInput input;
  if (!readers::OpenLogInput(path, &input).ok()) return Status::Ok();
  std::string whole_reason;
  const Status status = readers::StreamVelocity(input, ReadOptionsOf(options), ChunkRows(),
                                                imu_columns_used, sink, notes, &whole_reason);
  if (!whole_reason.empty()) {
    Detail("read: " + path + ": read whole, not in chunks (" + whole_reason + ")");
    notes->clear();
    return Status::Ok();
  }
  *whole = false;
  return status;
}

double ResolveRate(const VelocityStream& stream, double requested_hz) {
  if (requested_hz > 0.0) return requested_hz;
  return StreamRateHz(stream);
}

std::size_t ChunkRows() {
  static const std::size_t rows = [] {
    const char* text = std::getenv("LOSTPLOT_CHUNK_ROWS");
    double value = 0.0;
    if (text != nullptr && ParseNumber(text, &value) && value >= 0.0 &&
        value <= 1e9 && value == std::floor(value)) {
      return static_cast<std::size_t>(value);
    }
    return static_cast<std::size_t>(65536);
  }();
  return rows;
}

bool StreamsInChunks(const std::string& path, const InputOptions& options) {
  if (ChunkRows() == 0) return false;
  if (!options.topic.empty() || options.instance >= 0 || options.from_poses ||
      !options.imu_topic.empty() || options.imu_instance >= 0 ||
      !options.attitude_topic.empty()) {
    return false;
  }
  // The chunked readers check the default physical range; a --max-speed of
  // its own is honoured by the whole-file path.
  if (options.max_speed_mps != InputLimits().max_speed_mps) return false;
  struct stat info;
  if (::stat(path.c_str(), &info) != 0 || !S_ISREG(info.st_mode)) return false;
  readers::LogFormat format;
  return readers::DetectFormat(path, &format).ok() &&
         format == readers::LogFormat::kStreamCsv;
}

Status RunChunked(const std::string& path, double requested_hz,
                  const std::function<ChunkedPass()>& make, bool* whole) {
  *whole = false;
  double rate_hz = requested_hz;
  for (int attempt = 0;; ++attempt) {
    std::unique_ptr<StreamCsvReader> reader;
    Status status = StreamCsvReader::Open(path, &reader);
    if (!status.ok()) return status;
    VelocityStream chunk;
    // At least two samples in the first chunk, for its median rate.
    status = reader->Read(std::max<std::size_t>(2, ChunkRows()), &chunk);
    if (!status.ok()) return status;
    IntervalMedian median;
    for (double t : chunk.t_s) median.Add(t);
    // The second pass runs at the whole input's rate: nothing to verify.
    const bool verify = !(requested_hz > 0.0) && attempt == 0;
    if (!(rate_hz > 0.0)) {
      rate_hz = StreamRateHz(chunk);
    }
    if (!(rate_hz > 0.0)) {
      return Status::Input(path +
                           ": cannot tell the sample rate (fewer than two "
                           "samples); pass --rate");
    }
    ChunkedPass pass = make();
    status = pass.begin(rate_hz);
    if (!status.ok()) return status;
    while (chunk.size() > 0) {
      status = pass.add(chunk);
      if (!status.ok()) return status;
      status = reader->Read(ChunkRows(), &chunk);
      if (!status.ok()) return status;
      for (double t : chunk.t_s) median.Add(t);
    }
    if (verify) {
      if (median.overflowed()) {
        *whole = true;
        return Status::Ok();
      }
      const double exact_hz = NominalRateHz(median.RateHz());
      if (exact_hz != rate_hz) {
        SayReadAgainAtRate(path, exact_hz, rate_hz);
        rate_hz = exact_hz;
        continue;
      }
    }
    return pass.finish();
  }
}

void SayReadAgainAtRate(const std::string& path, double exact_hz, double first_hz) {
  Detail("read: " + path + ": the median rate of the whole log (" +
         FormatNumber(exact_hz) + " Hz) differs from its first " +
         std::to_string(ChunkRows()) + " samples' (" + FormatNumber(first_hz) +
         " Hz); reading it again");
}

bool ParseNumberList(const std::string& text, std::vector<double>* values) {
  values->clear();
  std::size_t from = 0;
  while (true) {
    const std::size_t comma = std::min(text.find(',', from), text.size());
    double value;
    if (!ParseNumber(std::string_view(text).substr(from, comma - from), &value)) {
      return false;
    }
    values->push_back(value);
    if (comma == text.size()) return true;
    from = comma + 1;
  }
}

Status WriteOutput(const std::string& path, const std::string& text) {
  return WriteFileAtomically(path.empty() ? "-" : path, text);
}

Status WriteOutputs(const std::vector<OutputFile>& outputs) {
  std::vector<OutputFile> wanted;
  for (const OutputFile& output : outputs) {
    if (!output.path.empty()) wanted.push_back(output);
  }
  return WriteFilesAtomically(wanted);
}

std::vector<NamedPath> Named(const std::string& option,
                             const std::vector<std::string>& paths) {
  std::vector<NamedPath> named;
  for (const std::string& path : paths) named.push_back({option, path});
  return named;
}

std::string Sci(double value) {
  if (!std::isfinite(value)) return "-";
  char buffer[64];
  std::snprintf(buffer, sizeof(buffer), "%.3e", value);
  return buffer;
}

std::string PadLeft(std::string text, std::size_t width) {
  if (text.size() < width) text.insert(0, width - text.size(), ' ');
  return text;
}

Status ParseCutoffSpec(const std::string& text, CutoffSpec* spec) {
  const auto colon = text.find(':');
  const std::string rule = text.substr(0, colon);
  const bool has_value = colon != std::string::npos;
  double value = 0.0;
  if (has_value && !ParseNumber(text.substr(colon + 1), &value)) {
    return Status::Invalid("--cutoff '" + text + "': '" +
                           text.substr(colon + 1) + "' is not a number");
  }
  if (rule == "detectable" || rule == "detectable-envelope") {
    if (has_value) {
      return Status::Invalid("--cutoff " + rule + " takes no value, got '" + text + "'");
    }
    spec->rule = CutoffRule::kDetectable;
    spec->detectable_envelope = rule == "detectable-envelope";
  } else if (rule == "relative") {
    spec->rule = CutoffRule::kRelative;
    if (has_value) spec->fraction = value;
    if (!(spec->fraction > 0.0 && spec->fraction < 1.0)) {
      return Status::Invalid("--cutoff relative:FRACTION needs 0 < FRACTION < 1, got " +
                             text.substr(colon + 1));
    }
  } else if (rule == "absolute") {
    spec->rule = CutoffRule::kAbsolute;
    if (has_value) spec->power_m2_s2 = value;
    if (!(spec->power_m2_s2 > 0.0 && spec->power_m2_s2 <= 1e6)) {
      return Status::Invalid("--cutoff absolute:POWER needs 0 < POWER <= 1e6 (m/s)^2, got " +
                             text.substr(colon + 1));
    }
  } else if (rule == "fixed") {
    spec->rule = CutoffRule::kFixed;
    if (!has_value) {
      return Status::Invalid("--cutoff fixed:HZ needs a frequency, e.g. fixed:25");
    }
    spec->fixed_hz = value;
    if (!(value >= 0.0)) {
      return Status::Invalid("--cutoff fixed:HZ needs HZ >= 0, got " +
                             text.substr(colon + 1));
    }
  } else {
    return Status::Invalid("--cutoff '" + text +
                           "': expected detectable, detectable-envelope, relative[:FRACTION], "
                           "absolute[:POWER] or fixed:HZ");
  }
  return Status::Ok();
}

Status ParseThresholdOptions(const std::string& pooling,
                             const std::string& extrapolated,
                             calib::CalibratorOptions* options) {
  if (pooling == "flights") {
    options->threshold_pooling = ThresholdPooling::kFlights;
  } else if (pooling == "windows") {
    options->threshold_pooling = ThresholdPooling::kWindows;
  } else if (pooling == "next-flight") {
    options->threshold_pooling = ThresholdPooling::kNextFlight;
  } else {
    return Status::Invalid("--threshold-pooling must be next-flight, windows or flights, got '" +
                           pooling + "'");
  }
  if (extrapolated != "scaled" && extrapolated != "global") {
    return Status::Invalid("--extrapolated-threshold must be scaled or global, got '" +
                           extrapolated + "'");
  }
  options->scale_beyond_calibrated_speeds = extrapolated == "scaled";
  return Status::Ok();
}

std::string FlagWording(std::string message) {
  // Library wording -> flag wording, longest phrases first.
  static const std::pair<const char*, const char*> kFlagWords[] = {
      {"sample_rate_hz must be in (0, 100000] Hz", "--rate must be in (0, 100000] Hz"},
      {"; set sample_rate_hz", "; pass --rate"},
      {"bin_width_mps must be in", "--bin-width must be in"},
      {"a wider bin_width_mps", "a wider --bin-width"},
      {"fp_rate must be in", "--fp-rate must be in"},
      {"cutoff.fraction of the relative rule must be in (0, 1), got ",
       "--cutoff relative:FRACTION needs 0 < FRACTION < 1, got "},
      {"cutoff.power_m2_s2 of the absolute rule must be in (0, 1e6] (m/s)^2, got ",
       "--cutoff absolute:POWER needs 0 < POWER <= 1e6 (m/s)^2, got "},
      {"cutoff.fixed_hz of the fixed rule must be >= 0, got ",
       "--cutoff fixed:HZ needs HZ >= 0, got "},
      {"or a fixed cut-off (cutoff.fixed_hz)", "or --cutoff fixed:HZ"},
      {"cutoff.fixed_hz ", "--cutoff fixed:"},
      {"(cutoff rule detectable or fixed)", "(--cutoff detectable or fixed)"},
      {"speed_model needs Ceres", "--speed-model needs Ceres"},
  };
  for (const auto& [library, flag] : kFlagWords) {
    const std::size_t at = message.find(library);
    if (at != std::string::npos) message.replace(at, std::strlen(library), flag);
  }
  return message;
}

Status WithFlagNames(const Status& status) {
  if (status.ok()) return status;
  const std::string message = FlagWording(status.message());
  switch (status.code()) {
    case StatusCode::kInvalidArgument: return Status::Invalid(message);
    case StatusCode::kInputError: return Status::Input(message);
    case StatusCode::kConfigError: return Status::Config(message);
    case StatusCode::kOutputError: return Status::Output(message);
    case StatusCode::kUnavailable: return Status::Unavailable(message);
    case StatusCode::kOk: break;
  }
  return status;
}

std::string ImuOffReason(const std::string& name, const std::string& config_name,
                         const DetectorConfig& config) {
  return config.has_imu() ? name + " has no IMU columns qw,qx,qy,qz,ax,ay,az,wx,wy,wz"
                          : config_name + " has no imu block";
}

Status PrepareImuChannel(const std::string& name, const std::string& config_name,
                         const DetectorConfig& config, double latency_s,
                         VelocityStream* stream, bool* on, std::string* off_reason) {
  *on = false;
  off_reason->clear();
  std::string missing;
  const bool columns = HasImuColumns(*stream, &missing);
  if (!columns && !missing.empty()) {
    return Status::Input(name + ": the IMU channel needs the column(s) " + missing +
                         " beside the ones present");
  }
  if (!config.has_imu() || !columns) {
    *off_reason = ImuOffReason(name, config_name, config);
    return Status::Ok();
  }
  // The residual's own checks: finite values, unit quaternions.
  std::vector<double> residual[3];
  LOSTPLOT_RETURN_IF_ERROR(ComputeImuResidual(*stream, config.imu.residual,
                                              config.signal.max_gap_periods, residual));
  LOSTPLOT_RETURN_IF_ERROR(ShiftImuColumns(latency_s, stream));
  *on = true;
  return Status::Ok();
}

}  // namespace lostplot::cli
