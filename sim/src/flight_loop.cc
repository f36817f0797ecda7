#include "flight_loop.h"

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <string>

#include "lostplot/base/number_format.h"
#include "lostplot/sim/labels.h"

namespace lostplot::sim::internal {
namespace {

constexpr double kTwoPi = 6.283185307179586476925286766559;

}  // namespace

FlightLoop::FlightLoop(const ScenarioConfig& scenario,
                       const std::vector<FaultSpec>& faults,
                       const Airframe& airframe, const mjModel* model,
                       double gravity_mps2, const FlightOptions& options,
                       std::vector<FlightEstimatorSlot>* slots,
                       RunSummary* summary)
    : scenario_(scenario),
      faults_(faults),
      airframe_(airframe),
      model_(model),
      options_(options),
      dt_s_(model->opt.timestep),
      gravity_mps2_(gravity_mps2),
      gravity_world_mps2_(0.0, 0.0, -gravity_mps2),
      hover_speed_rps_(airframe.HoverRotorSpeed(gravity_mps2)),
      data_(mj_makeData(model)),
      body_(mj_name2id(model, mjOBJ_BODY, "body")),
      trajectory_(scenario.trajectory, scenario.duration_s,
                  Eigen::Vector2d(data_->qpos[0], data_->qpos[1]),
                  options.seed),
      rotors_(airframe),
      wind_(scenario.wind, DeriveSeed(options.seed, "wind")),
      imu_(scenario.imu, dt_s_, DeriveSeed(options.seed, "imu")),
      controller_(scenario.controller, airframe, gravity_mps2),
      injector_(faults, scenario, DeriveSeed(options.seed, "faults")),
      sensor_rng_(DeriveSeed(options.seed, "sensors")),
      history_(4096, dt_s_),
      next_sample_s_(scenario.sensors.size()),
      imu_delay_(static_cast<int>(
          std::lround(scenario.imu.latency_s / imu_.output_dt_s()))),
      imu_queue_(imu_delay_ + 1),
      summary_(*summary) {
  for (std::size_t s = 0; s < scenario.sensors.size(); ++s) {
    next_sample_s_[s] = 1.0 / scenario.sensors[s].rate_hz;
  }
  pending_.reserve(4096);
  seen_imu_.source = scenario.name + " IMU";
  SetUpEstimators(slots);
}

FlightLoop::~FlightLoop() = default;

void FlightLoop::SetUpEstimators(std::vector<FlightEstimatorSlot>* slots) {
  const std::size_t sensor_count = scenario_.sensors.size();
  estimators_.resize(slots->size());
  for (std::size_t e = 0; e < estimators_.size(); ++e) {
    RunningEstimator& est = estimators_[e];
    est.slot = &(*slots)[e];
    est.estimator = est.slot->estimator;
    if (options_.diagnostics) est.diagnosed = est.estimator->ekf();
    // The sensors it fuses, and the faults its fault column names.
    est.fuses.assign(sensor_count, false);
    for (std::size_t s = 0; s < sensor_count; ++s) {
      for (const std::string& name : est.slot->sensors)
        if (scenario_.sensors[s].name == name) est.fuses[s] = true;
    }
    for (std::size_t f = 0; f < faults_.size(); ++f) {
      const std::string target =
          ResolveSensorName(scenario_, faults_[f].sensor);
      bool own = target == "imu";
      for (const std::string& name : est.slot->sensors) own |= target == name;
      if (own) est.own_faults.push_back(static_cast<int>(f));
    }
    est.init_rng = Rng(DeriveSeed(options_.seed, est.slot->init_stream));
    // The stream's extra columns, and room for the whole flight.
    VelocityStream& stream = *est.slot->stream;
    if (est.diagnosed) {
      stream.extra_names = {kVarVxColumn, kVarVyColumn, kVarVzColumn,
                            kNisColumn, kNisDofColumn};
      stream.extra_columns.assign(5, {});
    }
    if (options_.imu_columns) {
      est.q_column = static_cast<int>(stream.extra_names.size());
      for (const char* name : kAttitudeColumns) {
        stream.extra_names.push_back(name);
        stream.extra_columns.emplace_back();
      }
    }
    const std::size_t expected =
        static_cast<std::size_t>(scenario_.duration_s *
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
  guess_estimator_.assign(sensor_count, -1);
  for (std::size_t s = 0; s < sensor_count; ++s) {
    for (std::size_t e = estimators_.size(); e-- > 0;)
      if (estimators_[e].fuses[s]) guess_estimator_[s] = static_cast<int>(e);
  }
  pilot_ = estimators_[options_.fly_on].estimator;
}

void FlightLoop::Run() {
  summary_ = RunSummary();
  clock_ = StageClock(options_.profile);
  const long steps = std::lround(scenario_.duration_s / dt_s_);
  long step_index = 0;
  StepState step;
  for (; step_index < steps; ++step_index) {
    StepPhysics(step_index, &step);
    clock_.Charge(&summary_.physics_wall_s);
    if (CheckFlight(&step)) {
      ++step_index;
      break;
    }
    SenseImu(&step);
    SenseExternal(step);
    clock_.Charge(&summary_.sensors_wall_s);
    if (Estimate(step)) {
      clock_.Charge(&summary_.ekf_wall_s);
      Control(step);
      clock_.Charge(&summary_.controller_wall_s);
    }
    Record(step);
    clock_.Charge(&summary_.output_wall_s);
  }
  FinishImuColumns();
  FinishSlots();
  FinishSummary(step_index);
}

void FlightLoop::StepPhysics(long step_index, StepState* step) {
  mjData* d = data_.get();
  // Truth before the step.
  const Eigen::Quaterniond q(d->qpos[3], d->qpos[4], d->qpos[5], d->qpos[6]);
  const Eigen::Matrix3d rotation = q.toRotationMatrix();
  const Eigen::Vector3d velocity(d->qvel[0], d->qvel[1], d->qvel[2]);

  // Motors, wind and forces -> MuJoCo step.
  rotors_.Step(rotor_command_, dt_s_);
  const Eigen::Vector3d wind_world =
      wind_.Step(dt_s_, (velocity - scenario_.wind.mean_mps).norm());
  const Eigen::Vector3d air_body =
      rotation.transpose() * (velocity - wind_world);
  Eigen::Vector3d force_body, torque_body;
  rotors_.ForceTorque(air_body, &force_body, &torque_body);
  const Eigen::Vector3d force_world = rotation * force_body;
  const Eigen::Vector3d torque_world = rotation * torque_body;
  for (int k = 0; k < 3; ++k) {
    d->xfrc_applied[6 * body_ + k] = force_world[k];
    d->xfrc_applied[6 * body_ + 3 + k] = torque_world[k];
  }
  mj_step(model_, d);

  // Truth after the step, into the history.
  step->t_s = (step_index + 1) * dt_s_;
  step->velocity_before_mps = velocity;
  step->position_m = Eigen::Vector3d(d->qpos[0], d->qpos[1], d->qpos[2]);
  step->world_q_body =
      Eigen::Quaterniond(d->qpos[3], d->qpos[4], d->qpos[5], d->qpos[6])
          .normalized();
  step->velocity_mps = Eigen::Vector3d(d->qvel[0], d->qvel[1], d->qvel[2]);
  step->rate_body_rps = Eigen::Vector3d(d->qvel[3], d->qvel[4], d->qvel[5]);
  TruthSample truth;
  truth.t_s = step->t_s;
  truth.position_m = step->position_m;
  truth.velocity_mps = step->velocity_mps;
  truth.world_q_body = step->world_q_body;
  history_.Push(truth);
}

bool FlightLoop::CheckFlight(StepState* step) {
  const mjData* d = data_.get();
  const double t_new = step->t_s;
  const Eigen::Vector3d& new_position = step->position_m;
  step->reference = trajectory_.At(t_new);
  const ReferenceState& reference = step->reference;
  step->reference_position_m = reference.position_m;
  step->reference_position_m.z() += airframe_.standing_height_m;
  const Eigen::Vector3d& reference_position = step->reference_position_m;
  step->world_R_body = step->world_q_body.toRotationMatrix();

  // End the run cleanly on a crash or a flyaway.
  bool finite = true;
  for (int k = 0; k < 7; ++k) finite = finite && std::isfinite(d->qpos[k]);
  if (!finite) {
    summary_.outcome = RunOutcome::kCrashed;
    summary_.detail = "non-finite state";
  } else if (step->world_R_body(2, 2) < 0.0) {
    summary_.outcome = RunOutcome::kCrashed;
    summary_.detail = "flipped over";
  } else if (reference.phase == 2 &&
             t_new > trajectory_.pattern_start_s() + 0.5 &&
             new_position.z() < 0.5 * airframe_.standing_height_m) {
    summary_.outcome = RunOutcome::kCrashed;
    summary_.detail = "hit the ground in flight";
  } else if ((new_position - reference_position).norm() >
             scenario_.flyaway_distance_m) {
    summary_.outcome = RunOutcome::kFlyaway;
    summary_.detail = "more than " +
                      FormatNumber(scenario_.flyaway_distance_m) +
                      " m from the reference";
  }
  if (summary_.outcome != RunOutcome::kCompleted) {
    summary_.detail +=
        " at t = " + FormatNumber(std::round(t_new * 1000.0) / 1000.0) + " s";
    return true;
  }

  // The horizontal tracking error in the pattern.
  if (reference.phase == 2) {
    tracking_sum_m2_ +=
        (new_position - reference_position).head<2>().squaredNorm();
    ++tracking_count_;
  }
  return false;
}

void FlightLoop::SenseImu(StepState* step) {
  // The specific force over the step (Euler: exact), body frame.
  const Eigen::Vector3d accel_world =
      (step->velocity_mps - step->velocity_before_mps) / dt_s_;
  const Eigen::Vector3d specific_force =
      step->world_R_body.transpose() * (accel_world - gravity_world_mps2_);
  // The blade-pass phases and the rotor speeds drive the vibration.
  for (int k = 0; k < 4; ++k) {
    blade_phase_[k] = std::fmod(
        blade_phase_[k] +
            airframe_.blades_per_rotor * rotors_.speeds_rps()[k] * dt_s_,
        kTwoPi);
  }
  double speed_ratio[4];
  for (int k = 0; k < 4; ++k)
    speed_ratio[k] = rotors_.speeds_rps()[k] / hover_speed_rps_;
  step->imu_sample = ImuSample();
  step->imu_due = imu_.Step(step->t_s, specific_force, step->rate_body_rps,
                            blade_phase_, speed_ratio,
                            injector_.ImuEffect(step->t_s), &step->imu_sample);
}

void FlightLoop::SenseExternal(const StepState& step) {
  const double t_new = step.t_s;
  for (std::size_t s = 0; s < scenario_.sensors.size(); ++s) {
    // Due, and not lost to a fault.
    if (t_new + 1e-9 < next_sample_s_[s]) continue;
    const SensorConfig& config = scenario_.sensors[s];
    next_sample_s_[s] += 1.0 / config.rate_hz;
    const int sensor = static_cast<int>(s);
    if (injector_.Lost(sensor, t_new)) continue;
    // The truth as old as the content, with the sensor's noise.
    const TruthSample& at =
        history_.At(t_new - injector_.ContentAge(sensor, t_new));
    const double factor =
        injector_.NoiseFactor(sensor, t_new) *
        (1.0 + config.noise_speed_gain * at.velocity_mps.norm());
    Measurement meas;
    meas.sensor = sensor;
    meas.arrival_s =
        t_new + config.latency_s + injector_.ExtraLatency(sensor, t_new);
    meas.assumed_age_s = config.latency_s;
    Eigen::Vector3d true_value;
    if (config.kind == SensorKind::kBodyVelocity) {
      true_value = at.world_q_body.conjugate() * at.velocity_mps;
      for (int k = 0; k < 3; ++k) {
        meas.value[k] = true_value[k] +
                        sensor_rng_.Normal(factor * config.velocity_noise_mps);
      }
    } else {
      true_value = at.position_m;
      for (int k = 0; k < 3; ++k) {
        meas.value[k] = true_value[k] +
                        sensor_rng_.Normal(factor * config.position_noise_m);
      }
      if (config.kind == SensorKind::kPose) {
        Eigen::Vector3d tilt;
        for (int k = 0; k < 3; ++k)
          tilt[k] = sensor_rng_.Normal(factor * config.attitude_noise_rad);
        meas.world_q_body =
            (at.world_q_body * Eigen::Quaterniond(ExpSo3(tilt))).normalized();
      }
    }
    // The prediction of the first estimator fusing it, for faults that
    // fall back on it.
    Eigen::Vector3d guess = true_value;
    const int g = guess_estimator_[s];
    if (g >= 0 && estimators_[g].ready) {
      const FlightEstimator& guesser = *estimators_[g].estimator;
      guess = config.kind == SensorKind::kBodyVelocity
                  ? guesser.VelocityBody()
                  : guesser.state().position_m;
    }
    injector_.Apply(sensor, t_new, true_value, at.world_q_body, guess,
                    &meas.value, &meas.world_q_body);
    pending_.push_back(meas);
  }
}

bool FlightLoop::Estimate(const StepState& step) {
  const ImuSample* sample = DelayImu(step);
  if (sample == nullptr) return false;
  Propagate(*sample);
  FuseArrived(step.t_s);
  return true;
}

const ImuSample* FlightLoop::DelayImu(const StepState& step) {
  // The IMU sample into the latency ring; the one that comes out is the
  // sample the estimators take now.
  if (!step.imu_due) return nullptr;
  imu_queue_[imu_count_ % imu_queue_.size()] = step.imu_sample;
  ++imu_count_;
  if (imu_count_ <= imu_delay_) return nullptr;
  const ImuSample& sample =
      imu_queue_[(imu_count_ - 1 - imu_delay_) % imu_queue_.size()];
  if (options_.imu_columns) {
    seen_imu_.t_s.push_back(sample.t_s);
    seen_imu_.ax_mps2.push_back(sample.accel_mps2.x());
    seen_imu_.ay_mps2.push_back(sample.accel_mps2.y());
    seen_imu_.az_mps2.push_back(sample.accel_mps2.z());
    seen_imu_.wx_rps.push_back(sample.gyro_rps.x());
    seen_imu_.wy_rps.push_back(sample.gyro_rps.y());
    seen_imu_.wz_rps.push_back(sample.gyro_rps.z());
  }
  return &sample;
}

void FlightLoop::Propagate(const ImuSample& sample) {
  for (RunningEstimator& est : estimators_) {
    if (!est.ready) {
      // Start from the truth with errors drawn from the initial covariance.
      const TruthSample& at = history_.At(sample.t_s);
      EkfState init;
      const EkfConfig& e = scenario_.ekf;
      for (int k = 0; k < 3; ++k) {
        init.position_m[k] = at.position_m[k] +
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
}

void FlightLoop::FuseArrived(double t_s) {
  // Measurements in order of arrival, each to the estimators fusing it.
  while (true) {
    std::size_t best = pending_.size();
    for (std::size_t i = 0; i < pending_.size(); ++i) {
      if (pending_[i].arrival_s <= t_s + 1e-9 &&
          (best == pending_.size() ||
           pending_[i].arrival_s < pending_[best].arrival_s)) {
        best = i;
      }
    }
    if (best == pending_.size()) break;
    const Measurement meas = pending_[best];
    pending_.erase(pending_.begin() + best);
    const SensorConfig& config = scenario_.sensors[meas.sensor];
    for (RunningEstimator& est : estimators_) {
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
}

void FlightLoop::Control(const StepState& step) {
  // The controller at the IMU rate, on the chosen estimator (or the truth).
  ControlState control_state;
  if (scenario_.controller.fly_on_truth) {
    control_state.position_m = step.position_m;
    control_state.velocity_mps = step.velocity_mps;
    control_state.world_R_body = step.world_R_body;
    control_state.rate_body_rps = step.rate_body_rps;
  } else {
    const EkfState& s = pilot_->state();
    control_state.position_m = s.position_m;
    control_state.velocity_mps = s.velocity_mps;
    control_state.world_R_body = s.world_q_body.toRotationMatrix();
    control_state.rate_body_rps = pilot_->angular_rate_body_rps();
  }
  ReferenceState control_reference = step.reference;
  control_reference.position_m = step.reference_position_m;
  const ControlOutput command = controller_.Compute(
      control_reference, control_state, imu_.output_dt_s());
  rotor_command_ = rotors_.Mix(command.thrust_n, command.torque_nm);
}

void FlightLoop::Record(const StepState& step) {
  // Output samples of each estimator at its own rate, stamped at multiples
  // of its output period; the estimate is extrapolated from its state time
  // with its acceleration.
  const double t_new = step.t_s;
  const Eigen::Vector3d v_true_body =
      step.world_q_body.conjugate() * step.velocity_mps;
  for (RunningEstimator& est : estimators_) {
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
      // The active faults on its sensors or the IMU.
      std::string names;
      for (int f : est.own_faults) {
        if (!faults_[f].Active(stamp)) continue;
        if (!names.empty()) names += "+";
        names += faults_[f].name;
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
      // The diagnostics: velocity variance, NIS, and NEES in flight.
      const ErrorStateEkf& ekf = *est.diagnosed;
      const Eigen::Matrix3d cov = ekf.VelocityBodyCovariance();
      out.extra_columns[0].push_back(cov(0, 0));
      out.extra_columns[1].push_back(cov(1, 1));
      out.extra_columns[2].push_back(cov(2, 2));
      out.extra_columns[3].push_back(ekf.last_nis());
      out.extra_columns[4].push_back(ekf.last_dof());
      if (step.reference.phase >= 1 && step.reference.phase <= 3) {
        AccumulateNees(ekf, &est);
      }
    }
  }
}

void FlightLoop::AccumulateNees(const ErrorStateEkf& ekf,
                                RunningEstimator* est) {
  // The error against the truth at the filter's time.
  const EkfState& s = est->estimator->state();
  const TruthSample& at = history_.At(est->time_s);
  Eigen::Matrix<double, 15, 1> e;
  e.segment<3>(0) = s.position_m - at.position_m;
  e.segment<3>(3) = s.velocity_mps - at.velocity_mps;
  e.segment<3>(6) = LogSo3(s.world_q_body.toRotationMatrix().transpose() *
                           at.world_q_body.toRotationMatrix());
  e.segment<3>(9) = imu_.accel_bias_mps2() +
                    injector_.ImuEffect(est->time_s).accel_offset_mps2 -
                    s.accel_bias_mps2;
  e.segment<3>(12) = imu_.gyro_bias_rps() +
                     injector_.ImuEffect(est->time_s).gyro_offset_rps -
                     s.gyro_bias_rps;
  // dtheta is the true attitude relative to the estimate, and the others
  // are estimate - truth; NEES is sign-blind per block but not across
  // blocks, so use truth - estimate throughout.
  e.segment<6>(0) = -e.segment<6>(0);
  const ErrorStateEkf::Covariance& p = ekf.covariance();
  const Eigen::Vector3d ev = e.segment<3>(3);
  est->nees_v_sum += ev.dot(p.block<3, 3>(3, 3).ldlt().solve(ev));
  est->nees_x_sum += e.dot(p.ldlt().solve(e));
  for (int b = 0; b < 5; ++b) {
    const Eigen::Vector3d eb = e.segment<3>(3 * b);
    est->nees_block_sum[b] +=
        eb.dot(p.block<3, 3>(3 * b, 3 * b).ldlt().solve(eb));
  }
  ++est->nees_count;
}

void FlightLoop::FinishImuColumns() {
  if (!options_.imu_columns) return;
  // The samples the estimators took, as interval means at each stream's
  // stamps. Past the last sample taken the estimators extrapolate with it,
  // so it is held to the last stamp.
  if (seen_imu_.size() > 0) {
    double last_stamp_s = seen_imu_.t_s.back();
    for (const RunningEstimator& est : estimators_) {
      const VelocityStream& out = *est.slot->stream;
      if (out.size() > 0) last_stamp_s = std::max(last_stamp_s, out.t_s.back());
    }
    if (last_stamp_s > seen_imu_.t_s.back()) {
      seen_imu_.t_s.push_back(
          std::max(last_stamp_s, seen_imu_.t_s.back() + imu_.output_dt_s()));
      for (auto* column : {&seen_imu_.ax_mps2, &seen_imu_.ay_mps2,
                           &seen_imu_.az_mps2, &seen_imu_.wx_rps,
                           &seen_imu_.wy_rps, &seen_imu_.wz_rps})
        column->push_back(column->back());
    }
  }
  for (RunningEstimator& est : estimators_) {
    if (est.slot->stream->size() < 2) continue;
    est.slot->imu_status =
        ResampleImuToStamps(seen_imu_, 2.5, est.slot->stream);
  }
}

void FlightLoop::FinishSlots() {
  // Labels, the estimators' measures.
  for (RunningEstimator& est : estimators_) {
    FlightEstimatorSlot& slot = *est.slot;
    slot.labels = LabelStream(slot.stream);
    slot.velocity_rmse_mps = VelocityRmse(*slot.stream);
    const long n = est.nees_count;
    slot.velocity_nees_mean = n ? est.nees_v_sum / n : 0.0;
    slot.state_nees_mean = n ? est.nees_x_sum / n : 0.0;
    for (int b = 0; b < 5; ++b)
      slot.block_nees_mean[b] = n ? est.nees_block_sum[b] / n : 0.0;
  }
}

void FlightLoop::FinishSummary(long steps) {
  summary_.end_time_s = steps * dt_s_;
  summary_.physics_steps = steps;
  if (options_.diagnostics) {
    summary_.tracking_rms_m =
        tracking_count_ ? std::sqrt(tracking_sum_m2_ / tracking_count_) : 0.0;
  }
  for (int w = 0; w < mjNWARNING; ++w)
    summary_.mujoco_warnings += data_->warning[w].number;
}

}  // namespace lostplot::sim::internal
