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
// Used by the ROS 1 and the ROS 2 node. Not thread-safe.
//
// Allocation: both queues are rings allocated at creation. The odometry
// ring holds SampleCapacityFor(rate, max_wait_s) = ceil(2 rate max_wait_s)
// + 64 samples: a sample waits at most max_wait_s of wall time, so at the
// config's rate about rate * max_wait_s wait at once; twice that for
// bursts, and 64 more for a batch added between two Release calls (the ROS
// 2 node's odometry history is 50). The IMU ring holds max_imu_pending +
// 512 (Release gives the oldest on beyond max_imu_pending; 512 >= the ROS 2
// node's IMU history of 400 added in one pass). After creation AddImu,
// AddSample and Release allocate nothing. A sample beyond a ring's
// capacity is not lost: the ring doubles (one allocation) and grown()
// counts it, for the node to say (a warning naming the capacities).
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>

#include "lostplot/base/fixed_ring.h"

namespace lostplot {
struct DetectorConfig;
}  // namespace lostplot

namespace lostplot::service {

class Service;

// The warning a ROS node writes, once per estimator, when an IMU message's
// frame_id is not the odometry's child_frame_id (both non-empty): the IMU
// is still used, taken as given in the body frame (no TF is read), so a
// mounting rotation would show as an IMU inconsistency.
std::string ImuFrameMessage(const std::string& imu_topic, const std::string& imu_frame,
                            const std::string& body_frame);

class ImuSync {
 public:
  // Sized for the estimator's `config` (its signal.sample_rate_hz).
  ImuSync(int estimator, const DetectorConfig& config, double max_wait_s = 0.25,
          std::size_t max_imu_pending = 4096);
  // Sized for odometry at 100 Hz.
  explicit ImuSync(int estimator, double max_wait_s = 0.25, std::size_t max_imu_pending = 4096)
      : ImuSync(estimator, 100.0, max_wait_s, max_imu_pending) {}

  // The odometry ring's capacity for a rate (Hz) and a hold (s).
  static std::size_t SampleCapacityFor(double sample_rate_hz, double max_wait_s);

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
  // What the rings hold without growing, and how often one had to grow
  // (0 while the input comes as the rings were sized for).
  std::size_t sample_capacity() const { return held_.capacity(); }
  std::size_t imu_capacity() const { return imu_.capacity(); }
  int grown() const { return held_.grown() + imu_.grown(); }
  // The warning a node writes when grown() has gone up: the capacities now
  // and what they were sized for.
  std::string GrownMessage() const;

 private:
  struct Imu {
    double t_s;
    double f[3], w[3];
  };
  struct Sample {
    double t_s, arrived_s;
    double v[3], q[4];
  };
  ImuSync(int estimator, double sample_rate_hz, double max_wait_s,
          std::size_t max_imu_pending);

  int estimator_;
  double max_wait_s_;
  std::size_t max_imu_pending_;
  FixedRing<Imu> imu_;
  FixedRing<Sample> held_;
  // The newest IMU stamp given to the service, minus the latency.
  double given_s_ = -1e300;
};

}  // namespace lostplot::service
