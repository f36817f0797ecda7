// What the ROS 2 node's bench helpers (lostplot_ros2_load, lostplot_ros2_sink)
// share: their participant, the sensor-data QoS and the odometry topics.
#pragma once

#include <cstdlib>
#include <string>

#include "dds/dds.h"
#include "nav_msgs.h"

namespace lostplot::bench {

// A participant on the domain of ROS_DOMAIN_ID (0 when unset); a negative
// DDS return code when it cannot be created.
inline dds_entity_t Participant() {
  const char* env = std::getenv("ROS_DOMAIN_ID");
  return dds_create_participant(env ? std::atoi(env) : 0, nullptr, nullptr);
}

// The node's sensor-data QoS: best effort, keep last `depth`, volatile,
// XCDR1. Free with dds_delete_qos.
inline dds_qos_t* SensorQos(int depth) {
  dds_qos_t* qos = dds_create_qos();
  dds_qset_reliability(qos, DDS_RELIABILITY_BEST_EFFORT, 0);
  dds_qset_history(qos, DDS_HISTORY_KEEP_LAST, depth);
  dds_qset_durability(qos, DDS_DURABILITY_VOLATILE);
  const dds_data_representation_id_t xcdr1 = DDS_DATA_REPRESENTATION_XCDR1;
  dds_qset_data_representation(qos, 1, &xcdr1);
  return qos;
}

// The nav_msgs/Odometry topic of estimator e<index>, rt/e<index>/odom.
inline dds_entity_t OdometryTopic(dds_entity_t participant, int index) {
  const std::string name = "rt/e" + std::to_string(index) + "/odom";
  return dds_create_topic(participant, &nav_msgs_msg_dds__Odometry__desc, name.c_str(), nullptr,
                          nullptr);
}

}  // namespace lostplot::bench
