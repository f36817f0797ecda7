#include "lostplot/sim/multi_campaign.h"

#include <yaml-cpp/yaml.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <mutex>
#include <thread>

#include "lostplot/base/file_io.h"
#include "lostplot/base/number_format.h"
#include "yaml_util.h"

namespace lostplot::sim {
namespace {

std::string FlightName(int flight) {
  char buffer[16];
  std::snprintf(buffer, sizeof(buffer), "%03d", flight);
  return buffer;
}

}  // namespace

double MultiCampaign::TotalDuration() const {
  double total = 0.0;
  for (const MultiFlight& f : flights) total += f.config.scenario.duration_s;
  return total;
}

Status LoadMultiCampaign(const std::string& path, MultiCampaign* campaign) {
  *campaign = MultiCampaign();
  campaign->source = path;
  std::string text;
  LOSTPLOT_RETURN_IF_ERROR(ReadFile(path, &text));
  YAML::Node root;
  LOSTPLOT_RETURN_IF_ERROR(yaml::Parse(text, path, &root));
  const yaml::Where where{path, ""};
  LOSTPLOT_RETURN_IF_ERROR(yaml::CheckMap(root, where,
                           {"schema_version", "name", "imu_columns", "scenario", "flights"}));
  LOSTPLOT_RETURN_IF_ERROR(yaml::CheckSchema(root, where));
  LOSTPLOT_RETURN_IF_ERROR(yaml::GetString(root, "name", where, &campaign->name));
  LOSTPLOT_RETURN_IF_ERROR(
      yaml::GetBool(root, "imu_columns", where, &campaign->imu_columns));
  std::string scenario_path;
  LOSTPLOT_RETURN_IF_ERROR(yaml::GetString(root, "scenario", where, &scenario_path));
  if (scenario_path.empty())
    return yaml::Error(where.Child("scenario"), root, "missing");
  MultiScenarioConfig base;
  LOSTPLOT_RETURN_IF_ERROR(LoadMultiScenario(yaml::Resolve(yaml::DirName(path), scenario_path),
                              &base));
  for (const EstimatorSpec& e : base.estimators)
    campaign->estimators.push_back(e.name);
  const YAML::Node flights = root["flights"];
  if (!flights || !flights.IsSequence() || flights.size() == 0)
    return yaml::Error(where.Child("flights"), root, "missing (a list)");
  for (std::size_t i = 0; i < flights.size(); ++i) {
    const YAML::Node node = flights[i];
    const yaml::Where at = where.Child("flights").Index(i);
    LOSTPLOT_RETURN_IF_ERROR(yaml::CheckMap(
        node, at, {"seed", "duration_s", "speed_mps", "fly_on", "faults"}));
    MultiFlight flight;
    flight.flight = static_cast<int>(i);
    flight.config = base;
    int seed = 1;
    LOSTPLOT_RETURN_IF_ERROR(yaml::GetInt(node, "seed", at, &seed));
    if (seed < 0) return yaml::Error(at.Child("seed"), node, "negative");
    flight.seed = static_cast<std::uint64_t>(seed);
    LOSTPLOT_RETURN_IF_ERROR(yaml::GetDouble(node, "duration_s", at,
                              &flight.config.scenario.duration_s));
    LOSTPLOT_RETURN_IF_ERROR(yaml::GetDouble(node, "speed_mps", at,
                              &flight.config.scenario.trajectory.speed_mps));
    std::string fly_on;
    LOSTPLOT_RETURN_IF_ERROR(yaml::GetString(node, "fly_on", at, &fly_on));
    if (!fly_on.empty()) {
      flight.config.fly_on = -1;
      for (std::size_t e = 0; e < base.estimators.size(); ++e) {
        if (base.estimators[e].name == fly_on)
          flight.config.fly_on = static_cast<int>(e);
      }
      if (flight.config.fly_on < 0) {
        return yaml::Error(at.Child("fly_on"), node["fly_on"],
                           "not an estimator of the scenario");
      }
    }
    if (node["faults"]) {
      YAML::Node fault_root;
      fault_root["schema_version"] = 1;
      fault_root["faults"] = node["faults"];
      YAML::Emitter emitter;
      emitter << fault_root;
      LOSTPLOT_RETURN_IF_ERROR(ParseFaults(emitter.c_str(),
                            path + " flights[" + std::to_string(i) + "]",
                            &flight.faults));
    }
    LOSTPLOT_RETURN_IF_ERROR(flight.config.Validate());
    LOSTPLOT_RETURN_IF_ERROR(CheckFaultsFit(flight.config.scenario, flight.faults));
    campaign->flights.push_back(std::move(flight));
  }
  return Status::Ok();
}

Status RunMultiCampaign(const MultiCampaign& campaign, int jobs,
                        const std::string& output_dir,
                        MultiCampaignSummary* summary) {
  if (jobs < 1 || jobs > 256) return Status::Invalid("jobs out of [1, 256]");
  std::error_code ec;
  std::filesystem::create_directories(output_dir + "/streams", ec);
  if (ec) {
    return Status::Output(output_dir +
                          "/streams: cannot create: " + ec.message());
  }
  const auto start = std::chrono::steady_clock::now();
  const std::size_t n = campaign.flights.size();
  std::vector<MultiSimulationResult> results(n);
  std::vector<Status> statuses(n, Status::Ok());
  std::atomic<std::size_t> next{0};
  auto worker = [&] {
    while (true) {
      const std::size_t i = next.fetch_add(1);
      if (i >= n) return;
      const MultiFlight& f = campaign.flights[i];
      SimulationOptions options;
      options.seed = f.seed;
      options.imu_columns = campaign.imu_columns;
      statuses[i] =
          RunMultiEstimatorSimulation(f.config, f.faults, options, &results[i]);
      if (!statuses[i].ok()) continue;
      for (std::size_t e = 0; e < results[i].streams.size(); ++e) {
        const std::string file = output_dir + "/streams/" +
                                 FlightName(f.flight) + "_" +
                                 campaign.estimators[e] + ".csv";
        const Status written = WriteStreamCsv(file, results[i].streams[e]);
        if (!written.ok()) statuses[i] = written;
        // The stream is written; free it.
        results[i].streams[e] = VelocityStream();
      }
    }
  };
  std::vector<std::thread> threads;
  for (int j = 0; j < jobs; ++j) threads.emplace_back(worker);
  for (std::thread& t : threads) t.join();
  for (const Status& s : statuses) LOSTPLOT_RETURN_IF_ERROR(s);

  *summary = MultiCampaignSummary();
  summary->smoother_solves.assign(campaign.estimators.size(), 0);
  summary->smoother_solve_wall_s.assign(campaign.estimators.size(), 0.0);
  summary->smoother_solve_cpu_s.assign(campaign.estimators.size(), 0.0);
  std::string index =
      "flight,seed,estimator,file,duration_s,outcome,rmse_mps,faulty_windows,"
      "label_windows,smoother_solves,smoother_ms_per_update\n";
  for (std::size_t i = 0; i < n; ++i) {
    const MultiFlight& f = campaign.flights[i];
    const MultiSimulationResult& r = results[i];
    summary->flight_s += r.summary.end_time_s;
    if (r.summary.outcome == RunOutcome::kCrashed) ++summary->crashed;
    if (r.summary.outcome == RunOutcome::kFlyaway) ++summary->flyaway;
    for (std::size_t e = 0; e < r.estimators.size(); ++e) {
      const EstimatorSummary& es = r.estimators[e];
      summary->smoother_solves[e] += es.smoother.solves;
      summary->smoother_solve_wall_s[e] += es.smoother.solve_wall_s;
      summary->smoother_solve_cpu_s[e] += es.smoother.solve_cpu_s;
      const double ms = es.smoother.solves
                            ? 1e3 * es.smoother.solve_cpu_s / es.smoother.solves
                            : 0.0;
      index += FlightName(f.flight) + "," + std::to_string(f.seed) + "," +
               es.name + ",streams/" + FlightName(f.flight) + "_" + es.name +
               ".csv," + FormatNumber(r.summary.end_time_s) + "," +
               RunOutcomeName(r.summary.outcome) + "," +
               FormatNumber(es.velocity_rmse_mps) + "," +
               std::to_string(es.faulty_windows) + "," +
               std::to_string(es.label_windows) + "," +
               std::to_string(es.smoother.solves) + "," + FormatNumber(ms) +
               "\n";
    }
  }
  LOSTPLOT_RETURN_IF_ERROR(WriteFileAtomically(output_dir + "/index.csv", index));
  summary->wall_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start)
          .count();
  return Status::Ok();
}

}  // namespace lostplot::sim
