// lostplot_ros2_sink: the floor under lostplot_ros2 for bench/ros2_node_cpu.sh:
// a bare CycloneDDS participant with K readers of nav_msgs/Odometry on
// rt/e0/odom ... rt/e<K-1>/odom (the node's sensor-data QoS: best effort,
// keep last DEPTH, XCDR1) that takes everything waiting every PERIOD_S and
// counts it, nothing else, on the domain of ROS_DOMAIN_ID. Runs until
// SIGTERM or SIGINT, then prints the samples taken per reader.
// Usage: lostplot_ros2_sink K DEPTH PERIOD_S
#include <time.h>

#include <atomic>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "ros2_bench_dds.h"

namespace {

std::atomic<bool> g_stop{false};

void OnSignal(int) { g_stop.store(true); }

}  // namespace

int main(int argc, char** argv) {
  if (argc != 4) {
    std::fprintf(stderr, "usage: lostplot_ros2_sink K DEPTH PERIOD_S\n");
    return 2;
  }
  const int k = std::atoi(argv[1]), depth = std::atoi(argv[2]);
  const double period_s = std::atof(argv[3]);
  if (k < 1 || k > 100 || depth < 1 || !(period_s > 0.0 && period_s < 10.0)) {
    std::fprintf(stderr, "lostplot_ros2_sink: K in [1, 100], DEPTH >= 1, PERIOD_S in (0, 10)\n");
    return 2;
  }
  const dds_entity_t participant = lostplot::bench::Participant();
  if (participant < 0) {
    std::fprintf(stderr, "lostplot_ros2_sink: %s\n", dds_strretcode(participant));
    return 3;
  }
  dds_qos_t* qos = lostplot::bench::SensorQos(depth);
  std::vector<dds_entity_t> readers;
  for (int e = 0; e < k; ++e) {
    readers.push_back(
        dds_create_reader(participant, lostplot::bench::OdometryTopic(participant, e), qos, nullptr));
  }
  dds_delete_qos(qos);
  std::signal(SIGINT, OnSignal);
  std::signal(SIGTERM, OnSignal);
  std::vector<long> taken(readers.size(), 0);
  constexpr int kBatch = 64;
  void* samples[kBatch];
  dds_sample_info_t infos[kBatch];
  const timespec period{static_cast<time_t>(period_s),
                        static_cast<long>((period_s - static_cast<long>(period_s)) * 1e9)};
  while (!g_stop.load()) {
    nanosleep(&period, nullptr);
    for (std::size_t e = 0; e < readers.size(); ++e) {
      int n = kBatch;
      while (n == kBatch) {
        for (void*& s : samples) s = nullptr;
        n = dds_take(readers[e], samples, infos, kBatch, kBatch);
        if (n <= 0) break;
        for (int i = 0; i < n; ++i) taken[e] += infos[i].valid_data ? 1 : 0;
        dds_return_loan(readers[e], samples, n);
      }
    }
  }
  for (std::size_t e = 0; e < taken.size(); ++e) std::printf("e%zu %ld\n", e, taken[e]);
  dds_delete(participant);
  return 0;
}
