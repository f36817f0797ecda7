#include "lostplot/service/imu_sync.h"

#include <algorithm>
#include <cmath>

#include "lostplot/base/number_format.h"
#include "lostplot/detector/detector_config.h"
#include "lostplot/service/service.h"

namespace lostplot::service {

std::string ImuFrameMessage(const std::string& imu_topic, const std::string& imu_frame,
                            const std::string& body_frame) {
  return "IMU " + imu_topic + " is in frame '" + imu_frame +
         "', the odometry's body frame (child_frame_id) is '" + body_frame +
         "': the IMU channel takes the IMU as given in the body frame (no TF is read); "
         "publish it in '" + body_frame +
         "', or a mounting rotation shows as an IMU inconsistency (said once)";
}

std::size_t ImuSync::SampleCapacityFor(double sample_rate_hz, double max_wait_s) {
  double n = std::ceil(2.0 * sample_rate_hz * max_wait_s);
  // Bounded for a nonsense rate; the ring grows past it if ever needed.
  if (!(n >= 0.0)) n = 0.0;
  return static_cast<std::size_t>(std::min(n, 1e7)) + 64;
}

ImuSync::ImuSync(int estimator, const DetectorConfig& config, double max_wait_s,
                 std::size_t max_imu_pending)
    : ImuSync(estimator, config.signal.sample_rate_hz, max_wait_s, max_imu_pending) {}

ImuSync::ImuSync(int estimator, double sample_rate_hz, double max_wait_s,
                 std::size_t max_imu_pending)
    : estimator_(estimator),
      max_wait_s_(max_wait_s),
      max_imu_pending_(max_imu_pending),
      imu_(max_imu_pending + 512),
      held_(SampleCapacityFor(sample_rate_hz, max_wait_s)) {}

std::string ImuSync::GrownMessage() const {
  return "more odometry or IMU samples waited for each other than the IMU order was sized for "
         "(the config's rate, a " + FormatNumber(max_wait_s_) + " s hold, " +
         std::to_string(max_imu_pending_) + " IMU samples): they are all kept, the queues now "
         "hold " + std::to_string(held_.capacity()) + " odometry and " +
         std::to_string(imu_.capacity()) + " IMU samples (the input comes faster than the "
         "config's rate, or in larger bursts)";
}

void ImuSync::AddImu(double t_s, const double f_body_mps2[3], const double w_body_rps[3]) {
  Imu m;
  m.t_s = t_s;
  std::copy(f_body_mps2, f_body_mps2 + 3, m.f);
  std::copy(w_body_rps, w_body_rps + 3, m.w);
  imu_.push_back(m);
}

void ImuSync::AddSample(double t_s, const double v_body_mps[3], const double world_q_body[4],
                        double now_s) {
  Sample s;
  s.t_s = t_s;
  s.arrived_s = now_s;
  std::copy(v_body_mps, v_body_mps + 3, s.v);
  std::copy(world_q_body, world_q_body + 4, s.q);
  held_.push_back(s);
}

int ImuSync::Release(Service* service, double now_s, bool finish) {
  const double latency_s = service->detector_config(estimator_).imu.latency_s;
  auto give_imu = [&] {
    const Imu& m = imu_.front();
    service->PushImu(estimator_, m.t_s, m.f, m.w);
    given_s_ = m.t_s - latency_s;
    imu_.pop_front();
  };
  int rejected = 0;
  while (!held_.empty()) {
    const Sample& s = held_.front();
    // The IMU up to the first sample that covers s's stamp.
    while (given_s_ < s.t_s && !imu_.empty()) give_imu();
    if (given_s_ < s.t_s && !finish && now_s - s.arrived_s < max_wait_s_) break;
    service->PushAttitude(estimator_, s.t_s, s.q);
    if (!service->PushSample(estimator_, s.t_s, s.v, now_s)) ++rejected;
    held_.pop_front();
  }
  while (imu_.size() > max_imu_pending_ || (finish && !imu_.empty())) give_imu();
  return rejected;
}

}  // namespace lostplot::service
