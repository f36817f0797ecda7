#include "lostplot/sim/multi_estimator.h"

#include <memory>
#include <string>
#include <vector>

#include "flight.h"

namespace lostplot::sim {
namespace {

// internal::FlightEstimator on the sliding-window smoother (smoother.h).
class SmootherFlightEstimator final : public internal::FlightEstimator {
 public:
  SmootherFlightEstimator(const SmootherConfig& config, const ImuConfig& imu,
                          double gravity_mps2)
      : smoother_(config, imu, gravity_mps2) {}
  void Initialize(double t_s, const EkfState& state) override {
    smoother_.Initialize(t_s, state);
  }
  void Propagate(const ImuSample& sample, double) override {
    smoother_.AddImu(sample.accel_mps2, sample.gyro_rps, sample.t_s);
  }
  void Fuse(const Measurement& meas, SensorKind kind,
            const internal::MeasurementSigma& sigma, double age_s,
            double time_s) override {
    const double stamp = time_s - age_s;
    switch (kind) {
      case SensorKind::kPose:
        smoother_.AddPose(stamp, meas.value, meas.world_q_body,
                          sigma.position_m, sigma.attitude_rad);
        break;
      case SensorKind::kPosition:
        smoother_.AddPosition(stamp, meas.value, sigma.position_m);
        break;
      case SensorKind::kBodyVelocity:
        smoother_.AddBodyVelocity(stamp, meas.value, sigma.velocity_mps);
        break;
    }
  }
  const EkfState& state() const override { return smoother_.state(); }
  const Eigen::Vector3d& acceleration_world_mps2() const override {
    return smoother_.acceleration_world_mps2();
  }
  const Eigen::Vector3d& angular_rate_body_rps() const override {
    return smoother_.angular_rate_body_rps();
  }
  Eigen::Vector3d VelocityBody() const override {
    return smoother_.VelocityBody();
  }
  const SmootherStats& stats() const { return smoother_.stats(); }

 private:
  SlidingWindowSmoother smoother_;
};

}  // namespace

Status RunMultiEstimatorSimulation(const MultiScenarioConfig& config_in,
                                   const std::vector<FaultSpec>& faults,
                                   const SimulationOptions& options,
                                   MultiSimulationResult* result) {
  MultiScenarioConfig config = config_in;
  ScenarioConfig& scenario = config.scenario;
  if (options.duration_s > 0.0) scenario.duration_s = options.duration_s;
  Status status = config.Validate();
  if (!status.ok()) return status;

  // The faults and the airframe.
  internal::Flight flight;
  status = flight.Load(scenario, faults);
  if (!status.ok()) return status;

  // The estimators and their streams.
  const std::size_t count = config.estimators.size();
  result->streams.assign(count, VelocityStream());
  result->estimators.assign(count, EstimatorSummary());
  std::vector<std::unique_ptr<internal::FlightEstimator>> estimators;
  std::vector<const SmootherFlightEstimator*> smoothers(count, nullptr);
  std::vector<internal::FlightEstimatorSlot> slots(count);
  for (std::size_t e = 0; e < count; ++e) {
    const EstimatorSpec& spec = config.estimators[e];
    if (spec.backend == EstimatorBackend::kEkf) {
      estimators.push_back(std::make_unique<internal::EkfFlightEstimator>(
          scenario.ekf, scenario.imu, flight.gravity_mps2()));
    } else {
      auto smoother = std::make_unique<SmootherFlightEstimator>(
          spec.smoother, scenario.imu, flight.gravity_mps2());
      smoothers[e] = smoother.get();
      estimators.push_back(std::move(smoother));
    }
    internal::FlightEstimatorSlot& slot = slots[e];
    slot.estimator = estimators.back().get();
    slot.sensors = spec.sensors;
    slot.init_stream = "init_" + spec.name;
    slot.output_rate_hz = spec.output_rate_hz;
    slot.stream = &result->streams[e];
    slot.stream->source = scenario.name + "/" + spec.name;
  }

  // The flight loop with every estimator.
  internal::FlightOptions flight_options;
  flight_options.seed = options.seed;
  flight_options.fly_on = config.fly_on;
  flight_options.imu_columns = options.imu_columns;
  for (const EstimatorSpec& spec : config.estimators) {
    LOSTPLOT_RETURN_IF_ERROR(
        CheckImuColumnsFit(scenario, spec.output_rate_hz, options));
  }
  RunSummary& summary = result->summary;
  flight.Fly(flight_options, &slots, &summary);
  for (const internal::FlightEstimatorSlot& slot : slots) {
    if (!slot.imu_status.ok()) return slot.imu_status;
  }

  // The estimators' summaries and comments.
  for (std::size_t e = 0; e < count; ++e) {
    const EstimatorSpec& spec = config.estimators[e];
    const internal::FlightEstimatorSlot& slot = slots[e];
    VelocityStream& out = *slot.stream;
    EstimatorSummary& es = result->estimators[e];
    es.name = spec.name;
    es.samples = out.size();
    es.velocity_rmse_mps = slot.velocity_rmse_mps;
    es.label_windows = slot.labels.windows;
    es.faulty_windows = slot.labels.faulty;
    if (smoothers[e]) es.smoother = smoothers[e]->stats();
    std::string sensors;
    for (const std::string& s : spec.sensors)
      sensors += (sensors.empty() ? "" : "+") + s;
    out.comments = internal::FlightComments(
        "lostplot replicate: scenario " + scenario.name + ", estimator " +
            spec.name + " (" + (smoothers[e] ? "smoother" : "ekf") + " on " +
            sensors + ")" +
            (static_cast<int>(e) == config.fly_on ? ", flown on" : "") +
            ", seed " + std::to_string(options.seed),
        scenario, spec.output_rate_hz, faults, summary,
        std::string("columns: t s; vx,vy,vz estimated body-frame velocity "
                    "m/s; *_true true body-frame velocity m/s; label 0/1 per "
                    "0.1 s window (mean |error| > 0.2 m/s); fault active "
                    "faults on this estimator's sensors or the IMU") +
            (options.imu_columns ? kImuColumnsComment : ""));
  }
  summary.samples = count == 0 ? 0 : result->estimators[0].samples;
  return Status::Ok();
}

}  // namespace lostplot::sim
