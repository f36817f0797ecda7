#include "lostplot/sim/multi_estimator.h"

#include <mujoco/mujoco.h>

#include <array>
#include <chrono>
#include <cmath>
#include <memory>
#include <mutex>

#include "lostplot/detector/number_format.h"
#include "lostplot/sim/controller.h"
#include "lostplot/sim/dynamics.h"
#include "lostplot/sim/ekf.h"
#include "lostplot/sim/faults.h"
#include "lostplot/sim/labels.h"
#include "lostplot/sim/random.h"
#include "lostplot/sim/sensors.h"
#include "lostplot/sim/trajectory.h"

namespace lostplot::sim {
namespace {

constexpr double kTwoPi = 6.283185307179586476925286766559;

void SilentWarning(const char*) {}

std::mutex& LoadMutex() {
  static std::mutex mutex;
  return mutex;
}

struct ModelDeleter {
  void operator()(mjModel* m) const { mj_deleteModel(m); }
};
struct DataDeleter {
  void operator()(mjData* d) const { mj_deleteData(d); }
};

// One estimator of the flight: its back-end, the sensors it fuses, the
// faults that concern it and its output stream.
struct Estimator {
  EstimatorSpec spec;
  std::vector<bool> fuses;      // by scenario sensor index
  std::vector<int> own_faults;  // indices into the fault list
  std::unique_ptr<ErrorStateEkf> ekf;
  std::unique_ptr<SlidingWindowSmoother> smoother;
  Rng init_rng{1};
  bool ready = false;
  double time_s = 0.0;
  long output_index = 1;
  VelocityStream* stream = nullptr;

  const EkfState& State() const {
    return ekf ? ekf->state() : smoother->state();
  }
  const Eigen::Vector3d& AccelWorld() const {
    return ekf ? ekf->acceleration_world_mps2()
               : smoother->acceleration_world_mps2();
  }
  const Eigen::Vector3d& RateBody() const {
    return ekf ? ekf->angular_rate_body_rps()
               : smoother->angular_rate_body_rps();
  }
  Eigen::Vector3d VelocityBody() const {
    return ekf ? ekf->VelocityBody() : smoother->VelocityBody();
  }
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
  status = CheckFaultsFit(scenario, faults);
  if (!status.ok()) return status;
  const auto wall_start = std::chrono::steady_clock::now();

  // The airframe, as in RunSimulation.
  static std::once_flag handlers_once;
  std::call_once(handlers_once, [] { mju_user_warning = SilentWarning; });
  std::unique_ptr<mjModel, ModelDeleter> model;
  {
    std::lock_guard<std::mutex> lock(LoadMutex());
    char error[1024] = "";
    model.reset(mj_loadXML(scenario.airframe_path.c_str(), nullptr, error,
                           sizeof(error)));
    if (!model) {
      return Status::Config(scenario.source + ": airframe '" +
                            scenario.airframe + "': cannot load " +
                            scenario.airframe_path + ": " + error);
    }
  }
  const mjModel* m = model.get();
  const double dt = m->opt.timestep;
  if (std::fabs(dt - 0.001) > 1e-12 || m->nq != 7 || m->nv != 6) {
    return Status::Config(scenario.airframe_path +
                          ": expected timestep 0.001 s and one free body");
  }
  Airframe airframe;
  status = ReadAirframe(m, scenario.airframe_path, &airframe);
  if (!status.ok()) return status;
  std::unique_ptr<mjData, DataDeleter> data(mj_makeData(m));
  mjData* d = data.get();
  const int body = mj_name2id(m, mjOBJ_BODY, "body");
  const double gravity = -m->opt.gravity[2];
  const Eigen::Vector3d gravity_world(0.0, 0.0, -gravity);
  const double hover_speed = airframe.HoverRotorSpeed(gravity);

  // Shared parts: trajectory, rotors, wind, IMU, faults, sensors.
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
  const int imu_delay =
      static_cast<int>(std::lround(scenario.imu.latency_s / imu.output_dt_s()));
  std::vector<ImuSample> imu_queue(imu_delay + 1);
  long imu_count = 0;
  std::array<double, 4> rotor_command{};
  double blade_phase[4] = {0.0, 0.7, 1.9, 2.6};

  // The estimators and their streams.
  result->streams.assign(config.estimators.size(), VelocityStream());
  result->estimators.assign(config.estimators.size(), EstimatorSummary());
  std::vector<Estimator> estimators(config.estimators.size());
  for (std::size_t e = 0; e < estimators.size(); ++e) {
    Estimator& est = estimators[e];
    est.spec = config.estimators[e];
    est.fuses.assign(sensor_count, false);
    for (std::size_t s = 0; s < sensor_count; ++s) {
      for (const std::string& name : est.spec.sensors)
        if (scenario.sensors[s].name == name) est.fuses[s] = true;
    }
    for (std::size_t f = 0; f < faults.size(); ++f) {
      const std::string target = ResolveSensorName(scenario, faults[f].sensor);
      bool own = target == "imu";
      for (const std::string& name : est.spec.sensors) own |= target == name;
      if (own) est.own_faults.push_back(static_cast<int>(f));
    }
    if (est.spec.backend == EstimatorBackend::kEkf) {
      est.ekf =
          std::make_unique<ErrorStateEkf>(scenario.ekf, scenario.imu, gravity);
    } else {
      est.smoother = std::make_unique<SlidingWindowSmoother>(
          est.spec.smoother, scenario.imu, gravity);
    }
    est.init_rng = Rng(DeriveSeed(seed, ("init_" + est.spec.name).c_str()));
    est.stream = &result->streams[e];
    est.stream->source = scenario.name + "/" + est.spec.name;
    const std::size_t expected =
        static_cast<std::size_t>(scenario.duration_s *
                                 est.spec.output_rate_hz) +
        2;
    for (auto* column :
         {&est.stream->t_s, &est.stream->vx_mps, &est.stream->vy_mps,
          &est.stream->vz_mps, &est.stream->vx_true_mps,
          &est.stream->vy_true_mps, &est.stream->vz_true_mps}) {
      column->reserve(expected);
    }
    est.stream->fault.reserve(expected);
  }
  // Which estimator's prediction a degenerate sensor falls back on: the
  // first that fuses it.
  std::vector<int> guess_estimator(sensor_count, -1);
  for (std::size_t s = 0; s < sensor_count; ++s) {
    for (std::size_t e = estimators.size(); e-- > 0;)
      if (estimators[e].fuses[s]) guess_estimator[s] = static_cast<int>(e);
  }
  Estimator& pilot = estimators[config.fly_on];

  RunSummary& summary = result->summary;
  summary = RunSummary();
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

    // End the run on a crash or a flyaway.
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

    // IMU.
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

    // Exteroceptive sensors (as in RunSimulation).
    for (std::size_t s = 0; s < sensor_count; ++s) {
      if (t_new + 1e-9 < next_sample_s[s]) continue;
      const SensorConfig& sensor_config = scenario.sensors[s];
      next_sample_s[s] += 1.0 / sensor_config.rate_hz;
      const int sensor = static_cast<int>(s);
      if (injector.Lost(sensor, t_new)) continue;
      const TruthSample& at =
          history.At(t_new - injector.ContentAge(sensor, t_new));
      const double factor =
          injector.NoiseFactor(sensor, t_new) *
          (1.0 + sensor_config.noise_speed_gain * at.velocity_mps.norm());
      Measurement meas;
      meas.sensor = sensor;
      meas.arrival_s = t_new + sensor_config.latency_s +
                       injector.ExtraLatency(sensor, t_new);
      meas.assumed_age_s = sensor_config.latency_s;
      Eigen::Vector3d true_value;
      if (sensor_config.kind == SensorKind::kBodyVelocity) {
        true_value = at.world_q_body.conjugate() * at.velocity_mps;
        for (int k = 0; k < 3; ++k) {
          meas.value[k] =
              true_value[k] +
              sensor_rng.Normal(factor * sensor_config.velocity_noise_mps);
        }
      } else {
        true_value = at.position_m;
        for (int k = 0; k < 3; ++k) {
          meas.value[k] =
              true_value[k] +
              sensor_rng.Normal(factor * sensor_config.position_noise_m);
        }
        if (sensor_config.kind == SensorKind::kPose) {
          Eigen::Vector3d tilt;
          for (int k = 0; k < 3; ++k)
            tilt[k] =
                sensor_rng.Normal(factor * sensor_config.attitude_noise_rad);
          meas.world_q_body =
              (at.world_q_body * Eigen::Quaterniond(ExpSo3(tilt))).normalized();
        }
      }
      Eigen::Vector3d guess = true_value;
      const int g = guess_estimator[s];
      if (g >= 0 && estimators[g].ready) {
        guess = sensor_config.kind == SensorKind::kBodyVelocity
                    ? estimators[g].VelocityBody()
                    : estimators[g].State().position_m;
      }
      injector.Apply(sensor, t_new, true_value, at.world_q_body, guess,
                     &meas.value, &meas.world_q_body);
      pending.push_back(meas);
    }

    // Estimators: propagate with the (delayed) IMU sample, then each takes
    // the measurements of its own sensors that arrived.
    if (imu_due) {
      imu_queue[imu_count % imu_queue.size()] = imu_sample;
      ++imu_count;
    }
    if (imu_due && imu_count > imu_delay) {
      const ImuSample& sample =
          imu_queue[(imu_count - 1 - imu_delay) % imu_queue.size()];
      for (Estimator& est : estimators) {
        if (!est.ready) {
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
          if (est.ekf) {
            est.ekf->Initialize(init);
          } else {
            est.smoother->Initialize(sample.t_s, init);
          }
          est.ready = true;
        } else if (est.ekf) {
          est.ekf->Propagate(sample.accel_mps2, sample.gyro_rps,
                             sample.t_s - est.time_s);
        } else {
          est.smoother->AddImu(sample.accel_mps2, sample.gyro_rps, sample.t_s);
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
        const SensorConfig& sensor_config = scenario.sensors[meas.sensor];
        for (Estimator& est : estimators) {
          if (!est.fuses[meas.sensor]) continue;
          const double age = meas.assumed_age_s + (est.time_s - meas.arrival_s);
          const double noise_scale = 1.0 + sensor_config.noise_speed_gain *
                                               est.State().velocity_mps.norm();
          const double sigma_p = noise_scale * sensor_config.position_noise_m;
          const double sigma_r = noise_scale * sensor_config.attitude_noise_rad;
          const double sigma_v = noise_scale * sensor_config.velocity_noise_mps;
          if (est.ekf) {
            switch (sensor_config.kind) {
              case SensorKind::kPose:
                est.ekf->UpdatePose(meas.sensor, meas.value, meas.world_q_body,
                                    sigma_p, sigma_r, age, est.time_s);
                break;
              case SensorKind::kPosition:
                est.ekf->UpdatePosition(meas.sensor, meas.value, sigma_p, age,
                                        est.time_s);
                break;
              case SensorKind::kBodyVelocity:
                est.ekf->UpdateBodyVelocity(meas.sensor, meas.value, sigma_v,
                                            age, est.time_s);
                break;
            }
          } else {
            const double stamp = est.time_s - age;
            switch (sensor_config.kind) {
              case SensorKind::kPose:
                est.smoother->AddPose(stamp, meas.value, meas.world_q_body,
                                      sigma_p, sigma_r);
                break;
              case SensorKind::kPosition:
                est.smoother->AddPosition(stamp, meas.value, sigma_p);
                break;
              case SensorKind::kBodyVelocity:
                est.smoother->AddBodyVelocity(stamp, meas.value, sigma_v);
                break;
            }
          }
        }
      }

      // Controller at the IMU rate, on the chosen estimator (or the truth).
      ControlState control_state;
      if (scenario.controller.fly_on_truth) {
        control_state.position_m = new_position;
        control_state.velocity_mps = new_velocity;
        control_state.world_R_body = new_rotation;
        control_state.rate_body_rps = rate_body;
      } else {
        const EkfState& s = pilot.State();
        control_state.position_m = s.position_m;
        control_state.velocity_mps = s.velocity_mps;
        control_state.world_R_body = s.world_q_body.toRotationMatrix();
        control_state.rate_body_rps = pilot.RateBody();
      }
      ReferenceState control_reference = reference;
      control_reference.position_m = reference_position;
      const ControlOutput command = controller.Compute(
          control_reference, control_state, imu.output_dt_s());
      rotor_command = rotors.Mix(command.thrust_n, command.torque_nm);
    }

    // Output samples of each estimator at its own rate, extrapolated from
    // its state time with its acceleration.
    const Eigen::Vector3d v_true_body = new_q.conjugate() * new_velocity;
    for (Estimator& est : estimators) {
      const double output_dt = 1.0 / est.spec.output_rate_hz;
      while (est.ready && t_new + 1e-9 >= est.output_index * output_dt) {
        const double stamp = est.output_index * output_dt;
        ++est.output_index;
        const EkfState& s = est.State();
        const Eigen::Vector3d v_world =
            s.velocity_mps + est.AccelWorld() * (stamp - est.time_s);
        const Eigen::Vector3d v_body = s.world_q_body.conjugate() * v_world;
        VelocityStream& out = *est.stream;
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
      }
    }
  }

  // Labels and summaries.
  summary.end_time_s = step * dt;
  summary.physics_steps = step;
  for (int w = 0; w < mjNWARNING; ++w)
    summary.mujoco_warnings += d->warning[w].number;
  std::string fault_list;
  for (const FaultSpec& f : faults) {
    if (!fault_list.empty()) fault_list += ", ";
    fault_list += f.name + " (" + FaultTypeName(f.type) + " on " + f.sensor +
                  ", " + FormatNumber(f.start_s) + " s for " +
                  FormatNumber(f.duration_s) + " s)";
  }
  for (std::size_t e = 0; e < estimators.size(); ++e) {
    Estimator& est = estimators[e];
    VelocityStream& out = *est.stream;
    const LabelCounts counts = LabelStream(&out);
    EstimatorSummary& es = result->estimators[e];
    es.name = est.spec.name;
    es.samples = out.size();
    es.velocity_rmse_mps = VelocityRmse(out);
    es.label_windows = counts.windows;
    es.faulty_windows = counts.faulty;
    if (est.smoother) es.smoother = est.smoother->stats();
    std::string sensors;
    for (const std::string& s : est.spec.sensors)
      sensors += (sensors.empty() ? "" : "+") + s;
    out.comments = {
        "lostplot replicate: scenario " + scenario.name + ", estimator " +
            est.spec.name + " (" +
            (est.ekf ? std::string("ekf") : std::string("smoother")) + " on " +
            sensors + ")" +
            (static_cast<int>(e) == config.fly_on ? ", flown on" : "") +
            ", seed " + std::to_string(seed),
        "duration_s " + FormatNumber(scenario.duration_s) +
            ", output_rate_hz " + FormatNumber(est.spec.output_rate_hz) +
            ", physics 1000 Hz",
        "faults: " + (fault_list.empty() ? std::string("none") : fault_list),
        std::string("outcome: ") + RunOutcomeName(summary.outcome) +
            (summary.detail.empty() ? "" : " (" + summary.detail + ")"),
        "columns: t s; vx,vy,vz estimated body-frame velocity m/s; *_true true "
        "body-frame velocity m/s; label 0/1 per 0.1 s window (mean |error| > "
        "0.2 m/s); fault active faults on this estimator's sensors or the IMU"};
  }
  summary.samples = estimators.empty() ? 0 : result->estimators[0].samples;
  summary.total_wall_s = std::chrono::duration<double>(
                             std::chrono::steady_clock::now() - wall_start)
                             .count();
  return Status::Ok();
}

}  // namespace lostplot::sim
