// A ServiceListener that writes one JSON object per line for every event
// (`lostplot serve`'s output), each line handed to a sink at once so that
// the caller can write and flush it.
//
// Lines (every one has "type"):
//   start    {"type":"start","version":..,"input":..,"udp_port":..,"estimators":[..]}
//   config   {"type":"config","estimator":..,"path":..,"reason":"start|commit|reload","after_t":..}
//   decision {"type":"decision","estimator":..,"t":..,"status":..,"speed_mps":..,"bin":..,
//             "cutoff_hz":..,"score_m2_s2":..,"threshold_m2_s2":..,"window_flagged":..,
//             "flagged":..,"health":..}
//   state    {"type":"state","estimator":..,"t":..,"from":..,"to":..}
//   error    {"type":"error","kind":..,"estimator":..,"line":..,"message":..}
//   learn    {"type":"learn","estimator":..,"learning":..,"windows":..}
//   commit   {"type":"commit","estimator":..,"config":..,"stats":..,"windows":..,
//             "populated_bins":..,"threshold_m2_s2":..,"relative_error_bound":..,
//             "marginal_cutoff_bins":..,"out_of_range_quantiles":..}
//   status   {"type":"status","uptime_s":..,"lines":..,"received":..,"dropped":..,
//             "malformed":..,"suppressed_errors":..,"estimators":[{..},..]}
// Numbers are in shortest round-trip form; non-finite numbers are null.
//
// Lines are written with JsonWriter (compact layout) into buffers reserved
// at construction, so that a decision allocates nothing.
#pragma once

#include <functional>
#include <string>
#include <string_view>

#include "lostplot/base/json_writer.h"
#include "lostplot/service/service.h"

namespace lostplot::service {

class JsonLinesListener : public ServiceListener {
 public:
  // `sink` receives each line with its newline. `service` names the
  // estimators; set it with set_service before the first event.
  explicit JsonLinesListener(std::function<void(std::string_view)> sink);

  void set_service(const Service* service) { service_ = service; }
  // Writes the start line.
  void WriteStart(const std::string& version, const std::string& input, int udp_port);

  void OnDecision(int estimator, const Decision& decision, Health health) override;
  void OnHealthChange(int estimator, double t_s, Health from, Health to) override;
  void OnError(const ServiceError& error) override;
  void OnConfig(int estimator, const std::string& path, const std::string& reason,
                double t_s) override;
  void OnLearning(int estimator, bool learning, std::int64_t windows) override;
  void OnCommit(int estimator, const std::string& config_path, const std::string& stats_path,
                const calib::StatsConfigSummary& summary, const DetectorConfig& config) override;
  void OnStatus(const ServiceStatus& status) override;

 private:
  void Begin(const char* type);
  void Key(const char* key);
  void Str(std::string_view value);
  void Num(double value);
  void Int(long long value);
  void Bool(bool value);
  void Name(int estimator);
  void End();

  std::function<void(std::string_view)> sink_;
  const Service* service_ = nullptr;
  // The line being written, and the line handed to the sink (with its
  // newline); both reserved at construction.
  JsonWriter json_;
  std::string line_;
};

}  // namespace lostplot::service
