// lostplot_ros_node: the service (lostplot::service) on ROS 1.
//
// Subscribes to one nav_msgs/Odometry or geometry_msgs/TwistStamped topic
// per estimator of the service config and publishes, per decision, a
// diagnostic_msgs/DiagnosticArray on /diagnostics (one DiagnosticStatus,
// Service::Diagnose: OK healthy, WARN a flagged window or an invalid sample
// while still healthy, ERROR degraded or wrong_rate (the message names both
// rates), STALE silent; key-values score, threshold, speed, speed bin,
// cut-off, status, t_end_s, imu_channel on/off) and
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
//   ~imu_inputs      list of "NAME:TOPIC": the sensor_msgs/Imu topic of
//                    estimator NAME for its IMU channel (on when its config
//                    has the imu block and its input is odometry, whose
//                    orientation is the attitude; default: none, off)
// Stream time is the message header stamp (the receive time if it is zero);
// Odometry velocity is taken in its child (body) frame, TwistStamped as given.
// The IMU is taken in the odometry's child frame (no TF is read): an Imu
// whose header.frame_id is not the odometry's child_frame_id (both
// non-empty) is still used, and the node warns once per estimator, naming
// both frames (a mounting rotation it cannot see would show as an IMU
// inconsistency). Each
// odometry sample waits for the IMU that covers it (service::ImuSync, at
// most 0.25 s), as `serve` takes its lines in time order.
#include <diagnostic_msgs/DiagnosticArray.h>
#include <diagnostic_msgs/DiagnosticStatus.h>
#include <diagnostic_msgs/KeyValue.h>
#include <geometry_msgs/TwistStamped.h>
#include <nav_msgs/Odometry.h>
#include <ros/ros.h>
#include <sensor_msgs/Imu.h>
#include <std_srvs/SetBool.h>
#include <std_srvs/Trigger.h>

#include <cmath>
#include <memory>
#include <string>
#include <vector>

#include "lostplot/base/number_format.h"
#include "lostplot/service/imu_sync.h"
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

  void OnDecision(int e, const lostplot::Decision& d, Health) override {
    diagnostic_msgs::DiagnosticStatus& s = status_[e];
    // The service's rule, as the ROS 2 node's (wrong_rate names both rates).
    const lostplot::service::DiagnosticState diagnostic = service_->Diagnose(e, &d);
    s.level = diagnostic.level;
    s.message = diagnostic.message;
    s.values.resize(8);
    Set(&s.values[0], "score_m2_s2", d.score_m2_s2);
    Set(&s.values[1], "threshold_m2_s2", d.threshold_m2_s2);
    Set(&s.values[2], "speed_mps", d.speed_mps);
    Set(&s.values[3], "speed_bin", d.bin);
    Set(&s.values[4], "cutoff_hz", d.cutoff_hz);
    s.values[5].key = "status";
    s.values[5].value = lostplot::DecisionStatusName(d.status);
    s.values[6].key = "t_end_s";
    s.values[6].value = lostplot::FormatNumber(d.t_end_s);
    s.values[7].key = "imu_channel";
    s.values[7].value = service_->imu_on(e) ? "on" : "off";
    Publish(e, d.t_end_s);
  }
  void OnHealthChange(int e, double t_s, Health from, Health to) override {
    ROS_INFO("lostplot: %s: %s -> %s at t = %.3f s", Name(e).c_str(),
             lostplot::service::HealthName(from), lostplot::service::HealthName(to), t_s);
    if (to == Health::kStale || to == Health::kWrongRate) {
      const lostplot::service::DiagnosticState diagnostic = service_->Diagnose(e, nullptr);
      status_[e].level = diagnostic.level;
      status_[e].message = diagnostic.message;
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
  std::vector<std::string> inputs, imu_inputs;
  bool learn = false;
  private_nh.getParam("service_config", config_path);
  private_nh.getParam("inputs", inputs);
  private_nh.getParam("learn", learn);
  private_nh.getParam("imu_inputs", imu_inputs);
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
  // "NAME:TOPIC:TYPE" entries and "NAME:TOPIC" IMU entries, checked first.
  struct Input {
    int estimator;
    std::string topic, type;
  };
  std::vector<Input> parsed;
  for (const std::string& input : inputs) {
    const auto a = input.find(':');
    const auto b = input.rfind(':');
    if (a == std::string::npos || b == a) {
      ROS_FATAL("lostplot: ~inputs entry '%s' is not NAME:TOPIC:TYPE", input.c_str());
      return 2;
    }
    const std::string name = input.substr(0, a);
    const int e = config.EstimatorIndex(name);
    if (e < 0) {
      ROS_FATAL("lostplot: ~inputs names '%s', which the service config does not", name.c_str());
      return 2;
    }
    parsed.push_back({e, input.substr(a + 1, b - a - 1), input.substr(b + 1)});
    if (parsed.back().type != "odometry" && parsed.back().type != "twist_stamped") {
      ROS_FATAL("lostplot: input type '%s' must be odometry or twist_stamped",
                parsed.back().type.c_str());
      return 2;
    }
  }
  std::vector<std::string> imu_topic(config.estimators.size());
  for (const std::string& entry : imu_inputs) {
    const auto a = entry.find(':');
    const int e = a == std::string::npos ? -1 : config.EstimatorIndex(entry.substr(0, a));
    if (a == std::string::npos || a + 1 >= entry.size()) {
      ROS_FATAL("lostplot: ~imu_inputs entry '%s' is not NAME:TOPIC", entry.c_str());
      return 2;
    }
    if (e < 0) {
      ROS_FATAL("lostplot: ~imu_inputs names '%s', which the service config does not",
                entry.substr(0, a).c_str());
      return 2;
    }
    bool odometry = false;
    for (const Input& in : parsed) odometry = odometry || (in.estimator == e && in.type == "odometry");
    if (!odometry) {
      ROS_FATAL("lostplot: ~imu_inputs '%s': the IMU channel takes the attitude from the "
                "odometry's orientation; give the estimator an odometry input", entry.c_str());
      return 2;
    }
    imu_topic[e] = entry.substr(a + 1);
  }
  RosListener listener;
  lostplot::service::ServiceOptions options;
  options.learn_all = learn;
  options.tool_version = "lostplot_ros_node";
  // Estimators without an IMU topic keep the velocity channel alone.
  for (std::size_t e = 0; e < imu_topic.size(); ++e) {
    if (imu_topic[e].empty()) options.imu_off.push_back(config.estimators[e].name);
  }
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

  // The IMU channel's order of IMU and odometry, per estimator with one.
  std::vector<std::unique_ptr<lostplot::service::ImuSync>> sync(imu_topic.size());
  // Per estimator: the odometry's child frame (the body frame the IMU must
  // be in), and whether an IMU in another frame was said.
  struct Frames {
    std::string body;
    bool imu_warned = false;
  };
  std::vector<Frames> frames(imu_topic.size());
  // Gives the service what `q` has ready; warns when its rings had to grow.
  auto release = [s](lostplot::service::ImuSync* q, double now_s, bool finish) {
    const int grown = q->grown();
    q->Release(s, now_s, finish);
    if (q->grown() > grown) ROS_WARN("lostplot: %s", q->GrownMessage().c_str());
  };
  std::vector<ros::Subscriber> subscribers;
  for (std::size_t e = 0; e < imu_topic.size(); ++e) {
    if (imu_topic[e].empty()) continue;
    const std::string& name = config.estimators[e].name;
    if (!s->imu_on(static_cast<int>(e))) {
      ROS_WARN("lostplot: %s: IMU channel off (its config has no imu block); %s is ignored",
               name.c_str(), imu_topic[e].c_str());
      continue;
    }
    ROS_INFO("lostplot: %s: IMU channel on (%s, attitude from the odometry)", name.c_str(),
             imu_topic[e].c_str());
    sync[e] = std::make_unique<lostplot::service::ImuSync>(
        static_cast<int>(e), s->detector_config(static_cast<int>(e)));
    lostplot::service::ImuSync* q = sync[e].get();
    subscribers.push_back(nh.subscribe<sensor_msgs::Imu>(
        imu_topic[e], 10000,
        [q, &release, &frames, e, name,
         topic = imu_topic[e]](const sensor_msgs::Imu::ConstPtr& m) {
          Frames& fr = frames[e];
          if (!fr.imu_warned && !fr.body.empty() && !m->header.frame_id.empty() &&
              m->header.frame_id != fr.body) {
            fr.imu_warned = true;
            ROS_WARN("lostplot: %s: %s", name.c_str(),
                     lostplot::service::ImuFrameMessage(topic, m->header.frame_id, fr.body)
                         .c_str());
          }
          const double f[3] = {m->linear_acceleration.x, m->linear_acceleration.y,
                               m->linear_acceleration.z};
          const double w[3] = {m->angular_velocity.x, m->angular_velocity.y,
                               m->angular_velocity.z};
          q->AddImu(StampSeconds(m->header.stamp), f, w);
          release(q, lostplot::service::MonotonicSeconds(), false);
        }));
  }

  // One subscription per "NAME:TOPIC:TYPE".
  for (const Input& input : parsed) {
    const int e = input.estimator;
    if (input.type == "odometry") {
      lostplot::service::ImuSync* q = sync[e].get();
      subscribers.push_back(nh.subscribe<nav_msgs::Odometry>(
          input.topic, 10000,
          [s, e, q, &release, &frames](const nav_msgs::Odometry::ConstPtr& m) {
            const double v[3] = {m->twist.twist.linear.x, m->twist.twist.linear.y,
                                 m->twist.twist.linear.z};
            const double now_s = lostplot::service::MonotonicSeconds();
            if (q != nullptr && s->imu_on(e)) {
              if (frames[e].body != m->child_frame_id) frames[e].body = m->child_frame_id;
              const auto& o = m->pose.pose.orientation;
              const double world_q_body[4] = {o.w, o.x, o.y, o.z};
              q->AddSample(StampSeconds(m->header.stamp), v, world_q_body, now_s);
              release(q, now_s, false);
              return;
            }
            s->PushSample(e, StampSeconds(m->header.stamp), v, now_s);
          }));
    } else {
      subscribers.push_back(nh.subscribe<geometry_msgs::TwistStamped>(
          input.topic, 10000, [s, e](const geometry_msgs::TwistStamped::ConstPtr& m) {
            const double v[3] = {m->twist.linear.x, m->twist.linear.y, m->twist.linear.z};
            s->PushSample(e, StampSeconds(m->header.stamp), v,
                          lostplot::service::MonotonicSeconds());
          }));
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
  // Odometry that waited too long for its IMU goes on here, too.
  ros::Timer tick = nh.createTimer(ros::Duration(0.1), [s, &sync,
                                                        &release](const ros::TimerEvent&) {
    const double now_s = lostplot::service::MonotonicSeconds();
    for (auto& q : sync) {
      if (q) release(q.get(), now_s, false);
    }
    s->Tick(now_s);
  });
  ros::spin();
  for (auto& q : sync) {
    if (q) q->Release(s, lostplot::service::MonotonicSeconds(), true);
  }
  s->Finish(lostplot::service::MonotonicSeconds());
  return 0;
}
