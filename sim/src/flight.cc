#include "flight.h"

#include <mujoco/mujoco.h>

#include <Eigen/Cholesky>
#include <algorithm>
#include <array>
#include <cmath>
#include <mutex>

#include "lostplot/detector/imu_consistency.h"
#include "lostplot/base/number_format.h"
#include "lostplot/sim/controller.h"
#include "lostplot/sim/faults.h"
#include "lostplot/sim/random.h"
#include "lostplot/sim/trajectory.h"

namespace lostplot::sim::internal {
namespace {

constexpr double kTwoPi = 6.283185307179586476925286766559;

// MuJoCo's default warning handler prints and writes MUJOCO_LOG.TXT; the
// library must do neither. Warnings are still counted in mjData::warning and
// reported in RunSummary::mujoco_warnings.
void SilentWarning(const char*) {}

std::mutex& LoadMutex() {
  static std::mutex mutex;
  return mutex;
}

struct DataDeleter {
  void operator()(mjData* d) const { mj_deleteData(d); }
};

// A monotonic stopwatch that only reads the clock when enabled.
class StageClock {
 public:
  explicit StageClock(bool enabled) : enabled_(enabled) {
    if (enabled_) last_ = std::chrono::steady_clock::now();
  }
  void Charge(double* seconds) {
    if (!enabled_) return;
    const auto now = std::chrono::steady_clock::now();
    *seconds += std::chrono::duration<double>(now - last_).count();
    last_ = now;
  }

 private:
  bool enabled_;
  std::chrono::steady_clock::time_point last_;
};

// The loop's state of one estimator.
struct Running {
  FlightEstimatorSlot* slot = nullptr;
  FlightEstimator* estimator = nullptr;
  // The EKF when it gets the diagnostics, else null.
  const ErrorStateEkf* diagnosed = nullptr;
  std::vector<bool> fuses;      // by scenario sensor index
  std::vector<int> own_faults;  // indices into the fault list
  Rng init_rng{1};
  bool ready = false;
  double time_s = 0.0;
  long output_index = 1;
  double nees_v_sum = 0.0, nees_x_sum = 0.0;
  double nees_block_sum[5] = {0.0, 0.0, 0.0, 0.0, 0.0};
  long nees_count = 0;
  // Index of the qw column in the stream's extras, or -1.
  int q_column = -1;
};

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
                 RunSummary* summary_out) {
  const ScenarioConfig& scenario = scenario_;
  const std::vector<FaultSpec>& faults = faults_;
  const Airframe& airframe = airframe_;
  const mjModel* m = model_.get();
  const double dt = m->opt.timestep;
  std::unique_ptr<mjData, DataDeleter> data(mj_makeData(m));
  mjData* d = data.get();
  const int body = mj_name2id(m, mjOBJ_BODY, "body");
  const double gravity = gravity_mps2_;
  const Eigen::Vector3d gravity_world(0.0, 0.0, -gravity);
  const double hover_speed = airframe.HoverRotorSpeed(gravity);

  // The shared parts of the loop, each with its own random stream.
  const std::uint64_t seed = options.seed;
  Trajectory trajectory(scenario.trajectory, scenario.duration_s,
                        Eigen::Vector2d(d->qpos[0], d->qpos[1]), seed);
  RotorDynamics rotors(airframe);
  DrydenWind wind(scenario.wind, DeriveSeed(seed, "wind"));
  ImuModel imu(scenario.imu, dt, DeriveSeed(seed, "imu"));
  PositionController controller(scenario.controller, airframe, gravity);
  FaultInjector injector(faults, scenario, DeriveSeed(seed, "faults"));
  Rng sensor_rng(DeriveSeed(seed, "sensors"));
  TruthHistory history(4096, dt);
  const std::size_t sensor_count = scenario.sensors.size();
  std::vector<double> next_sample_s(sensor_count);
  for (std::size_t s = 0; s < sensor_count; ++s) {
    next_sample_s[s] = 1.0 / scenario.sensors[s].rate_hz;
  }
  std::vector<Measurement> pending;
  pending.reserve(4096);
  // IMU latency as a ring of whole periods.
  const int imu_delay =
      static_cast<int>(std::lround(scenario.imu.latency_s / imu.output_dt_s()));
  std::vector<ImuSample> imu_queue(imu_delay + 1);
  long imu_count = 0;
  // The IMU samples the estimators took, for the IMU columns.
  ImuSeries seen_imu;
  seen_imu.source = scenario.name + " IMU";
  std::array<double, 4> rotor_command{};
  double blade_phase[4] = {0.0, 0.7, 1.9, 2.6};

  // The estimators: the sensors and faults of each, and its stream.
  std::vector<Running> estimators(slots->size());
  for (std::size_t e = 0; e < estimators.size(); ++e) {
    Running& est = estimators[e];
    est.slot = &(*slots)[e];
    est.estimator = est.slot->estimator;
    if (options.diagnostics) est.diagnosed = est.estimator->ekf();
    est.fuses.assign(sensor_count, false);
    for (std::size_t s = 0; s < sensor_count; ++s) {
      for (const std::string& name : est.slot->sensors)
        if (scenario.sensors[s].name == name) est.fuses[s] = true;
    }
    for (std::size_t f = 0; f < faults.size(); ++f) {
      const std::string target = ResolveSensorName(scenario, faults[f].sensor);
      bool own = target == "imu";
      for (const std::string& name : est.slot->sensors) own |= target == name;
      if (own) est.own_faults.push_back(static_cast<int>(f));
    }
    est.init_rng = Rng(DeriveSeed(seed, est.slot->init_stream));
    VelocityStream& stream = *est.slot->stream;
    if (est.diagnosed) {
      stream.extra_names = {kVarVxColumn, kVarVyColumn, kVarVzColumn,
                            kNisColumn, kNisDofColumn};
      stream.extra_columns.assign(5, {});
    }
    if (options.imu_columns) {
      est.q_column = static_cast<int>(stream.extra_names.size());
      for (const char* name : kAttitudeColumns) {
        stream.extra_names.push_back(name);
        stream.extra_columns.emplace_back();
      }
    }
    const std::size_t expected =
        static_cast<std::size_t>(scenario.duration_s *
                                 est.slot->output_rate_hz) +
        2;
    for (auto* column :
         {&stream.t_s, &stream.vx_mps, &stream.vy_mps, &stream.vz_mps,
          &stream.vx_true_mps, &stream.vy_true_mps, &stream.vz_true_mps}) {
      column->reserve(expected);
    }
    for (auto& column : stream.extra_columns) column.reserve(expected);
    stream.fault.reserve(expected);
  }
  // Which estimator's prediction a degenerate sensor falls back on: the
  // first that fuses it.
  std::vector<int> guess_estimator(sensor_count, -1);
  for (std::size_t s = 0; s < sensor_count; ++s) {
    for (std::size_t e = estimators.size(); e-- > 0;)
      if (estimators[e].fuses[s]) guess_estimator[s] = static_cast<int>(e);
  }
  const FlightEstimator& pilot = *estimators[options.fly_on].estimator;

  RunSummary& summary = *summary_out;
  summary = RunSummary();
  double tracking_sum = 0.0;
  long tracking_count = 0;
  StageClock clock(options.profile);
  const long steps = std::lround(scenario.duration_s / dt);
  long step = 0;
  for (; step < steps; ++step) {
    // Truth before the step.
    const Eigen::Quaterniond q(d->qpos[3], d->qpos[4], d->qpos[5], d->qpos[6]);
    const Eigen::Matrix3d rotation = q.toRotationMatrix();
    const Eigen::Vector3d velocity(d->qvel[0], d->qvel[1], d->qvel[2]);

    // Motors, wind and forces -> MuJoCo step.
    rotors.Step(rotor_command, dt);
    const Eigen::Vector3d wind_world =
        wind.Step(dt, (velocity - scenario.wind.mean_mps).norm());
    const Eigen::Vector3d air_body =
        rotation.transpose() * (velocity - wind_world);
    Eigen::Vector3d force_body, torque_body;
    rotors.ForceTorque(air_body, &force_body, &torque_body);
    const Eigen::Vector3d force_world = rotation * force_body;
    const Eigen::Vector3d torque_world = rotation * torque_body;
    for (int k = 0; k < 3; ++k) {
      d->xfrc_applied[6 * body + k] = force_world[k];
      d->xfrc_applied[6 * body + 3 + k] = torque_world[k];
    }
    mj_step(m, d);
    const double t_new = (step + 1) * dt;
    const Eigen::Vector3d new_position(d->qpos[0], d->qpos[1], d->qpos[2]);
    const Eigen::Quaterniond new_q =
        Eigen::Quaterniond(d->qpos[3], d->qpos[4], d->qpos[5], d->qpos[6])
            .normalized();
    const Eigen::Vector3d new_velocity(d->qvel[0], d->qvel[1], d->qvel[2]);
    const Eigen::Vector3d rate_body(d->qvel[3], d->qvel[4], d->qvel[5]);
    TruthSample truth;
    truth.t_s = t_new;
    truth.position_m = new_position;
    truth.velocity_mps = new_velocity;
    truth.world_q_body = new_q;
    history.Push(truth);
    clock.Charge(&summary.physics_wall_s);

    // End the run cleanly on a crash or a flyaway.
    const ReferenceState reference = trajectory.At(t_new);
    Eigen::Vector3d reference_position = reference.position_m;
    reference_position.z() += airframe.standing_height_m;
    bool finite = true;
    for (int k = 0; k < 7; ++k) finite = finite && std::isfinite(d->qpos[k]);
    const Eigen::Matrix3d new_rotation = new_q.toRotationMatrix();
    if (!finite) {
      summary.outcome = RunOutcome::kCrashed;
      summary.detail = "non-finite state";
    } else if (new_rotation(2, 2) < 0.0) {
      summary.outcome = RunOutcome::kCrashed;
      summary.detail = "flipped over";
    } else if (reference.phase == 2 &&
               t_new > trajectory.pattern_start_s() + 0.5 &&
               new_position.z() < 0.5 * airframe.standing_height_m) {
      summary.outcome = RunOutcome::kCrashed;
      summary.detail = "hit the ground in flight";
    } else if ((new_position - reference_position).norm() >
               scenario.flyaway_distance_m) {
      summary.outcome = RunOutcome::kFlyaway;
      summary.detail = "more than " +
                       FormatNumber(scenario.flyaway_distance_m) +
                       " m from the reference";
    }
    if (summary.outcome != RunOutcome::kCompleted) {
      summary.detail +=
          " at t = " + FormatNumber(std::round(t_new * 1000.0) / 1000.0) + " s";
      ++step;
      break;
    }
    if (reference.phase == 2) {
      tracking_sum +=
          (new_position - reference_position).head<2>().squaredNorm();
      ++tracking_count;
    }

    // IMU: the specific force over the step (Euler: exact), body frame.
    const Eigen::Vector3d accel_world = (new_velocity - velocity) / dt;
    const Eigen::Vector3d specific_force =
        new_rotation.transpose() * (accel_world - gravity_world);
    for (int k = 0; k < 4; ++k) {
      blade_phase[k] =
          std::fmod(blade_phase[k] +
                        airframe.blades_per_rotor * rotors.speeds_rps()[k] * dt,
                    kTwoPi);
    }
    ImuSample imu_sample;
    double speed_ratio[4];
    for (int k = 0; k < 4; ++k)
      speed_ratio[k] = rotors.speeds_rps()[k] / hover_speed;
    const bool imu_due =
        imu.Step(t_new, specific_force, rate_body, blade_phase, speed_ratio,
                 injector.ImuEffect(t_new), &imu_sample);

    // Exteroceptive sensors: a measurement from the truth history.
    for (std::size_t s = 0; s < sensor_count; ++s) {
      if (t_new + 1e-9 < next_sample_s[s]) continue;
      const SensorConfig& config = scenario.sensors[s];
      next_sample_s[s] += 1.0 / config.rate_hz;
      const int sensor = static_cast<int>(s);
      if (injector.Lost(sensor, t_new)) continue;
      const TruthSample& at =
          history.At(t_new - injector.ContentAge(sensor, t_new));
      const double factor =
          injector.NoiseFactor(sensor, t_new) *
          (1.0 + config.noise_speed_gain * at.velocity_mps.norm());
      Measurement meas;
      meas.sensor = sensor;
      meas.arrival_s =
          t_new + config.latency_s + injector.ExtraLatency(sensor, t_new);
      meas.assumed_age_s = config.latency_s;
      Eigen::Vector3d true_value;
      if (config.kind == SensorKind::kBodyVelocity) {
        true_value = at.world_q_body.conjugate() * at.velocity_mps;
        for (int k = 0; k < 3; ++k) {
          meas.value[k] = true_value[k] +
                          sensor_rng.Normal(factor * config.velocity_noise_mps);
        }
      } else {
        true_value = at.position_m;
        for (int k = 0; k < 3; ++k) {
          meas.value[k] = true_value[k] +
                          sensor_rng.Normal(factor * config.position_noise_m);
        }
        if (config.kind == SensorKind::kPose) {
          Eigen::Vector3d tilt;
          for (int k = 0; k < 3; ++k)
            tilt[k] = sensor_rng.Normal(factor * config.attitude_noise_rad);
          meas.world_q_body =
              (at.world_q_body * Eigen::Quaterniond(ExpSo3(tilt))).normalized();
        }
      }
      // The prediction of the first estimator fusing it, for faults that
      // fall back on it.
      Eigen::Vector3d guess = true_value;
      const int g = guess_estimator[s];
      if (g >= 0 && estimators[g].ready) {
        const FlightEstimator& guesser = *estimators[g].estimator;
        guess = config.kind == SensorKind::kBodyVelocity
                    ? guesser.VelocityBody()
                    : guesser.state().position_m;
      }
      injector.Apply(sensor, t_new, true_value, at.world_q_body, guess,
                     &meas.value, &meas.world_q_body);
      pending.push_back(meas);
    }
    clock.Charge(&summary.sensors_wall_s);

    // Estimators: each propagates with the (delayed) IMU sample, then takes
    // the measurements of its own sensors that arrived.
    if (imu_due) {
      imu_queue[imu_count % imu_queue.size()] = imu_sample;
      ++imu_count;
    }
    if (imu_due && imu_count > imu_delay) {
      const ImuSample& sample =
          imu_queue[(imu_count - 1 - imu_delay) % imu_queue.size()];
      if (options.imu_columns) {
        seen_imu.t_s.push_back(sample.t_s);
        seen_imu.ax_mps2.push_back(sample.accel_mps2.x());
        seen_imu.ay_mps2.push_back(sample.accel_mps2.y());
        seen_imu.az_mps2.push_back(sample.accel_mps2.z());
        seen_imu.wx_rps.push_back(sample.gyro_rps.x());
        seen_imu.wy_rps.push_back(sample.gyro_rps.y());
        seen_imu.wz_rps.push_back(sample.gyro_rps.z());
      }
      for (Running& est : estimators) {
        if (!est.ready) {
          // Start from the truth with errors drawn from the initial
          // covariance.
          const TruthSample& at = history.At(sample.t_s);
          EkfState init;
          const EkfConfig& e = scenario.ekf;
          for (int k = 0; k < 3; ++k) {
            init.position_m[k] =
                at.position_m[k] +
                est.init_rng.Normal(e.initial_position_sigma_m);
            init.velocity_mps[k] =
                at.velocity_mps[k] +
                est.init_rng.Normal(e.initial_velocity_sigma_mps);
          }
          Eigen::Vector3d tilt;
          for (int k = 0; k < 3; ++k)
            tilt[k] = est.init_rng.Normal(e.initial_attitude_sigma_rad);
          init.world_q_body =
              (at.world_q_body * Eigen::Quaterniond(ExpSo3(tilt))).normalized();
          est.estimator->Initialize(sample.t_s, init);
          est.ready = true;
        } else {
          est.estimator->Propagate(sample, est.time_s);
        }
        est.time_s = sample.t_s;
      }
      // Measurements in order of arrival, each to the estimators fusing it.
      while (true) {
        std::size_t best = pending.size();
        for (std::size_t i = 0; i < pending.size(); ++i) {
          if (pending[i].arrival_s <= t_new + 1e-9 &&
              (best == pending.size() ||
               pending[i].arrival_s < pending[best].arrival_s)) {
            best = i;
          }
        }
        if (best == pending.size()) break;
        const Measurement meas = pending[best];
        pending.erase(pending.begin() + best);
        const SensorConfig& config = scenario.sensors[meas.sensor];
        for (Running& est : estimators) {
          if (!est.fuses[meas.sensor]) continue;
          // Age as the estimator sees it: the nominal latency plus the time
          // since arrival, measured at the estimator's time.
          const double age = meas.assumed_age_s + (est.time_s - meas.arrival_s);
          const double noise_scale =
              1.0 + config.noise_speed_gain *
                        est.estimator->state().velocity_mps.norm();
          MeasurementSigma sigma;
          sigma.position_m = noise_scale * config.position_noise_m;
          sigma.attitude_rad = noise_scale * config.attitude_noise_rad;
          sigma.velocity_mps = noise_scale * config.velocity_noise_mps;
          est.estimator->Fuse(meas, config.kind, sigma, age, est.time_s);
        }
      }
      clock.Charge(&summary.ekf_wall_s);

      // Controller at the IMU rate, on the chosen estimator (or the truth).
      ControlState control_state;
      if (scenario.controller.fly_on_truth) {
        control_state.position_m = new_position;
        control_state.velocity_mps = new_velocity;
        control_state.world_R_body = new_rotation;
        control_state.rate_body_rps = rate_body;
      } else {
        const EkfState& s = pilot.state();
        control_state.position_m = s.position_m;
        control_state.velocity_mps = s.velocity_mps;
        control_state.world_R_body = s.world_q_body.toRotationMatrix();
        control_state.rate_body_rps = pilot.angular_rate_body_rps();
      }
      ReferenceState control_reference = reference;
      control_reference.position_m = reference_position;
      const ControlOutput command = controller.Compute(
          control_reference, control_state, imu.output_dt_s());
      rotor_command = rotors.Mix(command.thrust_n, command.torque_nm);
      clock.Charge(&summary.controller_wall_s);
    }

    // Output samples of each estimator at its own rate, stamped at multiples
    // of its output period; the estimate is extrapolated from its state time
    // with its acceleration.
    const Eigen::Vector3d v_true_body = new_q.conjugate() * new_velocity;
    for (Running& est : estimators) {
      const double output_dt = 1.0 / est.slot->output_rate_hz;
      while (est.ready && t_new + 1e-9 >= est.output_index * output_dt) {
        const double stamp = est.output_index * output_dt;
        ++est.output_index;
        const EkfState& s = est.estimator->state();
        const Eigen::Vector3d v_world =
            s.velocity_mps +
            est.estimator->acceleration_world_mps2() * (stamp - est.time_s);
        const Eigen::Vector3d v_body = s.world_q_body.conjugate() * v_world;
        VelocityStream& out = *est.slot->stream;
        out.t_s.push_back(stamp);
        out.vx_mps.push_back(v_body.x());
        out.vy_mps.push_back(v_body.y());
        out.vz_mps.push_back(v_body.z());
        out.vx_true_mps.push_back(v_true_body.x());
        out.vy_true_mps.push_back(v_true_body.y());
        out.vz_true_mps.push_back(v_true_body.z());
        std::string names;
        for (int f : est.own_faults) {
          if (!faults[f].Active(stamp)) continue;
          if (!names.empty()) names += "+";
          names += faults[f].name;
        }
        out.fault.push_back(names);
        if (est.q_column >= 0) {
          const Eigen::Quaterniond& q_est = s.world_q_body;
          const double q_values[4] = {q_est.w(), q_est.x(), q_est.y(),
                                      q_est.z()};
          for (int k = 0; k < 4; ++k)
            out.extra_columns[est.q_column + k].push_back(q_values[k]);
        }
        if (!est.diagnosed) continue;
        const ErrorStateEkf& ekf = *est.diagnosed;
        const Eigen::Matrix3d cov = ekf.VelocityBodyCovariance();
        out.extra_columns[0].push_back(cov(0, 0));
        out.extra_columns[1].push_back(cov(1, 1));
        out.extra_columns[2].push_back(cov(2, 2));
        out.extra_columns[3].push_back(ekf.last_nis());
        out.extra_columns[4].push_back(ekf.last_dof());
        // NEES against the truth at the filter's time, in flight.
        if (reference.phase >= 1 && reference.phase <= 3) {
          const TruthSample& at = history.At(est.time_s);
          Eigen::Matrix<double, 15, 1> e;
          e.segment<3>(0) = s.position_m - at.position_m;
          e.segment<3>(3) = s.velocity_mps - at.velocity_mps;
          e.segment<3>(6) =
              LogSo3(s.world_q_body.toRotationMatrix().transpose() *
                     at.world_q_body.toRotationMatrix());
          e.segment<3>(9) = imu.accel_bias_mps2() +
                            injector.ImuEffect(est.time_s).accel_offset_mps2 -
                            s.accel_bias_mps2;
          e.segment<3>(12) = imu.gyro_bias_rps() +
                             injector.ImuEffect(est.time_s).gyro_offset_rps -
                             s.gyro_bias_rps;
          // dtheta is the true attitude relative to the estimate, and the
          // others are estimate - truth; NEES is sign-blind per block but not
          // across blocks, so use truth - estimate throughout.
          e.segment<6>(0) = -e.segment<6>(0);
          const ErrorStateEkf::Covariance& p = ekf.covariance();
          const Eigen::Vector3d ev = e.segment<3>(3);
          est.nees_v_sum += ev.dot(p.block<3, 3>(3, 3).ldlt().solve(ev));
          est.nees_x_sum += e.dot(p.ldlt().solve(e));
          for (int b = 0; b < 5; ++b) {
            const Eigen::Vector3d eb = e.segment<3>(3 * b);
            est.nees_block_sum[b] +=
                eb.dot(p.block<3, 3>(3 * b, 3 * b).ldlt().solve(eb));
          }
          ++est.nees_count;
        }
      }
    }
    clock.Charge(&summary.output_wall_s);
  }

  // The IMU columns: the samples the estimators took, as interval means at
  // each stream's stamps. Past the last sample taken the estimators
  // extrapolate with it, so it is held to the last stamp.
  if (options.imu_columns && seen_imu.size() > 0) {
    double last_stamp_s = seen_imu.t_s.back();
    for (const Running& est : estimators) {
      const VelocityStream& out = *est.slot->stream;
      if (out.size() > 0) last_stamp_s = std::max(last_stamp_s, out.t_s.back());
    }
    if (last_stamp_s > seen_imu.t_s.back()) {
      seen_imu.t_s.push_back(
          std::max(last_stamp_s, seen_imu.t_s.back() + imu.output_dt_s()));
      for (auto* column : {&seen_imu.ax_mps2, &seen_imu.ay_mps2,
                           &seen_imu.az_mps2, &seen_imu.wx_rps,
                           &seen_imu.wy_rps, &seen_imu.wz_rps})
        column->push_back(column->back());
    }
  }
  for (Running& est : estimators) {
    if (!options.imu_columns || est.slot->stream->size() < 2) continue;
    est.slot->imu_status =
        ResampleImuToStamps(seen_imu, 2.5, est.slot->stream);
  }

  // Labels, the estimators' measures and the flight's summary.
  for (Running& est : estimators) {
    FlightEstimatorSlot& slot = *est.slot;
    slot.labels = LabelStream(slot.stream);
    slot.velocity_rmse_mps = VelocityRmse(*slot.stream);
    const long n = est.nees_count;
    slot.velocity_nees_mean = n ? est.nees_v_sum / n : 0.0;
    slot.state_nees_mean = n ? est.nees_x_sum / n : 0.0;
    for (int b = 0; b < 5; ++b)
      slot.block_nees_mean[b] = n ? est.nees_block_sum[b] / n : 0.0;
  }
  summary.end_time_s = step * dt;
  summary.physics_steps = step;
  if (options.diagnostics) {
    summary.tracking_rms_m =
        tracking_count ? std::sqrt(tracking_sum / tracking_count) : 0.0;
  }
  for (int w = 0; w < mjNWARNING; ++w)
    summary.mujoco_warnings += d->warning[w].number;
  summary.total_wall_s = std::chrono::duration<double>(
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
