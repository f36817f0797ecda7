// lostplot inspect: what a log holds (topics or message types, their types,
// counts, rates, time span, instances), which of them lostplot can use as
// velocity, and the exact --topic / --instance flags to choose one.
#include <memory>

#include "commands.h"
#include "lostplot/base/number_format.h"
#include "lostplot/readers/log_reader.h"

namespace lostplot::cli {
namespace {

struct InspectArgs {
  std::string input;
  InputOptions input_options;
  bool messages = false;
  bool features = false;
  bool json = false;
  std::string output;
};

// What inspect says of a stream CSV.
struct CsvSummary {
  std::size_t samples = 0;
  double first_s = 0.0, last_s = 0.0;  // times of the first and last sample
  double median_rate_hz = 0.0;         // MedianSampleRateHz of every time
  bool label = false, truth = false, fault = false;  // optional columns
};

// The summary of the stream CSV `path` read in chunks of ChunkRows() rows
// (memory bounded by a chunk and the distinct sample intervals), with the
// errors of reading it whole. Sets *whole (the caller reads it whole) when
// its intervals are too many to count.
Status SummarizeCsvInChunks(const std::string& path, CsvSummary* summary,
                            bool* whole) {
  *whole = false;
  std::unique_ptr<StreamCsvReader> reader;
  Status status = StreamCsvReader::Open(path, &reader);
  if (!status.ok()) return status;
  IntervalMedian median;
  VelocityStream chunk;
  while (true) {
    status = reader->Read(ChunkRows(), &chunk);
    if (!status.ok()) return status;
    if (chunk.size() == 0) break;
    if (summary->samples == 0) summary->first_s = chunk.t_s.front();
    summary->samples += chunk.size();
    summary->last_s = chunk.t_s.back();
    summary->label = chunk.has_label();
    summary->truth = chunk.has_truth();
    summary->fault = chunk.has_fault();
    for (double t : chunk.t_s) median.Add(t);
  }
  if (median.overflowed()) {
    *whole = true;
    return Status::Ok();
  }
  summary->median_rate_hz = median.RateHz();
  return Status::Ok();
}

Status RunInspect(const InspectArgs& args) {
  Status status =
      CheckOutputPaths({{"input", args.input}}, {{"-o", args.output}});
  if (!status.ok()) return status;
  if (args.features) {
    std::string out;
    for (const auto& [name, built] : readers::OptionalFeatures()) {
      out += name + ": " + (built ? "built" : "not built") + "\n";
    }
#ifdef LOSTPLOT_ROS2_NODE
    out += "ros2-node: built (lostplot_ros2, CycloneDDS)\n";
#else
    out += "ros2-node: not built (needs cyclonedds-dev and cyclonedds-tools)\n";
#endif
    return WriteOutput(args.output, out);
  }
  if (args.input.empty()) return Status::Invalid("inspect: give a FILE");
  // Opened once: a named pipe or process substitution is read whole here.
  readers::LogInput input;
  status = readers::OpenLogInput(args.input, &input);
  if (!status.ok()) return status;
  if (input.format == readers::LogFormat::kStreamCsv) {
    CsvSummary summary;
    bool whole = true;
    if (StreamsInChunks(args.input, args.input_options)) {
      status = SummarizeCsvInChunks(args.input, &summary, &whole);
      if (!status.ok()) return status;
    }
    if (whole) {
      VelocityStream stream;
      std::vector<std::string> notes;
      readers::ReadOptions csv_options;
      csv_options.limits = args.input_options.limits();
      status = readers::ReadVelocity(input, csv_options, &stream, &notes);
      if (!status.ok()) return status;
      summary = CsvSummary{stream.size(), 0.0, 0.0, 0.0, stream.has_label(),
                           stream.has_truth(), stream.has_fault()};
      if (stream.size() > 0) {
        summary.first_s = stream.t_s.front();
        summary.last_s = stream.t_s.back();
        summary.median_rate_hz = MedianSampleRateHz(stream.t_s);
      }
    }
    std::string out = "file: " + args.input + "\nformat: stream-csv\nsamples: " +
                      std::to_string(summary.samples) + "\n";
    if (summary.samples > 0) {
      out += "time: " + FormatNumber(summary.first_s) + " .. " +
             FormatNumber(summary.last_s) + " s\nmedian rate: " +
             FormatNumber(summary.median_rate_hz) + " Hz\n";
    }
    out += std::string("columns: t,vx,vy,vz") + (summary.label ? ",label" : "") +
           (summary.truth ? ",vx_true,vy_true,vz_true" : "") +
           (summary.fault ? ",fault" : "") + "\nvelocity source: the file itself\n";
    return WriteOutput(args.output, out);
  }
  readers::ReadOptions options;
  options.topic = args.input_options.topic;
  options.instance = args.input_options.instance;
  options.from_poses = args.input_options.from_poses;
  options.accept_world_frame = args.input_options.frame == "world";
  options.imu_topic = args.input_options.imu_topic;
  options.imu_instance = args.input_options.imu_instance;
  options.attitude_topic = args.input_options.attitude_topic;
  options.limits = args.input_options.limits();
  readers::LogContents contents;
  status = readers::ReadLog(input, options, &contents);
  if (!status.ok()) return status;
  return WriteOutput(args.output,
                     args.json ? readers::FormatInspectJson(contents, options, args.messages)
                               : readers::FormatInspectReport(contents, options, args.messages));
}

}  // namespace

void AddInspectCommand(CLI::App* app, Runner* runner) {
  auto args = std::make_shared<InspectArgs>();
  CLI::App* command = app->add_subcommand(
      "inspect",
      "What a log holds and which of it lostplot can read as velocity");
  command->footer(
      "Reads PX4 ULog, ArduPilot DataFlash .bin, ROS 1 bags, MCAP, ROS 2 .db3\n"
      "and bag folders, EuRoC/OpenVINS/VINS-Mono CSV, TUM trajectories and the\n"
      "velocity-stream CSV. Lists every topic with its type, instance, count,\n"
      "rate and time span, marks those with velocity or poses with the flags\n"
      "that select them, and names the default velocity source.");
  command->add_option("input", args->input, "Log file or ROS 2 bag folder");
  AddInputOptions(command, &args->input_options);
  command->add_flag("--messages", args->messages,
                    "Also list the log's own text messages (ULog logged "
                    "strings, DataFlash MSG)");
  command->add_flag("--features", args->features,
                    "List the optional readers this build has (lz4, zstd, "
                    "bz2, sqlite3) and whether the ROS 2 node was built");
  command->add_flag("--json", args->json, "Write the report as one JSON object");
  command->add_option("-o,--output", args->output,
                      "Output file (default: standard output)");
  command->callback([args, runner] {
    *runner = [args]() -> Status { return RunInspect(*args); };
  });
}

}  // namespace lostplot::cli
