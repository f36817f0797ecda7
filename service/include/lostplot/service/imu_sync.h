// The order in which a ROS node gives one estimator's IMU and odometry to
// the Service (service.h), so that its IMU channel sees what `serve` sees
// with the lines in time order: each odometry sample waits until the first
// IMU sample stamped at or after it (minus the config's imu.latency_s) has
// arrived, then goes to the service after the IMU up to that one and after
// its own orientation as the attitude. IMU and odometry come on topics of
// their own, so a node may get an odometry sample before the IMU of the
// same instant; a sample still uncovered after max_wait_s of wall time goes
// on without (the service then holds the last IMU, or restarts the channel
// and says why). IMU samples wait for the odometry that needs them (the
// service keeps only its last 256); more than max_imu_pending go on.
//
// Used by the ROS 1 and the ROS 2 node. Not thread-safe; allocates as
// samples wait (std::deque).
#pragma once

#include <cstddef>
#include <cstdint>
#include <deque>

namespace lostplot::service {

class Service;

class ImuSync {
 public:
  ImuSync(int estimator, double max_wait_s = 0.25, std::size_t max_imu_pending = 4096)
      : estimator_(estimator), max_wait_s_(max_wait_s), max_imu_pending_(max_imu_pending) {}

  // One IMU sample: stamp (s, the estimator's clock), specific force
  // (m/s^2) and angular rate (rad/s), body frame.
  void AddImu(double t_s, const double f_body_mps2[3], const double w_body_rps[3]);
  // One odometry sample: stamp, body-frame velocity (m/s), attitude world
  // from body (w, x, y, z), and the wall time it arrived (s, monotonic).
  void AddSample(double t_s, const double v_body_mps[3], const double world_q_body[4],
                 double now_s);
  // Gives `service` the samples that are ready (with `finish`, every one).
  // Returns how many odometry samples the service rejected.
  int Release(Service* service, double now_s, bool finish);
  // Samples waiting.
  std::size_t waiting_samples() const { return held_.size(); }
  std::size_t waiting_imu() const { return imu_.size(); }

 private:
  struct Imu {
    double t_s;
    double f[3], w[3];
  };
  struct Sample {
    double t_s, arrived_s;
    double v[3], q[4];
  };
  int estimator_;
  double max_wait_s_;
  std::size_t max_imu_pending_;
  std::deque<Imu> imu_;
  std::deque<Sample> held_;
  // The newest IMU stamp given to the service, minus the latency.
  double given_s_ = -1e300;
};

}  // namespace lostplot::service
