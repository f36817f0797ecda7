#include "distributed.h"

#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <memory>
#include <mutex>
#include <sstream>

#include "lostplot/calib/calibration_stats.h"
#include "lostplot/base/sha256.h"
#include "lostplot/calib/stats_inputs.h"
#include "lostplot/detector/detector_config.h"
#include "lostplot/base/file_io.h"
#include "lostplot/base/number_format.h"
#include "lostplot/sim/campaign_shard.h"
#include "mpi_runner.h"

namespace lostplot::cli {
namespace {

// Joins the failures (at most 10 quoted) into one message, with the code of
// the first (so that the exit code is the one a single process gives).
Status Failures(const std::vector<std::string>& failures, std::size_t total,
                const char* what, StatusCode code) {
  std::string message = std::to_string(failures.size()) + " of " +
                        std::to_string(total) + " " + what + " failed:";
  for (std::size_t i = 0; i < failures.size() && i < 10; ++i) {
    message += "\n  " + failures[i];
  }
  if (failures.size() > 10) message += "\n  ...";
  switch (code) {
    case StatusCode::kInvalidArgument:
      return Status::Invalid(message);
    case StatusCode::kConfigError:
      return Status::Config(message);
    case StatusCode::kOutputError:
      return Status::Output(message);
    case StatusCode::kUnavailable:
      return Status::Unavailable(message);
    default:
      return Status::Input(message);
  }
}

// A run summary as one line of numbers (exact round trip), then its detail.
std::string EncodeSummary(const sim::RunSummary& s) {
  std::string out;
  auto number = [&out](double v) {
    AppendNumber(v, &out);
    out += ' ';
  };
  number(static_cast<double>(s.outcome));
  number(s.end_time_s);
  number(static_cast<double>(s.physics_steps));
  number(static_cast<double>(s.samples));
  number(s.velocity_rmse_mps);
  number(static_cast<double>(s.label_windows));
  number(static_cast<double>(s.faulty_windows));
  number(s.velocity_nees_mean);
  number(s.state_nees_mean);
  for (double v : s.block_nees_mean) number(v);
  number(s.tracking_rms_m);
  number(static_cast<double>(s.updates_accepted));
  number(static_cast<double>(s.updates_rejected));
  number(static_cast<double>(s.mujoco_warnings));
  out += '\n';
  std::string detail = s.detail;
  for (char& c : detail) {
    if (c == '\n') c = ' ';
  }
  return out + detail + '\n';
}

bool DecodeSummary(std::istringstream* in, sim::RunSummary* s) {
  std::string line, detail;
  if (!std::getline(*in, line) || !std::getline(*in, detail)) return false;
  std::istringstream numbers(line);
  std::vector<double> v;
  std::string word;
  while (numbers >> word) {
    double x = 0.0;
    if (!ParseNumber(word, &x)) return false;
    v.push_back(x);
  }
  if (v.size() != 18) return false;
  s->outcome = static_cast<sim::RunOutcome>(static_cast<int>(v[0]));
  s->end_time_s = v[1];
  s->physics_steps = static_cast<long>(v[2]);
  s->samples = static_cast<std::size_t>(v[3]);
  s->velocity_rmse_mps = v[4];
  s->label_windows = static_cast<std::size_t>(v[5]);
  s->faulty_windows = static_cast<std::size_t>(v[6]);
  s->velocity_nees_mean = v[7];
  s->state_nees_mean = v[8];
  for (int b = 0; b < 5; ++b) s->block_nees_mean[b] = v[9 + b];
  s->tracking_rms_m = v[14];
  s->updates_accepted = static_cast<long>(v[15]);
  s->updates_rejected = static_cast<long>(v[16]);
  s->mujoco_warnings = static_cast<int>(v[17]);
  s->detail = detail;
  return true;
}

// An input's provenance and flight time as text.
std::string EncodeProvenance(const InputProvenance& p, double flight_time_s) {
  std::string out = (p.sha256.empty() ? "-" : p.sha256) + " ";
  for (std::int64_t v :
       {p.samples, p.windows, p.healthy_windows, p.excluded_faulty_windows}) {
    AppendInt(v, &out);
    out += ' ';
  }
  AppendNumber(flight_time_s, &out);
  return out + "\n" + p.path;
}

bool DecodeProvenance(const std::string& text, InputProvenance* p,
                      double* flight_time_s) {
  const std::size_t newline = text.find('\n');
  if (newline == std::string::npos) return false;
  std::istringstream in(text.substr(0, newline));
  std::string sha, flight;
  if (!(in >> sha >> p->samples >> p->windows >> p->healthy_windows >>
        p->excluded_faulty_windows >> flight)) {
    return false;
  }
  p->sha256 = sha == "-" ? "" : sha;
  p->path = text.substr(newline + 1);
  return ParseNumber(flight, flight_time_s);
}

// What the calibrator reads of a stream, as bytes: the source, the SHA-256,
// then each column as a count and its raw values.
template <typename T>
void AppendColumn(const std::vector<T>& column, std::string* out) {
  const std::uint64_t n = column.size();
  out->append(reinterpret_cast<const char*>(&n), sizeof(n));
  out->append(reinterpret_cast<const char*>(column.data()), n * sizeof(T));
}

template <typename T>
bool ReadColumn(const std::string& in, std::size_t* at,
                std::vector<T>* column) {
  std::uint64_t n = 0;
  if (in.size() - *at < sizeof(n)) return false;
  std::memcpy(&n, in.data() + *at, sizeof(n));
  *at += sizeof(n);
  if ((in.size() - *at) / sizeof(T) < n) return false;
  column->resize(n);
  // memcpy of zero bytes still needs valid pointers: an empty vector's
  // data() may be null.
  if (n > 0) std::memcpy(column->data(), in.data() + *at, n * sizeof(T));
  *at += n * sizeof(T);
  return true;
}

std::string EncodeCalibrationStream(const VelocityStream& s,
                                    const std::string& sha256) {
  std::string out;
  AppendColumn(std::vector<char>(s.source.begin(), s.source.end()), &out);
  AppendColumn(std::vector<char>(sha256.begin(), sha256.end()), &out);
  for (const std::vector<double>* c :
       {&s.t_s, &s.vx_mps, &s.vy_mps, &s.vz_mps, &s.vx_true_mps, &s.vy_true_mps,
        &s.vz_true_mps}) {
    AppendColumn(*c, &out);
  }
  AppendColumn(s.label, &out);
  return out;
}

bool DecodeCalibrationStream(const std::string& in, VelocityStream* s,
                             std::string* sha256) {
  std::size_t at = 0;
  std::vector<char> source, sha;
  if (!ReadColumn(in, &at, &source) || !ReadColumn(in, &at, &sha)) return false;
  s->source.assign(source.begin(), source.end());
  sha256->assign(sha.begin(), sha.end());
  for (std::vector<double>* c :
       {&s->t_s, &s->vx_mps, &s->vy_mps, &s->vz_mps, &s->vx_true_mps,
        &s->vy_true_mps, &s->vz_true_mps}) {
    if (!ReadColumn(in, &at, c)) return false;
  }
  return ReadColumn(in, &at, &s->label) && at == in.size();
}

}  // namespace

bool UseDistributedPath(const std::string& shard_or_stats_out) {
  return !shard_or_stats_out.empty() || LaunchedByMpiLauncher();
}

Status RunCampaignDistributed(const sim::CampaignConfig& campaign, int jobs,
                              const std::string& output_dir,
                              const std::string& shard_text) {
  MpiWorld world;
  Status status = GetMpiWorld(&world);
  if (!status.ok()) return status;
  sim::ShardSpec shard;
  if (!shard_text.empty()) {
    status = sim::ParseShardSpec(shard_text, &shard);
    if (!status.ok()) return status;
  }
  const std::vector<std::size_t> runs = sim::ShardRuns(campaign, shard);
  const std::string what =
      shard_text.empty() ? std::string("campaign ") + campaign.name
                         : "campaign " + campaign.name + " shard " + shard_text;
  sim::CampaignOptions options;
  options.jobs = jobs;
  options.output_dir = output_dir;
  sim::CampaignResult result;
  std::vector<std::string> failures;
  StatusCode failure_code = StatusCode::kOk;  // Of the first failure.
  if (world.size == 1) {
    // One process: the campaign's own thread pool.
    Info(what + ": " + std::to_string(runs.size()) + " of " +
         std::to_string(campaign.runs.size()) + " runs, " +
         std::to_string(jobs) + " jobs");
    status = shard_text.empty()
                 ? sim::RunCampaign(campaign, options, &result)
                 : sim::RunCampaignShard(campaign, options, shard, &result);
    if (!status.ok()) return status;
  } else {
    // MPI: rank 0 creates the folder (and tells every rank if it cannot).
    if (!world.root()) GlobalVerbosity().quiet = true;
    std::string unused;
    Status ready;
    if (world.root()) {
      // Every run checked before anything is written (as one process does).
      ready = sim::CheckCampaignRuns(campaign, runs);
      std::error_code error;
      if (ready.ok()) std::filesystem::create_directories(output_dir + "/streams", error);
      if (error) {
        ready = Status::Output(
            output_dir + ": cannot create the folder: " + error.message());
      }
    }
    status = ShareFromRoot(ready, &unused);
    if (!status.ok()) return world.root() ? status : Status::Ok();
    Info(what + ": " + std::to_string(runs.size()) + " runs over " +
         std::to_string(world.size) + " MPI ranks");
    result.summaries.resize(campaign.runs.size());
    result.digests.resize(campaign.runs.size());
    status = RunMpiWorkQueue(
        runs.size(),
        [&](std::size_t task, std::string* payload) -> Status {
          sim::CampaignRunOutput output;
          const Status s =
              sim::SimulateCampaignRun(campaign, runs[task], &output);
          *payload =
              EncodeSummary(output.summary) + output.digest + "\n" + output.csv;
          return s;
        },
        [&](std::size_t task, const Status& s, std::string* payload) {
          const sim::CampaignRun& run = campaign.runs[runs[task]];
          const std::string name =
              "run " + std::to_string(run.run) + " (" + run.file + "): ";
          std::istringstream in(*payload);
          std::string digest;
          if (!DecodeSummary(&in, &result.summaries[runs[task]]) ||
              !std::getline(in, digest)) {
            failures.push_back(name +
                               (s.ok() ? "malformed result" : s.message()));
            if (failure_code == StatusCode::kOk) failure_code = s.code();
            return;
          }
          if (!s.ok()) {
            failures.push_back(name + s.message());
            if (failure_code == StatusCode::kOk) failure_code = s.code();
            return;
          }
          result.digests[runs[task]] = digest;
          const std::size_t csv_at = static_cast<std::size_t>(in.tellg());
          const Status w = WriteFileAtomically(output_dir + "/" + run.file,
                                               payload->substr(csv_at));
          if (!w.ok()) {
            failures.push_back(name + w.message());
            if (failure_code == StatusCode::kOk) failure_code = w.code();
          }
        });
    if (!status.ok()) return status;
    if (!world.root()) return Status::Ok();
    if (!failures.empty())
      return Failures(failures, runs.size(), "runs", failure_code);
    if (shard_text.empty()) {
      status = sim::WriteCampaignIndex(campaign, output_dir, &result);
    } else {
      status = sim::WriteShardIndex(campaign, output_dir, shard, &result);
    }
    if (!status.ok()) return status;
  }
  for (std::size_t i : runs) {
    const sim::RunSummary& s = result.summaries[i];
    Detail("run " + std::to_string(campaign.runs[i].run) + " " +
           campaign.runs[i].file + ": " + sim::RunOutcomeName(s.outcome) +
           ", RMSE " + FormatNumber(s.velocity_rmse_mps) + " m/s");
  }
  Info(what + ": " + FormatNumber(result.flight_s) + " s of flight, " +
       std::to_string(result.crashed) + " crashed, " +
       std::to_string(result.flyaway) + " flyaways -> " + output_dir + "/" +
       (shard_text.empty() ? std::string("index.csv")
                           : sim::ShardIndexName(shard)) +
       (shard_text.empty() ? ", digest " + result.campaign_digest : ""));
  return Status::Ok();
}

Status RunCalibrationDistributed(const std::vector<std::string>& inputs,
                                 const InputOptions& input_options,
                                 const calib::CalibratorOptions& options,
                                 const std::string& stats_out,
                                 double imu_latency_s) {
  MpiWorld world;
  Status status = GetMpiWorld(&world);
  if (!status.ok()) return status;
  if (!world.root()) GlobalVerbosity().quiet = true;
  if (inputs.empty()) return Status::Invalid("no calibration input");
  calib::StatsBuildOptions build;
  build.signal = options.signal;
  build.bin_width_mps = options.bin_width_mps;
  build.labels = options.labels;
  // The rate: given, or the first input's (read by rank 0, shared).
  std::string rate_text;
  Status ready;
  if (world.root()) {
    double rate_hz = options.signal.sample_rate_hz;
    bool whole = true;
    if (!(rate_hz > 0.0) && StreamsInChunks(inputs.front(), input_options)) {
      // A stream CSV: its rate in chunks, not the whole log in memory.
      ready = calib::CsvStreamRateHz(inputs.front(), ChunkRows(), &rate_hz,
                                     &whole);
      if (ready.ok() && !whole && !(rate_hz > 0.0)) {
        ready = Status::Input(inputs.front() +
                              ": cannot tell the sample rate (fewer than "
                              "two samples); pass --rate");
      }
    } else if (!(rate_hz > 0.0) && BinaryStreamsInChunks(inputs.front(), input_options)) {
      // A binary log whose selection streams: its rate in chunks too.
      IntervalMedian median;
      std::vector<std::string> notes;
      ready = StreamBinary(
          inputs.front(), input_options,
          [&](const VelocityStream& chunk) {
            for (double t : chunk.t_s) median.Add(t);
            return Status::Ok();
          },
          &notes, &whole);
      whole = whole || median.overflowed();
      if (ready.ok() && !whole) {
        SayReadNotes(notes);
        rate_hz = NominalRateHz(median.RateHz());
        if (!(rate_hz > 0.0)) {
          ready = Status::Input(inputs.front() +
                                ": cannot tell the sample rate (fewer than "
                                "two samples); pass --rate");
        }
      }
    }
    if (!(rate_hz > 0.0) && ready.ok() && whole) {
      VelocityStream first;
      ready = LoadStream(inputs.front(), input_options, &first);
      if (ready.ok()) {
        rate_hz = StreamRateHz(first);
        if (!(rate_hz > 0.0)) {
          ready = Status::Input(inputs.front() +
                                ": cannot tell the sample rate (fewer than "
                                "two samples); pass --rate");
        }
      }
    }
    rate_text = FormatNumber(rate_hz);
  }
  status = ShareFromRoot(ready, &rate_text);
  if (!status.ok()) return world.root() ? status : Status::Ok();
  double rate_hz = 0.0;
  ParseNumber(rate_text, &rate_hz);
  calib::StatsGeometry geometry;
  status = calib::StatsGeometryForRate(build, rate_hz, &geometry);
  if (!status.ok()) return status;  // The same on every rank.
  std::unique_ptr<calib::CalibrationStats> local;
  status = calib::CalibrationStats::Create(geometry, &local);
  if (!status.ok()) return status;
  // The IMU block, written only when an input has the IMU columns.
  calib::ImuStatsGeometry imu_geometry;
  imu_geometry.bin_width_mps = geometry.bin_width_mps;
  imu_geometry.speed_bins = geometry.speed_bins;
  imu_geometry.latency_s = imu_latency_s;
  std::unique_ptr<calib::ImuStats> imu;
  status = calib::ImuStats::Create(imu_geometry, &imu);
  if (!status.ok()) return status;
  local->set_imu(std::move(imu));
  if (world.size > 1) {
    Info("calibrate: " + std::to_string(inputs.size()) + " inputs over " +
         std::to_string(world.size) + " MPI ranks");
  }
  // Each input adds to this rank's statistics; its provenance goes to rank 0.
  std::vector<InputProvenance> provenance(inputs.size());
  std::vector<double> flight_s(inputs.size(), 0.0);
  std::vector<std::string> failures;
  StatusCode failure_code = StatusCode::kOk;  // Of the first failure.
  status = RunMpiWorkQueue(
      inputs.size(),
      [&](std::size_t i, std::string* payload) -> Status {
        InputProvenance p;
        double flight = 0.0;
        // A stream CSV streams in chunks (bounded memory); other inputs,
        // and labelled ones, are read whole.
        bool whole = true;
        Status s;
        if (StreamsInChunks(inputs[i], input_options)) {
          std::string reason;
          s = calib::AddCsvToStats(inputs[i], build.labels, ChunkRows(),
                                   local.get(), &p, &flight, &whole, &reason);
          if (!s.ok()) return s;
          if (!reason.empty()) {
            Detail("read: " + inputs[i] + ": read whole, not in chunks (" + reason + ")");
          }
        } else if (BinaryStreamsInChunks(inputs[i], input_options)) {
          // A binary log whose selection streams (no labels, the IMU
          // channel off).
          std::unique_ptr<calib::ChunkedStatsInput> chunked;
          s = calib::ChunkedStatsInput::Create(inputs[i], local.get(), &chunked);
          if (!s.ok()) return s;
          std::vector<std::string> notes;
          s = StreamBinary(
              inputs[i], input_options,
              [&](const VelocityStream& chunk) { return chunked->Add(chunk); }, &notes,
              &whole);
          if (!s.ok()) return s;
          whole = whole || chunked->overflowed();
          if (!whole) {
            SayReadNotes(notes);
            s = chunked->Finish(&p, &flight, &whole);
            if (!s.ok()) return s;
          }
        }
        if (whole) {
          VelocityStream stream;
          s = LoadStream(inputs[i], input_options, &stream);
          if (!s.ok()) return s;
          s = calib::AddStreamToStats(stream, inputs[i], build.labels,
                                      local.get(), &p, &flight);
          if (!s.ok()) return s;
        }
        if (!Sha256File(inputs[i], &p.sha256).ok()) p.sha256.clear();
        *payload = EncodeProvenance(p, flight);
        return Status::Ok();
      },
      [&](std::size_t i, const Status& s, std::string* payload) {
        if (!s.ok()) {
          const bool named = s.message().find(inputs[i]) != std::string::npos;
          failures.push_back(named ? s.message()
                                   : inputs[i] + ": " + s.message());
          if (failure_code == StatusCode::kOk) failure_code = s.code();
        } else if (!DecodeProvenance(*payload, &provenance[i], &flight_s[i])) {
          failures.push_back(inputs[i] + ": malformed result");
        }
      });
  if (!status.ok()) return status;
  // Every rank's counts to rank 0, merged in rank order (counts add exactly).
  std::unique_ptr<calib::CalibrationStats> total;
  status = GatherToRoot(
      world.size == 1 ? std::string() : local->Format(),
      [&](int rank, std::string* text) -> Status {
        if (world.size == 1) {
          total = std::move(local);
          return Status::Ok();
        }
        std::unique_ptr<calib::CalibrationStats> part;
        Status s = calib::CalibrationStats::Parse(
            *text, "statistics of rank " + std::to_string(rank), &part);
        if (!s.ok()) return s;
        if (!total) {
          total = std::move(part);
          return Status::Ok();
        }
        return total->Merge(*part);
      });
  if (!world.root()) return Status::Ok();
  if (!status.ok()) return status;
  if (!failures.empty())
    return Failures(failures, inputs.size(), "inputs", failure_code);
  // Flight times and inputs in input order.
  for (std::size_t i = 0; i < inputs.size(); ++i) {
    total->AddFlightTime(flight_s[i]);
    total->AddInput(provenance[i]);
  }
  status = WriteOutput(stats_out, total->Format());
  if (!status.ok()) return status;
  Info("calibrate: " + std::to_string(inputs.size()) + " inputs, " +
       std::to_string(total->windows()) + " healthy windows, " +
       std::to_string(total->excluded_faulty_windows()) +
       " labelled faulty and left out, " +
       FormatNumber(total->flight_time_s()) + " s of flight -> " + stats_out);
  return Status::Ok();
}

Status ReadInputsOverMpi(const std::vector<std::string>& paths,
                         const InputOptions& input_options,
                         std::vector<VelocityStream>* streams,
                         std::vector<calib::CalibrationInput>* inputs,
                         MpiRead* read) {
  *read = MpiRead();
  if (!LaunchedByMpiLauncher()) return Status::Ok();
  MpiWorld world;
  Status status = GetMpiWorld(&world);
  if (!status.ok()) return status;
  if (world.size == 1) return Status::Ok();
  read->used = true;
  if (!world.root()) GlobalVerbosity().quiet = true;
  Info("calibrate: reading " + std::to_string(paths.size()) + " inputs over " +
       std::to_string(world.size) + " MPI ranks");
  streams->assign(paths.size(), VelocityStream());
  inputs->assign(paths.size(), calib::CalibrationInput());
  std::vector<std::string> failures;
  StatusCode failure_code = StatusCode::kOk;  // Of the first failure.
  status = RunMpiWorkQueue(
      paths.size(),
      [&](std::size_t i, std::string* payload) -> Status {
        VelocityStream stream;
        const Status s = LoadStream(paths[i], input_options, &stream);
        if (!s.ok()) return s;
        std::string sha256;
        if (!Sha256File(paths[i], &sha256).ok()) sha256.clear();
        *payload = EncodeCalibrationStream(stream, sha256);
        return Status::Ok();
      },
      [&](std::size_t i, const Status& s, std::string* payload) {
        std::string sha256;
        if (!s.ok()) {
          const bool named = s.message().find(paths[i]) != std::string::npos;
          failures.push_back(named ? s.message()
                                   : paths[i] + ": " + s.message());
          if (failure_code == StatusCode::kOk) failure_code = s.code();
        } else if (!DecodeCalibrationStream(*payload, &(*streams)[i],
                                            &sha256)) {
          failures.push_back(paths[i] + ": malformed result");
        } else {
          (*inputs)[i].stream = &(*streams)[i];
          (*inputs)[i].path = paths[i];
          (*inputs)[i].sha256 = sha256;
        }
        payload->clear();
      });
  if (!status.ok()) return status;
  if (!world.root()) {
    read->done = true;
    return Status::Ok();
  }
  if (!failures.empty())
    return Failures(failures, paths.size(), "inputs", failure_code);
  return Status::Ok();
}

}  // namespace lostplot::cli
