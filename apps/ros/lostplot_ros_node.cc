// lostplot_ros_node: the service (lostplot::service) on ROS 1.
//
// Subscribes to one nav_msgs/Odometry or geometry_msgs/TwistStamped topic
// per estimator of the service config and publishes, per decision, a
// diagnostic_msgs/DiagnosticArray on /diagnostics (one DiagnosticStatus:
// OK healthy, WARN a flagged window while still healthy, ERROR degraded,
// STALE silent; key-values score, threshold, speed, speed bin, cut-off) and
// the same DiagnosticStatus, latched, on ~<name>/health. Services:
// ~<name>/set_healthy (std_srvs/SetBool: learn while true) and
// ~<name>/commit (std_srvs/Trigger: write the learned config and switch).
// Every decision, hysteresis and learning step is the library's; this file
// only converts messages.
//
// Parameters (private):
//   ~service_config  path of the service config (SERVICE.yaml), required
//   ~inputs          list of "NAME:TOPIC:TYPE", TYPE odometry | twist_stamped
//   ~learn           learn on every estimator for the whole run (bool)
// Stream time is the message header stamp (the receive time if it is zero);
// Odometry velocity is taken in its child (body) frame, TwistStamped as given.
#include <diagnostic_msgs/DiagnosticArray.h>
#include <diagnostic_msgs/DiagnosticStatus.h>
#include <diagnostic_msgs/KeyValue.h>
#include <geometry_msgs/TwistStamped.h>
#include <nav_msgs/Odometry.h>
#include <ros/ros.h>
#include <std_srvs/SetBool.h>
#include <std_srvs/Trigger.h>

#include <cmath>
#include <memory>
#include <string>
#include <vector>

#include "lostplot/base/number_format.h"
#include "lostplot/service/service.h"
#include "lostplot/service/service_config.h"
#include "lostplot/service/service_runner.h"

namespace {

using lostplot::service::Health;

class RosListener : public lostplot::service::ServiceListener {
 public:
  void Init(ros::NodeHandle* nh, ros::NodeHandle* private_nh,
            const lostplot::service::Service* service) {
    service_ = service;
    diagnostics_ = nh->advertise<diagnostic_msgs::DiagnosticArray>("/diagnostics", 100);
    for (int i = 0; i < service->estimators(); ++i) {
      const std::string& name = service->config().estimators[i].name;
      health_.push_back(private_nh->advertise<diagnostic_msgs::DiagnosticStatus>(
          name + "/health", 10, /*latch=*/true));
      status_.emplace_back();
      status_.back().name = "lostplot: " + name;
      status_.back().hardware_id = name;
    }
    array_.status.resize(1);
  }

  void OnDecision(int e, const lostplot::Decision& d, Health health) override {
    diagnostic_msgs::DiagnosticStatus& s = status_[e];
    s.level = Level(health, d.flagged);
    s.message = lostplot::service::HealthName(health);
    if (d.flagged && health == Health::kHealthy) s.message = "flagged window";
    s.values.resize(7);
    Set(&s.values[0], "score_m2_s2", d.score_m2_s2);
    Set(&s.values[1], "threshold_m2_s2", d.threshold_m2_s2);
    Set(&s.values[2], "speed_mps", d.speed_mps);
    Set(&s.values[3], "speed_bin", d.bin);
    Set(&s.values[4], "cutoff_hz", d.cutoff_hz);
    s.values[5].key = "status";
    s.values[5].value = lostplot::DecisionStatusName(d.status);
    s.values[6].key = "t_end_s";
    s.values[6].value = lostplot::FormatNumber(d.t_end_s);
    Publish(e, d.t_end_s);
  }
  void OnHealthChange(int e, double t_s, Health from, Health to) override {
    ROS_INFO("lostplot: %s: %s -> %s at t = %.3f s", Name(e).c_str(),
             lostplot::service::HealthName(from), lostplot::service::HealthName(to), t_s);
    if (to == Health::kStale || to == Health::kWrongRate) {
      status_[e].level = Level(to, false);
      status_[e].message = lostplot::service::HealthName(to);
      Publish(e, std::isfinite(t_s) ? t_s : ros::Time::now().toSec());
    }
  }
  void OnError(const lostplot::service::ServiceError& error) override {
    ROS_WARN("lostplot: %s: %s", lostplot::service::ErrorKindName(error.kind),
             error.message.c_str());
  }
  void OnConfig(int e, const std::string& path, const std::string& reason, double) override {
    ROS_INFO("lostplot: %s uses %s (%s)", Name(e).c_str(), path.c_str(), reason.c_str());
  }
  void OnLearning(int e, bool learning, std::int64_t windows) override {
    ROS_INFO("lostplot: %s learning %s (%lld windows so far)", Name(e).c_str(),
             learning ? "on" : "off", static_cast<long long>(windows));
  }
  void OnCommit(int e, const std::string& config_path, const std::string&,
                const lostplot::calib::StatsConfigSummary& summary,
                const lostplot::DetectorConfig& config) override {
    ROS_INFO("lostplot: %s committed %s: %lld windows, threshold %g (bound %.3g)",
             Name(e).c_str(), config_path.c_str(), static_cast<long long>(summary.windows),
             config.threshold_m2_s2, summary.relative_error_bound);
    OnStatus(service_->GetStatus(lostplot::service::MonotonicSeconds()));
  }
  void OnStatus(const lostplot::service::ServiceStatus& status) override {
    for (const lostplot::service::EstimatorStatus& e : status.estimators) {
      ROS_INFO("lostplot: %s: %s, %lld samples, %lld decisions, %lld flagged", e.name.c_str(),
               lostplot::service::HealthName(e.health), static_cast<long long>(e.samples),
               static_cast<long long>(e.decisions), static_cast<long long>(e.flagged));
    }
  }

 private:
  static std::uint8_t Level(Health health, bool flagged) {
    if (health == Health::kStale) return 3;
    if (health == Health::kDegraded) return diagnostic_msgs::DiagnosticStatus::ERROR;
    // The rate does not match the config: the decisions mean nothing.
    if (health == Health::kWrongRate) return diagnostic_msgs::DiagnosticStatus::ERROR;
    return flagged ? diagnostic_msgs::DiagnosticStatus::WARN : diagnostic_msgs::DiagnosticStatus::OK;
  }
  static void Set(diagnostic_msgs::KeyValue* kv, const char* key, double value) {
    kv->key = key;
    kv->value = std::isfinite(value) ? lostplot::FormatNumber(value) : "";
  }
  std::string Name(int e) const { return service_->config().estimators[e].name; }
  void Publish(int e, double t_s) {
    array_.header.stamp = t_s > 0.0 ? ros::Time(t_s) : ros::Time::now();
    array_.status[0] = status_[e];
    diagnostics_.publish(array_);
    health_[e].publish(status_[e]);
  }

  const lostplot::service::Service* service_ = nullptr;
  ros::Publisher diagnostics_;
  std::vector<ros::Publisher> health_;
  std::vector<diagnostic_msgs::DiagnosticStatus> status_;
  diagnostic_msgs::DiagnosticArray array_;
};

double StampSeconds(const ros::Time& stamp) {
  return stamp.isZero() ? ros::Time::now().toSec() : stamp.toSec();
}

}  // namespace

int main(int argc, char** argv) {
  ros::init(argc, argv, "lostplot");
  ros::NodeHandle nh;
  ros::NodeHandle private_nh("~");
  std::string config_path;
  std::vector<std::string> inputs;
  bool learn = false;
  private_nh.getParam("service_config", config_path);
  private_nh.getParam("inputs", inputs);
  private_nh.getParam("learn", learn);
  if (config_path.empty()) {
    ROS_FATAL("lostplot: parameter ~service_config is required");
    return 2;
  }
  lostplot::service::ServiceConfig config;
  lostplot::Status status = lostplot::service::LoadServiceConfig(config_path, &config);
  if (!status.ok()) {
    ROS_FATAL("lostplot: %s", status.message().c_str());
    return 4;
  }
  RosListener listener;
  lostplot::service::ServiceOptions options;
  options.learn_all = learn;
  options.tool_version = "lostplot_ros_node";
  std::unique_ptr<lostplot::service::Service> service;
  status = lostplot::service::Service::Create(config, options, &listener,
                                              lostplot::service::MonotonicSeconds(), &service);
  if (!status.ok()) {
    ROS_FATAL("lostplot: %s", status.message().c_str());
    return 4;
  }
  listener.Init(&nh, &private_nh, service.get());
  service->Start();
  lostplot::service::Service* s = service.get();

  // One subscription per "NAME:TOPIC:TYPE".
  std::vector<ros::Subscriber> subscribers;
  for (const std::string& input : inputs) {
    const auto a = input.find(':');
    const auto b = input.rfind(':');
    if (a == std::string::npos || b == a) {
      ROS_FATAL("lostplot: ~inputs entry '%s' is not NAME:TOPIC:TYPE", input.c_str());
      return 2;
    }
    const std::string name = input.substr(0, a), topic = input.substr(a + 1, b - a - 1),
                      type = input.substr(b + 1);
    const int e = config.EstimatorIndex(name);
    if (e < 0) {
      ROS_FATAL("lostplot: ~inputs names '%s', which the service config does not", name.c_str());
      return 2;
    }
    if (type == "odometry") {
      subscribers.push_back(nh.subscribe<nav_msgs::Odometry>(
          topic, 10000, [s, e](const nav_msgs::Odometry::ConstPtr& m) {
            const double v[3] = {m->twist.twist.linear.x, m->twist.twist.linear.y,
                                 m->twist.twist.linear.z};
            s->PushSample(e, StampSeconds(m->header.stamp), v,
                          lostplot::service::MonotonicSeconds());
          }));
    } else if (type == "twist_stamped") {
      subscribers.push_back(nh.subscribe<geometry_msgs::TwistStamped>(
          topic, 10000, [s, e](const geometry_msgs::TwistStamped::ConstPtr& m) {
            const double v[3] = {m->twist.linear.x, m->twist.linear.y, m->twist.linear.z};
            s->PushSample(e, StampSeconds(m->header.stamp), v,
                          lostplot::service::MonotonicSeconds());
          }));
    } else {
      ROS_FATAL("lostplot: input type '%s' must be odometry or twist_stamped", type.c_str());
      return 2;
    }
  }

  // Learning and commit, per estimator.
  std::vector<ros::ServiceServer> servers;
  for (int e = 0; e < s->estimators(); ++e) {
    const std::string& name = config.estimators[e].name;
    servers.push_back(private_nh.advertiseService<std_srvs::SetBool::Request,
                                                  std_srvs::SetBool::Response>(
        name + "/set_healthy",
        [s, e](std_srvs::SetBool::Request& req, std_srvs::SetBool::Response& res) {
          const lostplot::Status st = s->SetHealthy(e, req.data);
          res.success = st.ok();
          res.message = st.ok() ? (req.data ? "learning" : "not learning") : st.message();
          return true;
        }));
    servers.push_back(private_nh.advertiseService<std_srvs::Trigger::Request,
                                                  std_srvs::Trigger::Response>(
        name + "/commit", [s, e](std_srvs::Trigger::Request&, std_srvs::Trigger::Response& res) {
          const lostplot::Status st = s->Commit(e);
          res.success = st.ok();
          res.message = st.ok() ? "committed" : st.message();
          return true;
        }));
  }
  // Staleness, on the same (single) callback thread as the samples.
  ros::Timer tick = nh.createTimer(ros::Duration(0.1), [s](const ros::TimerEvent&) {
    s->Tick(lostplot::service::MonotonicSeconds());
  });
  ros::spin();
  s->Finish(lostplot::service::MonotonicSeconds());
  return 0;
}
