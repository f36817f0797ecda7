// lostplot_ros2: the service as a ROS 2 node over CycloneDDS (ros2_node.h).
// Parses arguments, handles signals and maps errors to the exit codes of
// every lostplot command.
#include <atomic>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "lostplot/service/service_config.h"
#include "ros2_node.h"

namespace {

std::atomic<bool> g_stop{false};

void OnSignal(int) { g_stop.store(true); }

constexpr const char* kExitCodes =
    "Exit codes: 0 ok, 1 internal error, 2 bad command line, 3 DDS could not "
    "be started, 4 the service config or a detector config does not load (or, "
    "with --learn, a commit fails).";

int ExitCode(const lostplot::Status& status) {
  switch (status.code()) {
    case lostplot::StatusCode::kOk: return 0;
    case lostplot::StatusCode::kInvalidArgument: return 2;
    case lostplot::StatusCode::kInputError: return 3;
    case lostplot::StatusCode::kConfigError: return 4;
    case lostplot::StatusCode::kOutputError: return 5;
    case lostplot::StatusCode::kUnavailable: return 6;
  }
  return 1;
}

void Log(const std::string& line) { std::fprintf(stderr, "%s\n", line.c_str()); }

}  // namespace

int main(int argc, char** argv) {
  CLI::App app(
      "lostplot_ros2: watch estimators on a ROS 2 robot (CycloneDDS, the wire "
      "protocol of rmw_cyclonedds_cpp). Subscribes to one nav_msgs/Odometry or "
      "geometry_msgs/TwistStamped topic per estimator of the service config "
      "(default <name>/odom) and, with --imu, its sensor_msgs/Imu, publishes diagnostic_msgs/DiagnosticArray on "
      "/diagnostics and serves ~/learn_healthy (std_srvs/SetBool), ~/commit "
      "and ~/reload (std_srvs/Trigger), for all estimators and as "
      "~/<name>/... for each. Runs until SIGINT/SIGTERM.");
  app.footer(kExitCodes);
  std::string config_path;
  std::vector<std::string> inputs, imu_inputs, remaps;
  lostplot::ros2::Ros2NodeOptions options;
  int domain_id = -1;
  double duration_s = 0.0;
  bool learn = false;
  app.add_option("--config", config_path, "Service config YAML (SERVICE.yaml)")->required();
  app.add_option("--input", inputs,
                 "NAME:TOPIC[:odometry|twist_stamped[:FRAME]], repeatable: the topic of "
                 "estimator NAME, its type (odometry) and the frame its velocity must be in "
                 "(Odometry: child_frame_id; default: any)");
  app.add_option("--imu", imu_inputs,
                 "NAME:TOPIC, repeatable: the sensor_msgs/Imu topic of estimator NAME for its "
                 "IMU channel (on when its config has the imu block and its --input is "
                 "odometry, whose orientation is the attitude; default: off)");
  app.add_option("--imu-depth", options.imu_depth,
                 "History depth of the (best-effort) IMU readers, [1, 100000]")
      ->capture_default_str();
  app.add_option("-r,--remap", remaps, "FROM:=TO, repeatable: rename a topic or service");
  app.add_option("--node-name", options.node_name, "Node name (services under ~/)")
      ->capture_default_str();
  app.add_option("--namespace", options.node_namespace, "Node namespace (\"\" or /a/b)");
  app.add_option("--domain-id", domain_id,
                 "DDS domain, [0, 232] (default: ROS_DOMAIN_ID, else 0)");
  app.add_option("--diagnostics-topic", options.diagnostics_topic, "Diagnostics topic")
      ->capture_default_str();
  app.add_option("--odometry-depth", options.odometry_depth,
                 "History depth of the (best-effort) odometry readers, [1, 100000]")
      ->capture_default_str();
  app.add_flag("--learn", learn,
               "Learn on every estimator for the whole run and commit at the end");
  app.add_option("--duration", duration_s, "Stop after this many seconds (0: run until a signal)")
      ->check(CLI::NonNegativeNumber);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }

  // Options that CLI11 does not check.
  if (domain_id < 0) {
    const char* env = std::getenv("ROS_DOMAIN_ID");
    if (env != nullptr && *env != '\0') {
      char* end = nullptr;
      const long value = std::strtol(env, &end, 10);
      if (*end != '\0' || value < 0 || value > 232) {
        Log(std::string("lostplot_ros2: ROS_DOMAIN_ID '") + env + "' is not an integer in [0, 232]");
        return 2;
      }
      domain_id = static_cast<int>(value);
    } else {
      domain_id = 0;
    }
  }
  options.domain_id = domain_id;
  for (const std::string& text : inputs) {
    lostplot::ros2::InputTopic input;
    const lostplot::Status status = lostplot::ros2::ParseInputTopic(text, &input);
    if (!status.ok()) {
      Log("lostplot_ros2: " + status.message());
      return 2;
    }
    options.inputs.push_back(input);
  }
  for (const std::string& text : imu_inputs) {
    lostplot::ros2::ImuTopic imu;
    const lostplot::Status status = lostplot::ros2::ParseImuTopic(text, &imu);
    if (!status.ok()) {
      Log("lostplot_ros2: " + status.message());
      return 2;
    }
    options.imu_inputs.push_back(imu);
  }
  for (const std::string& text : remaps) {
    const std::size_t sep = text.find(":=");
    if (sep == std::string::npos || sep == 0 || sep + 2 >= text.size()) {
      Log("lostplot_ros2: --remap '" + text + "': expected FROM:=TO");
      return 2;
    }
    options.remaps.emplace_back(text.substr(0, sep), text.substr(sep + 2));
  }
  options.service.learn_all = learn;
  options.service.tool_version = std::string("lostplot_ros2 ") + LOSTPLOT_VERSION;

  lostplot::service::ServiceConfig config;
  lostplot::Status status = lostplot::service::LoadServiceConfig(config_path, &config);
  if (!status.ok()) {
    Log("lostplot_ros2: " + status.message());
    return 4;
  }
  std::unique_ptr<lostplot::ros2::Ros2Node> node;
  status = lostplot::ros2::Ros2Node::Create(config, options, Log, &node);
  if (!status.ok()) {
    Log("lostplot_ros2: " + status.message());
    return ExitCode(status);
  }
  std::signal(SIGINT, OnSignal);
  std::signal(SIGTERM, OnSignal);
  std::string topics;
  for (const std::string& t : node->dds_topics()) topics += (topics.empty() ? "" : " ") + t;
  Log("lostplot_ros2: domain " + std::to_string(domain_id) + ", DDS topics: " + topics);
  status = node->Run(&g_stop, duration_s);
  if (!status.ok()) Log("lostplot_ros2: " + status.message());
  return ExitCode(status);
}
