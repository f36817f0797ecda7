// What every subcommand of the lostplot executable shares: exit codes,
// messages, input loading and output writing.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "lostplot/calib/calibrator.h"
#include "lostplot/base/file_io.h"
#include "lostplot/base/status.h"
#include "lostplot/detector/black_box_detector.h"
#include "lostplot/detector/imu_consistency.h"
#include "lostplot/detector/stream.h"
#include "lostplot/readers/log_reader.h"

namespace lostplot::cli {

// Documented exit codes (README, `lostplot --help`).
enum ExitCode : int {
  kExitOk = 0,
  kExitInternal = 1,     // An unexpected internal error.
  kExitUsage = 2,        // Bad command line.
  kExitInput = 3,        // An input file is unreadable or malformed.
  kExitConfig = 4,       // A configuration is malformed or does not fit.
  kExitOutput = 5,       // An output could not be written.
  kExitUnavailable = 6,  // A feature was built without its dependency.
};

int ExitCodeFor(const Status& status);

// Global verbosity, set by --quiet / --verbose on any subcommand.
struct Verbosity {
  bool quiet = false;
  bool verbose = false;
};
Verbosity& GlobalVerbosity();

// Messages to stderr: Info unless --quiet, Detail only with --verbose,
// Warning always.
void Info(const std::string& message);
void Detail(const std::string& message);
void Warning(const std::string& message);

// A subcommand's work, chosen during parsing and run after it.
using Runner = std::function<Status()>;

// Options that select what to read from an input log.
struct InputOptions {
  std::string topic;       // --topic: a topic or message name.
  int instance = -1;       // --instance: a multi-instance topic's instance.
  bool from_poses = false; // --from-poses: differentiate poses.
  std::string frame;       // --frame: "" (body) or "world".
  std::string imu_topic;      // --imu-topic: the IMU channel's IMU ("none": off).
  int imu_instance = -1;      // --imu-instance: that IMU's instance.
  std::string attitude_topic; // --attitude-topic: the IMU channel's attitude.
  // --max-speed: largest |vx|, |vy|, |vz| an input may hold, m/s (issue 20).
  double max_speed_mps = InputLimits().max_speed_mps;
  // The limits these options set.
  InputLimits limits() const {
    InputLimits l;
    l.max_speed_mps = max_speed_mps;
    return l;
  }
};
void AddInputOptions(CLI::App* command, InputOptions* options);
// A check for CLI11 options: a finite number > 0. (CLI::PositiveNumber's
// message prints the largest double in 309 digits.)
CLI::Validator PositiveFinite();

// Adds only --max-speed (for commands that read streams but no other log).
void AddMaxSpeedOption(CLI::App* command, double* max_speed_mps);

// Reads a velocity stream from `path` (the stream CSV; other formats where
// the readers support them).
Status LoadStream(const std::string& path, const InputOptions& options,
                  VelocityStream* stream);

// The sample rate to use: `requested_hz` if positive, else the stream's
// NominalRateHz (its median rate, rounded to an integer when within 1e-4 of
// one).
double ResolveRate(const VelocityStream& stream, double requested_hz);

// Streaming input (issue 17). An input is read in chunks of ChunkRows()
// samples, in memory bounded by the chunk and the analysis, when it is a
// regular file holding a velocity-stream CSV and no --topic, --instance,
// --from-poses or non-default --max-speed applies; every other input is read
// whole.
// ChunkRows() is 65536, or the environment's LOSTPLOT_CHUNK_ROWS (a whole
// number; 0 reads every input whole), which tests use to cut files at every
// chunk boundary.
std::size_t ChunkRows();
bool StreamsInChunks(const std::string& path, const InputOptions& options);

// The same for the binary logs (readers::StreamVelocity): a regular ULog,
// DataFlash, ROS 1 bag or MCAP file without --from-poses may stream. For
// such a `path`, StreamBinary hands its velocity to `sink` in chunks of
// ChunkRows() samples and gives the readers' notes, for SayReadNotes once
// the caller knows it keeps the result; or sets *whole (saying why with
// -v) when the selection needs the whole series: the caller then drops
// what `sink` got and reads it whole.
bool BinaryStreamsInChunks(const std::string& path, const InputOptions& options);
Status StreamBinary(const std::string& path, const InputOptions& options,
                    const readers::VelocityChunkSink& sink, std::vector<std::string>* notes,
                    bool* whole);
// The same for a caller that uses the IMU channel's columns or not
// (`imu_columns_used`; above: used): one that does not also streams a log
// whose default IMU channel stays on (readers::StreamVelocity).
Status StreamBinary(const std::string& path, const InputOptions& options,
                    bool imu_columns_used, const readers::VelocityChunkSink& sink,
                    std::vector<std::string>* notes, bool* whole);

// Says the readers' notes as LoadStream does: warnings for what changed the
// data, the first (the summary) as information, the rest as details (-v).
void SayReadNotes(const std::vector<std::string>& notes);

// One pass of an analysis over a chunked input: `begin` once with the
// sample rate, `add` for every chunk in order (an error, such as a full
// disk under an output written as it goes, ends the pass), `finish` at the
// end. A pass dropped before `finish` (a second pass at another rate) must
// leave no output behind.
struct ChunkedPass {
  std::function<Status(double rate_hz)> begin;
  std::function<Status(const VelocityStream& chunk)> add;
  std::function<Status()> finish;
};

// Runs a pass made by `make` over the stream CSV `path` in chunks, with
// `requested_hz` or else the median rate of the first chunk. The median rate
// of the whole input is counted on the way; when it differs from the first
// chunk's, a second pass at the right rate runs, so the result is always that
// of ResolveRate over the whole input. Sets *whole to true (and runs
// nothing to its end) when the input has too many distinct sample intervals
// to count; the caller then reads it whole.
Status RunChunked(const std::string& path, double requested_hz,
                  const std::function<ChunkedPass()>& make, bool* whole);

// Says (-v) that the whole input's median rate, `exact_hz`, differs from its
// first ChunkRows() samples' `first_hz`, so the input is read again at it
// (RunChunked; psd's chunked pass over a binary log).
void SayReadAgainAtRate(const std::string& path, double exact_hz, double first_hz);

// Parses a comma-separated list of numbers ("4,10,25"). Returns false when
// a field is empty or not a number. (A plain string option, parsed here, so
// that CLI11 does not take the positional arguments after it as more
// values.)
bool ParseNumberList(const std::string& text, std::vector<double>* values);

// Writes `text` to `path` with the output writer (lostplot/base/file_io.h:
// atomic for files, streamed to devices and FIFOs, through symlinks), or to
// standard output when `path` is "" or "-".
Status WriteOutput(const std::string& path, const std::string& text);

// Writes several outputs all-or-nothing (WriteFilesAtomically); an empty
// path is an output not asked for and is skipped.
Status WriteOutputs(const std::vector<OutputFile>& outputs);

// `paths` named `option` ("input", "--healthy"), for CheckOutputPaths, which
// every command calls before it runs.
std::vector<NamedPath> Named(const std::string& option,
                             const std::vector<std::string>& paths);

// Table cells of the printed summaries (beside base's Fixed): scientific
// (%.3e, "-" for a non-finite value), and a cell right-aligned to `width`.
std::string Sci(double value);
std::string PadLeft(std::string text, std::size_t width);

// Parses calibrate's --cutoff text: detectable | relative[:FRACTION] |
// absolute[:POWER] | fixed:HZ (calibrate, merge and the Python module take the same text).
Status ParseCutoffSpec(const std::string& text, CutoffSpec* spec);
// --threshold-pooling next-flight|windows|flights and
// --extrapolated-threshold scaled|global into `options`.
Status ParseThresholdOptions(const std::string& pooling,
                             const std::string& extrapolated,
                             calib::CalibratorOptions* options);
// `message` with the calibration library's wording of its option fields
// (sample_rate_hz, bin_width_mps, fp_rate, cutoff.*) replaced by the
// command line's flags (--rate, --bin-width, --fp-rate, --cutoff), so that
// calibrate and merge name what the user typed.
std::string FlagWording(std::string message);
// `status` with its message in FlagWording. Ok stays ok.
Status WithFlagNames(const Status& status);

// The ten IMU channel columns of a stream (kAttitudeColumns, then
// kImuColumns), and the input of row i. The stream must have them all and
// outlive this.
struct ImuColumnValues {
  const std::vector<double>* column[10] = {};

  explicit ImuColumnValues(const VelocityStream& stream) {
    for (int k = 0; k < 4; ++k) column[k] = stream.FindExtra(kAttitudeColumns[k]);
    for (int k = 0; k < 6; ++k) column[4 + k] = stream.FindExtra(kImuColumns[k]);
  }
  ImuSampleInput At(std::size_t i) const {
    ImuSampleInput in;
    for (int k = 0; k < 4; ++k) in.world_q_body[k] = (*column[k])[i];
    for (int k = 0; k < 3; ++k) in.f_body_mps2[k] = (*column[4 + k])[i];
    for (int k = 0; k < 3; ++k) in.w_body_rps[k] = (*column[7 + k])[i];
    return in;
  }
};

// Why the IMU channel is off for input `name` with the config `config_name`:
// the config has no imu block, or else the input has no IMU columns.
std::string ImuOffReason(const std::string& name, const std::string& config_name,
                         const DetectorConfig& config);
// Whether detect scores the IMU channel on `stream` (named `name` in
// messages) with `config`: the config has the imu block and the stream all
// ten columns qw..qz, ax..wz. When on, checks the columns (errors name the
// file, row and column) and applies `latency_s` (ShiftImuColumns); when
// off, *off_reason says why. Fails on a stream with only some of the
// columns. `detect FILE` and the Python module's detect share it.
Status PrepareImuChannel(const std::string& name, const std::string& config_name,
                         const DetectorConfig& config, double latency_s,
                         VelocityStream* stream, bool* on, std::string* off_reason);

}  // namespace lostplot::cli
