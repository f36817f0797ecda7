#include "flight.h"

#include <mujoco/mujoco.h>

#include <chrono>
#include <cmath>
#include <mutex>

#include "flight_loop.h"
#include "lostplot/base/number_format.h"
#include "lostplot/sim/faults.h"

namespace lostplot::sim::internal {
namespace {

// MuJoCo's default warning handler prints and writes MUJOCO_LOG.TXT; the
// library must do neither. Warnings are still counted in mjData::warning and
// reported in RunSummary::mujoco_warnings.
void SilentWarning(const char*) {}

std::mutex& LoadMutex() {
  static std::mutex mutex;
  return mutex;
}

}  // namespace

EkfFlightEstimator::EkfFlightEstimator(const EkfConfig& config,
                                       const ImuConfig& imu,
                                       double gravity_mps2)
    : ekf_(config, imu, gravity_mps2) {}

void EkfFlightEstimator::Initialize(double, const EkfState& state) {
  ekf_.Initialize(state);
}

void EkfFlightEstimator::Propagate(const ImuSample& sample,
                                   double previous_t_s) {
  ekf_.Propagate(sample.accel_mps2, sample.gyro_rps, sample.t_s - previous_t_s);
}

void EkfFlightEstimator::Fuse(const Measurement& meas, SensorKind kind,
                              const MeasurementSigma& sigma, double age_s,
                              double time_s) {
  switch (kind) {
    case SensorKind::kPose:
      ekf_.UpdatePose(meas.sensor, meas.value, meas.world_q_body,
                      sigma.position_m, sigma.attitude_rad, age_s, time_s);
      break;
    case SensorKind::kPosition:
      ekf_.UpdatePosition(meas.sensor, meas.value, sigma.position_m, age_s,
                          time_s);
      break;
    case SensorKind::kBodyVelocity:
      ekf_.UpdateBodyVelocity(meas.sensor, meas.value, sigma.velocity_mps,
                              age_s, time_s);
      break;
  }
}

void Flight::ModelDeleter::operator()(mjModel_* model) const {
  mj_deleteModel(model);
}

Flight::Flight() = default;
Flight::~Flight() = default;

Status Flight::Load(const ScenarioConfig& scenario,
                    const std::vector<FaultSpec>& faults) {
  Status status = CheckFaultsFit(scenario, faults);
  if (!status.ok()) return status;
  wall_start_ = std::chrono::steady_clock::now();
  scenario_ = scenario;
  faults_ = faults;
  static std::once_flag handlers_once;
  std::call_once(handlers_once, [] { mju_user_warning = SilentWarning; });
  {
    std::lock_guard<std::mutex> lock(LoadMutex());
    char error[1024] = "";
    model_.reset(mj_loadXML(scenario.airframe_path.c_str(), nullptr, error,
                            sizeof(error)));
    if (!model_) {
      return Status::Config(scenario.source + ": airframe '" +
                            scenario.airframe + "': cannot load " +
                            scenario.airframe_path + ": " + error);
    }
  }
  const mjModel* m = model_.get();
  if (std::fabs(m->opt.timestep - 0.001) > 1e-12) {
    return Status::Config(
        scenario.airframe_path +
        ": option timestep must be 0.001 s (physics at 1 kHz)");
  }
  if (m->nq != 7 || m->nv != 6) {
    return Status::Config(scenario.airframe_path +
                          ": expected one free body (nq 7, nv 6)");
  }
  status = ReadAirframe(m, scenario.airframe_path, &airframe_);
  if (!status.ok()) return status;
  gravity_mps2_ = -m->opt.gravity[2];
  return Status::Ok();
}

void Flight::Fly(const FlightOptions& options,
                 std::vector<FlightEstimatorSlot>* slots,
                 RunSummary* summary) {
  // The stages of every physics step are FlightLoop's (flight_loop.h).
  FlightLoop loop(scenario_, faults_, airframe_, model_.get(), gravity_mps2_,
                  options, slots, summary);
  loop.Run();
  summary->total_wall_s = std::chrono::duration<double>(
                              std::chrono::steady_clock::now() - wall_start_)
                              .count();
}

std::vector<std::string> FlightComments(const std::string& first,
                                        const ScenarioConfig& scenario,
                                        double output_rate_hz,
                                        const std::vector<FaultSpec>& faults,
                                        const RunSummary& summary,
                                        const std::string& columns) {
  std::string fault_list;
  for (const FaultSpec& f : faults) {
    if (!fault_list.empty()) fault_list += ", ";
    fault_list += f.name + " (" + FaultTypeName(f.type) + " on " + f.sensor +
                  ", " + FormatNumber(f.start_s) + " s for " +
                  FormatNumber(f.duration_s) + " s)";
  }
  return {first,
          "duration_s " + FormatNumber(scenario.duration_s) +
              ", output_rate_hz " + FormatNumber(output_rate_hz) +
              ", physics 1000 Hz",
          "faults: " + (fault_list.empty() ? std::string("none") : fault_list),
          std::string("outcome: ") + RunOutcomeName(summary.outcome) +
              (summary.detail.empty() ? "" : " (" + summary.detail + ")"),
          columns};
}

}  // namespace lostplot::sim::internal
