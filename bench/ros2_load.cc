// lostplot_ros2_load: publishes nav_msgs/Odometry for bench/ros2_node_cpu.sh,
// K estimators (topics rt/e0/odom ... rt/e<K-1>/odom) at R Hz for D
// seconds, with sensor-data QoS, on the domain of ROS_DOMAIN_ID. The
// velocity is 1 m/s forward plus white noise of 0.01 m/s. The estimators
// write together (one burst of K samples per period) or, with `staggered`,
// each 1/K of a period after the previous one, as independent estimators
// would (K datagrams that arrive one by one).
// Usage: lostplot_ros2_load K RATE_HZ DURATION_S [together|staggered]
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "ros2_bench_dds.h"

int main(int argc, char** argv) {
  if (argc != 4 && argc != 5) {
    std::fprintf(stderr, "usage: lostplot_ros2_load K RATE_HZ DURATION_S [together|staggered]\n");
    return 2;
  }
  const std::string mode = argc == 5 ? argv[4] : "together";
  if (mode != "together" && mode != "staggered") {
    std::fprintf(stderr, "lostplot_ros2_load: mode '%s' is not together or staggered\n",
                 mode.c_str());
    return 2;
  }
  const bool staggered = mode == "staggered";
  const int k = std::atoi(argv[1]);
  const double rate_hz = std::atof(argv[2]), duration_s = std::atof(argv[3]);
  if (k < 1 || k > 100 || !(rate_hz > 0.0) || !(duration_s > 0.0)) {
    std::fprintf(stderr, "lostplot_ros2_load: K in [1, 100], RATE_HZ and DURATION_S > 0\n");
    return 2;
  }
  const dds_entity_t participant = lostplot::bench::Participant();
  if (participant < 0) {
    std::fprintf(stderr, "lostplot_ros2_load: %s\n", dds_strretcode(participant));
    return 3;
  }
  dds_qos_t* qos = lostplot::bench::SensorQos(5);
  std::vector<dds_entity_t> writers;
  for (int e = 0; e < k; ++e) {
    writers.push_back(
        dds_create_writer(participant, lostplot::bench::OdometryTopic(participant, e), qos, nullptr));
  }
  dds_delete_qos(qos);
  // Wait (at most 10 s) for the node's readers.
  for (int i = 0; i < 1000; ++i) {
    int matched = 0;
    for (const dds_entity_t w : writers) {
      dds_publication_matched_status_t st;
      dds_get_publication_matched_status(w, &st);
      matched += st.current_count > 0;
    }
    if (matched == k) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  std::mt19937 rng(1);
  std::normal_distribution<double> noise(0.0, 0.01);
  char frame[] = "base_link", odom[] = "odom";
  nav_msgs_msg_dds__Odometry_ m;
  std::memset(&m, 0, sizeof(m));
  m.header.frame_id = odom;
  m.child_frame_id = frame;
  m.pose.pose.orientation.w = 1.0;
  const auto start = std::chrono::steady_clock::now();
  const long n = std::lround(duration_s * rate_hz);
  for (long i = 0; i < n; ++i) {
    for (int e = 0; e < k; ++e) {
      const double offset = staggered ? static_cast<double>(e) / k : 0.0;
      std::this_thread::sleep_until(
          start + std::chrono::nanoseconds(std::llround((i + offset) * 1e9 / rate_hz)));
      const double t_s = 1000.0 + (i + offset) / rate_hz;
      const long long ns = std::llround(t_s * 1e9);  // t_s > 0
      m.header.stamp.sec = static_cast<int32_t>(ns / 1000000000);
      m.header.stamp.nanosec = static_cast<uint32_t>(ns % 1000000000);
      m.twist.twist.linear.x = 1.0 + noise(rng);
      m.twist.twist.linear.y = noise(rng);
      m.twist.twist.linear.z = noise(rng);
      dds_write(writers[e], &m);
    }
  }
  std::printf("%ld samples per estimator\n", n);
  dds_delete(participant);
  return 0;
}
