#include "lostplot/service/imu_sync.h"

#include <algorithm>

#include "lostplot/service/service.h"

namespace lostplot::service {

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
