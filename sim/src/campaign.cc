#include "lostplot/sim/campaign.h"

#include <atomic>
#include <cstdio>
#include <filesystem>
#include <mutex>
#include <set>
#include <thread>

#include "lostplot/base/file_io.h"
#include "lostplot/base/json_writer.h"
#include "lostplot/base/number_format.h"
#include "lostplot/sim/digest.h"
#include "flight.h"
#include "yaml_util.h"

namespace lostplot::sim {
namespace {

using yaml::Where;

// The file name's stem ("configs/faults/spikes.yaml" -> "spikes").
std::string Stem(const std::string& path) {
  std::string name = path.substr(path.find_last_of('/') + 1);
  const auto dot = name.find_last_of('.');
  return dot == std::string::npos ? name : name.substr(0, dot);
}

std::string Padded(int value, int width) {
  std::string text = std::to_string(value);
  while (static_cast<int>(text.size()) < width) text = "0" + text;
  return text;
}

}  // namespace

double CampaignConfig::TotalDuration() const {
  double total = 0.0;
  for (const CampaignRun& run : runs) total += run.duration_s;
  return total;
}

Status LoadCampaign(const std::string& path, CampaignConfig* campaign) {
  std::string text;
  Status status = ReadFile(path, &text);
  if (!status.ok()) return Status::Config(status.message());
  YAML::Node root;
  status = yaml::Parse(text, path, &root);
  if (!status.ok()) return status;
  const Where where{path, ""};
  status = yaml::CheckMap(root, where,
                          {"schema_version", "name", "imu_columns", "groups"});
  if (!status.ok()) return status;
  status = yaml::CheckSchema(root, where);
  if (!status.ok()) return status;
  *campaign = CampaignConfig();
  campaign->source = path;
  campaign->name = Stem(path);
  status = yaml::GetString(root, "name", where, &campaign->name);
  if (!status.ok()) return status;
  status = yaml::GetBool(root, "imu_columns", where, &campaign->imu_columns);
  if (!status.ok()) return status;
  const YAML::Node groups = root["groups"];
  if (!groups || !groups.IsSequence() || groups.size() == 0) {
    return yaml::Error(where.Child("groups"), root,
                       "expected a non-empty list of groups");
  }
  const std::string base = yaml::DirName(path);
  int run_number = 0;
  for (std::size_t g = 0; g < groups.size(); ++g) {
    const YAML::Node group = groups[g];
    const Where gw = where.Child("groups").Index(g);
    status = yaml::CheckMap(
        group, gw, {"scenarios", "faults", "seeds", "rates_hz", "duration_s"});
    if (!status.ok()) return status;
    std::vector<std::string> scenario_paths, fault_paths{"none"};
    status = yaml::GetStringList(group, "scenarios", gw, &scenario_paths);
    if (!status.ok()) return status;
    if (scenario_paths.empty()) {
      return yaml::Error(gw.Child("scenarios"), group,
                         "expected at least one scenario");
    }
    status = yaml::GetStringList(group, "faults", gw, &fault_paths);
    if (!status.ok()) return status;
    // Seeds and rates: lists of numbers.
    std::vector<double> seeds, rates;
    for (const char* key : {"seeds", "rates_hz"}) {
      const YAML::Node list = group[key];
      std::vector<double>* out = std::string(key) == "seeds" ? &seeds : &rates;
      if (!list) continue;
      if (!list.IsSequence() || list.size() == 0) {
        return yaml::Error(gw.Child(key), list,
                           "expected a non-empty list of numbers");
      }
      for (std::size_t i = 0; i < list.size(); ++i) {
        double value = 0.0;
        if (!list[i].IsScalar() || !ParseNumber(list[i].Scalar(), &value)) {
          return yaml::Error(gw.Child(key).Index(i), list[i],
                             "expected a number");
        }
        if (out == &seeds &&
            (value < 0 || value != std::floor(value) || value > 4e18)) {
          return yaml::Error(gw.Child(key).Index(i), list[i],
                             "a seed is a non-negative integer, got '" +
                                 list[i].Scalar() + "'");
        }
        if (out == &rates && !(value >= 1.0 && value <= 1000.0)) {
          return yaml::Error(
              gw.Child(key).Index(i), list[i],
              "rate out of range [1, 1000] Hz: '" + list[i].Scalar() + "'");
        }
        out->push_back(value);
      }
    }
    if (seeds.empty()) seeds.push_back(1.0);
    // duration_s, when given, replaces the scenarios' own: it must be a
    // flight (the scenario's range is checked per run below, naming this
    // file).
    double duration = 0.0;
    status = yaml::GetDouble(group, "duration_s", gw, &duration);
    if (!status.ok()) return status;
    if (group["duration_s"] && !(duration > 0.0)) {
      return yaml::Error(gw.Child("duration_s"), group["duration_s"],
                         "must be positive (s), got " + group["duration_s"].Scalar());
    }
    // What this group sets, for the errors of the runs it makes.
    auto set_here = [&](double rate) {
      std::string what;
      if (duration > 0.0) what += "duration_s " + FormatNumber(duration);
      if (!rates.empty()) what += (what.empty() ? "" : ", ") + std::string("rate ") +
                                  FormatNumber(rate) + " Hz";
      return what;
    };
    auto in_group = [&](const Status& error, double rate) {
      const std::string what = set_here(rate);
      const int line = group.Mark().line >= 0 ? group.Mark().line + 1 : 0;
      return Status::Config(path + ": line " + std::to_string(line) + ": group " +
                            std::to_string(g) +
                            (what.empty() ? "" : " (which sets " + what + ")") +
                            ": " + error.message());
    };
    for (const std::string& scenario_rel : scenario_paths) {
      ScenarioConfig scenario;
      const std::string scenario_path = yaml::Resolve(base, scenario_rel);
      status = LoadScenario(scenario_path, &scenario);
      if (!status.ok()) return status;
      if (duration > 0.0) scenario.duration_s = duration;
      for (const std::string& fault_rel : fault_paths) {
        std::vector<FaultSpec> faults;
        std::string fault_path;
        if (fault_rel != "none") {
          fault_path = yaml::Resolve(base, fault_rel);
          status = LoadFaults(fault_path, &faults);
          if (!status.ok()) return status;
          status = CheckFaultsFit(scenario, faults);
          if (!status.ok()) return in_group(status, scenario.output_rate_hz);
        }
        std::vector<double> group_rates = rates;
        if (group_rates.empty()) group_rates.push_back(scenario.output_rate_hz);
        for (double rate : group_rates) {
          for (double seed : seeds) {
            CampaignRun run;
            run.run = ++run_number;
            run.scenario_path = scenario_path;
            run.scenario = scenario;
            run.scenario.output_rate_hz = rate;
            run.fault_path = fault_path;
            run.fault_name = fault_rel == "none" ? "none" : Stem(fault_path);
            run.faults = faults;
            run.seed = static_cast<std::uint64_t>(seed);
            run.rate_hz = rate;
            run.duration_s = scenario.duration_s;
            status = run.scenario.Validate();
            if (!status.ok()) return in_group(status, rate);
            run.file = "streams/run" + Padded(run.run, 4) + "_" +
                       scenario.name + "_" + run.fault_name + "_" +
                       FormatNumber(rate) + "hz_s" + std::to_string(run.seed) +
                       ".csv";
            campaign->runs.push_back(std::move(run));
          }
        }
      }
    }
  }
  return Status::Ok();
}

Status SimulateCampaignRun(const CampaignConfig& campaign, std::size_t index,
                           CampaignRunOutput* output) {
  *output = CampaignRunOutput();
  if (index >= campaign.runs.size()) {
    return Status::Invalid("run index " + std::to_string(index) +
                           " out of range");
  }
  const CampaignRun& run = campaign.runs[index];
  SimulationOptions sim_options;
  sim_options.seed = run.seed;
  sim_options.imu_columns = campaign.imu_columns;
  SimulationResult sim;
  Status status = RunSimulation(run.scenario, run.faults, sim_options, &sim);
  output->summary = sim.summary;
  if (!status.ok()) return status;
  sim.stream.comments.insert(sim.stream.comments.begin(),
                             "campaign " + campaign.name + ", run " +
                                 std::to_string(run.run) + ", fault file " +
                                 run.fault_name);
  output->csv = FormatStreamCsv(sim.stream);
  output->digest = HexDigest(Fnv1a64(output->csv));
  return Status::Ok();
}

Status CheckCampaignRuns(const CampaignConfig& campaign,
                         const std::vector<std::size_t>& selection) {
  for (std::size_t i : selection) {
    if (i >= campaign.runs.size()) {
      return Status::Invalid("run index " + std::to_string(i) + " out of range");
    }
  }
  std::set<std::string> airframes;
  for (std::size_t i : selection) {
    const CampaignRun& run = campaign.runs[i];
    if (!airframes.insert(run.scenario.airframe_path).second) continue;
    internal::Flight flight;
    const Status loaded = flight.Load(run.scenario, run.faults);
    if (!loaded.ok()) {
      return Status::Config(campaign.source + ": run " + std::to_string(run.run) +
                            " (" + run.scenario_path + "): " + loaded.message() +
                            "; nothing was written");
    }
  }
  return Status::Ok();
}

Status RunCampaignSelection(const CampaignConfig& campaign,
                            const CampaignOptions& options,
                            const std::vector<std::size_t>& selection,
                            CampaignResult* result) {
  if (options.jobs < 1 || options.jobs > 256) {
    return Status::Invalid("--jobs " + std::to_string(options.jobs) +
                           " out of range [1, 256]");
  }
  LOSTPLOT_RETURN_IF_ERROR(CheckCampaignRuns(campaign, selection));
  std::error_code error;
  std::filesystem::create_directories(options.output_dir + "/streams", error);
  if (error) {
    return Status::Output(options.output_dir +
                          ": cannot create the folder: " + error.message());
  }
  const std::size_t n = campaign.runs.size();
  *result = CampaignResult();
  result->summaries.resize(n);
  result->digests.resize(n);
  std::vector<Status> statuses(selection.size());
  // Workers take runs in order; each run depends only on its own inputs, so
  // the output does not depend on the number of jobs or their timing.
  std::atomic<std::size_t> next{0};
  std::mutex done_mutex;
  std::size_t done = 0;
  auto worker = [&] {
    while (true) {
      const std::size_t s = next.fetch_add(1);
      if (s >= selection.size()) return;
      const std::size_t i = selection[s];
      CampaignRunOutput output;
      Status status = SimulateCampaignRun(campaign, i, &output);
      if (status.ok()) {
        result->digests[i] = output.digest;
        status = WriteFileAtomically(
            options.output_dir + "/" + campaign.runs[i].file, output.csv);
      }
      result->summaries[i] = output.summary;
      statuses[s] = status;
      if (options.on_run_done) {
        std::lock_guard<std::mutex> lock(done_mutex);
        options.on_run_done(++done, campaign.runs[i].file);
      }
    }
  };
  const int jobs = static_cast<int>(std::min<std::size_t>(
      options.jobs, std::max<std::size_t>(selection.size(), 1)));
  std::vector<std::thread> threads;
  for (int j = 1; j < jobs; ++j) threads.emplace_back(worker);
  worker();
  for (std::thread& thread : threads) thread.join();
  for (const Status& status : statuses) {
    if (!status.ok()) return status;
  }
  return Status::Ok();
}

const char* CampaignIndexHeader() {
  return "run,scenario,fault,seed,file,healthy,rate_hz,duration_s,outcome,end_"
         "time_s,"
         "rmse_mps,faulty_fraction,velocity_nees,digest";
}

void AppendCampaignIndexRow(const CampaignRun& run, const RunSummary& s,
                            const std::string& digest, std::string* index) {
  const bool healthy = run.faults.empty();
  *index += std::to_string(run.run) + "," + run.scenario.name + "," +
            run.fault_name + "," + std::to_string(run.seed) + "," + run.file +
            "," + (healthy ? "1" : "0") + ",";
  AppendNumber(run.rate_hz, index);
  *index += ',';
  AppendNumber(run.duration_s, index);
  *index += std::string(",") + RunOutcomeName(s.outcome) + ",";
  AppendNumber(s.end_time_s, index);
  *index += ',';
  AppendNumber(s.velocity_rmse_mps, index);
  *index += ',';
  AppendNumber(s.faulty_fraction(), index);
  *index += ',';
  AppendNumber(s.velocity_nees_mean, index);
  *index += "," + digest;
}

void CampaignTotals::Add(bool healthy, const RunSummary& s) {
  ++runs;
  healthy_runs += healthy;
  (healthy ? healthy_label_windows : faulty_label_windows) +=
      static_cast<double>(s.label_windows);
  (healthy ? healthy_faulty_windows : faulty_faulty_windows) +=
      static_cast<double>(s.faulty_windows);
  flight_s += s.end_time_s;
  crashed += s.outcome == RunOutcome::kCrashed;
  flyaway += s.outcome == RunOutcome::kFlyaway;
}

Status WriteCampaignFiles(const std::string& campaign_name,
                          const std::string& index,
                          const CampaignTotals& totals,
                          const std::string& output_dir,
                          std::string* campaign_digest) {
  // The digest covers the index text before it is written, so index.csv and
  // summary.json are written together, all or nothing.
  Status status = CampaignDigestOfIndex(output_dir, index, campaign_digest);
  if (!status.ok()) return status;
  const CampaignTotals& t = totals;
  JsonWriter json(JsonWriter::Layout::kIndented);
  json.BeginObject();
  json.Key("campaign").String(campaign_name);
  json.Key("runs").Int(t.runs);
  json.Key("healthy_runs").Int(t.healthy_runs);
  json.Key("faulty_runs").Int(t.runs - t.healthy_runs);
  json.Key("flight_s").Number(t.flight_s);
  json.Key("crashed").Int(t.crashed);
  json.Key("flyaway").Int(t.flyaway);
  json.Key("faulty_window_fraction_healthy_runs")
      .Number(t.healthy_label_windows
                  ? t.healthy_faulty_windows / t.healthy_label_windows
                  : 0.0);
  json.Key("faulty_window_fraction_faulty_runs")
      .Number(t.faulty_label_windows
                  ? t.faulty_faulty_windows / t.faulty_label_windows
                  : 0.0);
  json.Key("digest").String(*campaign_digest);
  json.EndObject();
  const std::string summary = json.str();
  return WriteFilesAtomically({{output_dir + "/index.csv", index},
                               {output_dir + "/summary.json", summary}});
}

Status WriteCampaignIndex(const CampaignConfig& campaign,
                          const std::string& output_dir,
                          CampaignResult* result) {
  std::string index = std::string(CampaignIndexHeader()) + "\n";
  CampaignTotals totals;
  for (std::size_t i = 0; i < campaign.runs.size(); ++i) {
    const CampaignRun& run = campaign.runs[i];
    const RunSummary& s = result->summaries[i];
    totals.Add(run.faults.empty(), s);
    AppendCampaignIndexRow(run, s, result->digests[i], &index);
    index += '\n';
  }
  result->flight_s = totals.flight_s;
  result->crashed = totals.crashed;
  result->flyaway = totals.flyaway;
  return WriteCampaignFiles(campaign.name, index, totals, output_dir,
                            &result->campaign_digest);
}

Status RunCampaign(const CampaignConfig& campaign,
                   const CampaignOptions& options, CampaignResult* result) {
  std::vector<std::size_t> all(campaign.runs.size());
  for (std::size_t i = 0; i < all.size(); ++i) all[i] = i;
  Status status = RunCampaignSelection(campaign, options, all, result);
  if (!status.ok()) return status;
  return WriteCampaignIndex(campaign, options.output_dir, result);
}

}  // namespace lostplot::sim
