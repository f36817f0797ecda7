// lostplot_ros2: the service (lostplot::service) as a ROS 2 node, spoken
// through CycloneDDS alone with the names and types rmw_cyclonedds_cpp uses,
// so that `ros2 topic echo /diagnostics` and `ros2 service call` on a robot
// see it without any ROS 2 package being built.
//
// For each estimator of the service config the node subscribes to one
// topic (nav_msgs/msg/Odometry, twist in child_frame_id as REP 105 says, or
// geometry_msgs/msg/TwistStamped) with sensor-data QoS (best effort, keep
// last `odometry_depth`, volatile) and publishes, reliably, a
// diagnostic_msgs/msg/DiagnosticArray on /diagnostics that holds one
// DiagnosticStatus per estimator (OK healthy, WARN a flagged window while
// still healthy, ERROR degraded, STALE silent; hysteresis and staleness are
// the service's, as in `lostplot serve`). It publishes at every decision and
// health change (decisions that come together in one message), when a
// sample was dropped, and at least once a second.
// Services (std_srvs, reliable): ~/learn_healthy (SetBool, every
// estimator) and ~/<estimator>/learn_healthy, ~/commit and
// ~/<estimator>/commit (Trigger: write the learned config and switch to
// it), ~/reload and ~/<estimator>/reload (Trigger: read the estimator's
// config file again).
//
// ROS 2 naming as rmw_cyclonedds_cpp does it: topic /x is the DDS topic
// rt/x, service /s the request topic rq/sRequest and the reply topic
// rr/sReply; type pkg/msg/T is the DDS type pkg::msg::dds_::T_, serialised
// as XCDR1 (plain CDR). Names are resolved as rclcpp does: an absolute name
// as given, ~/x as <namespace>/<node>/x, any other x as <namespace>/x; a
// remap rule FROM:=TO replaces a name whose resolution equals FROM's.
//
// A sample that is not finite or not after the previous one of its
// estimator (the service's checks), or whose frame is not the expected one,
// is dropped and counted; the counts are key-values of the estimator's
// DiagnosticStatus.
//
// With an IMU topic (Ros2NodeOptions::imu_inputs) each odometry sample
// waits for the first IMU sample stamped at or after it (minus the
// config's imu.latency_s), up to 0.25 s of wall time (service::ImuSync),
// so that the service has the IMU over the sample's whole interval, as
// `serve` has with its lines in time order; when more wait than its queues
// were sized for, they grow (all kept) and the node says so once per
// growth. The DiagnosticStatus says imu_channel on or off and counts
// imu_samples. Not thread-safe: Run() drives everything on the calling
// thread.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "lostplot/base/status.h"
#include "lostplot/service/service.h"
#include "lostplot/service/service_config.h"

namespace lostplot::ros2 {

// The message type an estimator's topic carries.
enum class InputType : uint8_t {
  kOdometry,      // nav_msgs/msg/Odometry: twist.twist.linear, child frame.
  kTwistStamped,  // geometry_msgs/msg/TwistStamped: twist.linear.
};

// One estimator's input topic.
struct InputTopic {
  std::string estimator;  // A name of the service config.
  std::string topic;      // ROS 2 topic name (absolute, relative or ~/).
  InputType type = InputType::kOdometry;
  // The frame the velocity must be in (Odometry: child_frame_id,
  // TwistStamped: header.frame_id); "" accepts any frame.
  std::string frame;
};

// Parses "NAME:TOPIC[:odometry|twist_stamped[:FRAME]]".
Status ParseInputTopic(const std::string& text, InputTopic* input);

// One estimator's IMU topic (sensor_msgs/msg/Imu: angular_velocity rad/s,
// linear_acceleration m/s^2, taken in the odometry's child frame; no TF is
// read), for the IMU channel (detector/IMU_CONSISTENCY.md). An Imu whose
// header.frame_id is not the odometry's child_frame_id (both non-empty) is
// still used, and the node warns once per estimator, naming both frames,
// as the ROS 1 node does. The attitude is
// the odometry's pose orientation (world from child frame), as the log
// readers take it from a bag.
struct ImuTopic {
  std::string estimator;  // A name of the service config.
  std::string topic;      // ROS 2 topic name (absolute, relative or ~/).
};

// Parses "NAME:TOPIC".
Status ParseImuTopic(const std::string& text, ImuTopic* imu);

// Resolves a ROS 2 name (see the file comment) for node `node` in
// namespace `ns` ("" or "/a/b"). Returns "" when the name is not valid
// (empty, or with characters other than [A-Za-z0-9_/~]).
std::string ResolveName(const std::string& ns, const std::string& node,
                        const std::string& name);

// The period of the node's passes over its odometry readers, s: each pass
// takes everything waiting, and the period keeps that to a quarter of a
// reader's history (`odometry_depth`) at `arrival_hz`, the fastest
// estimator's arrival rate, so that a stall of three periods loses nothing;
// within [0.005, 0.1] (0.1 when nothing arrives). 62.5 ms at 200 Hz with the
// default depth of 50. A stream that starts after silence waits up to 0.1 s
// for its first pass, so one faster than depth / 0.1 s (500 Hz at depth 50)
// wants a deeper history to keep its first samples.
double PassPeriod_s(int odometry_depth, double arrival_hz);

struct Ros2NodeOptions {
  // Node name, [A-Za-z_][A-Za-z0-9_]*; services live under /<ns>/<node>/.
  std::string node_name = "lostplot";
  // Namespace, "" (the root) or "/a/b".
  std::string node_namespace;
  // DDS domain, [0, 232] (ROS_DOMAIN_ID).
  int domain_id = 0;
  // Input topics; an estimator without one reads <name>/odom (Odometry).
  std::vector<InputTopic> inputs;
  // IMU topics. An estimator's IMU channel is on when it has one here, its
  // input is Odometry and its config has the imu block; else it is off and
  // its decisions are the velocity channel's.
  std::vector<ImuTopic> imu_inputs;
  // History depth of the (best-effort) IMU readers, [1, 100000]: 400 keeps
  // 0.4 s at 1 kHz.
  int imu_depth = 400;
  // Remap rules (FROM, TO), ROS names.
  std::vector<std::pair<std::string, std::string>> remaps;
  // Where the DiagnosticArray goes.
  std::string diagnostics_topic = "/diagnostics";
  // History depth of the odometry readers, [1, 100000]. rclcpp's
  // sensor-data profile keeps 5, 25 ms at 200 Hz, which a node on a busy
  // computer loses to one scheduling stall; 50 keeps 250 ms. (Depth does not
  // take part in QoS matching.)
  int odometry_depth = 50;
  // Options of the service (learn_all, tool version).
  service::ServiceOptions service;

  // Checks every field; the message names the option.
  Status Validate() const;
};

// What the node tells its user (start, health changes, errors), one line
// each, without newline.
using LogSink = std::function<void(const std::string&)>;

class Ros2Node {
 public:
  // Creates the service, the DDS participant and every reader, writer and
  // service endpoint. `config` must be valid. Fails with kConfigError when
  // an estimator config does not load, kInvalidArgument for bad options and
  // kInputError when DDS cannot create an entity.
  static Status Create(const service::ServiceConfig& config,
                       const Ros2NodeOptions& options, LogSink log,
                       std::unique_ptr<Ros2Node>* node);
  ~Ros2Node();
  Ros2Node(const Ros2Node&) = delete;
  Ros2Node& operator=(const Ros2Node&) = delete;

  // Serves until *stop is true (checked at every pass over the readers, at
  // least every 100 ms) or, when
  // `max_duration_s` > 0, that much wall time has passed; then ends the
  // service (with learn_all: commits). Returns the result of that end.
  Status Run(const std::atomic<bool>* stop, double max_duration_s);

  // The DDS names this node uses, for messages and tests.
  const std::vector<std::string>& dds_topics() const;

 private:
  struct Impl;
  explicit Ros2Node(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace lostplot::ros2
