#include "ros2_node.h"

#include <time.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <algorithm>
#include <deque>

#include "diagnostic_msgs.h"
#include "dds/dds.h"
#include "geometry_msgs.h"
#include "lostplot/base/number_format.h"
#include "lostplot/service/imu_sync.h"
#include "lostplot/service/service_runner.h"
#include "nav_msgs.h"
#include "sensor_msgs.h"
#include "std_srvs.h"

namespace lostplot::ros2 {
namespace {

using service::Health;

// Samples taken from a reader at a time.
constexpr int kTakeBatch = 64;
// The node wakes only for its passes over the odometry readers (PassPeriod_s:
// samples wait in the readers' history instead of waking the node one by
// one) and for service requests. The bounds of the pass period, s.
constexpr double kMinPass_s = 0.005;
constexpr double kMaxPass_s = 0.1;
// How long the arrival rate remembers a faster past, s (e-folding time).
constexpr double kRateMemory_s = 2.0;
// The attachment of an odometry reader: not attached to the waitset.
constexpr dds_attach_t kNotAttached = static_cast<dds_attach_t>(-2);
// How long a reply waits for the client's reply reader to be matched, s.
constexpr double kReplyWait_s = 2.0;
// Key-values of each DiagnosticStatus, and the characters of a value.
constexpr int kKeyValues = 16;
constexpr int kValueChars = 48;
const char* const kKeys[kKeyValues] = {
    "score_m2_s2",  "threshold_m2_s2", "cutoff_hz",           "speed_mps",
    "speed_bin",    "decision",        "t_end_s",             "samples",
    "rejected_samples", "wrong_frame_samples", "learning", "learned_windows",
    "invalid_samples", "imu_channel", "imu_samples", "config"};
// How long an odometry sample waits for the IMU that covers it, s of wall
// time (ros2_node.h).
constexpr double kMaxImuWait_s = 0.25;


double WallSeconds() {
  timespec ts;
  clock_gettime(CLOCK_REALTIME, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

bool ValidNameChars(const std::string& name) {
  for (char c : name) {
    const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') ||
                    (c >= '0' && c <= '9') || c == '_' || c == '/' || c == '~';
    if (!ok) return false;
  }
  return true;
}

// A QoS: reliable or best effort, keep last `depth`, volatile, XCDR1 (the
// plain CDR that rmw_cyclonedds_cpp writes).
dds_qos_t* MakeQos(bool reliable, int depth) {
  dds_qos_t* qos = dds_create_qos();
  dds_qset_reliability(qos, reliable ? DDS_RELIABILITY_RELIABLE : DDS_RELIABILITY_BEST_EFFORT,
                       DDS_SECS(1));
  dds_qset_history(qos, DDS_HISTORY_KEEP_LAST, depth);
  dds_qset_durability(qos, DDS_DURABILITY_VOLATILE);
  const dds_data_representation_id_t xcdr1 = DDS_DATA_REPRESENTATION_XCDR1;
  dds_qset_data_representation(qos, 1, &xcdr1);
  return qos;
}

// The kinds of service the node offers.
enum class ServiceKind : uint8_t { kLearn, kCommit, kReload };

}  // namespace

Status ParseInputTopic(const std::string& text, InputTopic* input) {
  std::vector<std::string> parts;
  std::size_t start = 0;
  while (true) {
    const std::size_t colon = text.find(':', start);
    parts.push_back(text.substr(start, colon - start));
    if (colon == std::string::npos) break;
    start = colon + 1;
  }
  if (parts.size() < 2 || parts.size() > 4 || parts[0].empty() || parts[1].empty()) {
    return Status::Invalid("--input '" + text +
                           "': expected NAME:TOPIC[:odometry|twist_stamped[:FRAME]]");
  }
  *input = InputTopic();
  input->estimator = parts[0];
  input->topic = parts[1];
  if (parts.size() >= 3) {
    if (parts[2] == "odometry") {
      input->type = InputType::kOdometry;
    } else if (parts[2] == "twist_stamped") {
      input->type = InputType::kTwistStamped;
    } else {
      return Status::Invalid("--input '" + text + "': type '" + parts[2] +
                             "' is not odometry or twist_stamped");
    }
  }
  if (parts.size() == 4) input->frame = parts[3];
  return Status::Ok();
}

Status ParseImuTopic(const std::string& text, ImuTopic* imu) {
  const std::size_t colon = text.find(':');
  if (colon == std::string::npos || colon == 0 || colon + 1 >= text.size() ||
      text.find(':', colon + 1) != std::string::npos) {
    return Status::Invalid("--imu '" + text + "': expected NAME:TOPIC");
  }
  imu->estimator = text.substr(0, colon);
  imu->topic = text.substr(colon + 1);
  return Status::Ok();
}

std::string ResolveName(const std::string& ns, const std::string& node,
                        const std::string& name) {
  if (name.empty() || !ValidNameChars(name)) return "";
  std::string out;
  if (name[0] == '/') {
    out = name;
  } else if (name[0] == '~') {
    if (name.size() > 1 && name[1] != '/') return "";
    out = ns + "/" + node + name.substr(1);
  } else {
    out = ns + "/" + name;
  }
  if (out.find('~') != std::string::npos || out.find("//") != std::string::npos) return "";
  while (out.size() > 1 && out.back() == '/') out.pop_back();
  return out;
}

double PassPeriod_s(int odometry_depth, double arrival_hz) {
  if (!(arrival_hz > 0.0)) return kMaxPass_s;
  return std::clamp(odometry_depth / (4.0 * arrival_hz), kMinPass_s, kMaxPass_s);
}

Status Ros2NodeOptions::Validate() const {
  if (node_name.empty() || !ValidNameChars(node_name) ||
      node_name.find_first_of("/~") != std::string::npos ||
      (node_name[0] >= '0' && node_name[0] <= '9')) {
    return Status::Invalid("--node-name '" + node_name +
                           "': expected [A-Za-z_][A-Za-z0-9_]*");
  }
  if (!node_namespace.empty() &&
      (node_namespace[0] != '/' || ResolveName("", "n", node_namespace) != node_namespace)) {
    return Status::Invalid("--namespace '" + node_namespace + "': expected \"\" or /a/b");
  }
  if (domain_id < 0 || domain_id > 232) {
    return Status::Invalid("domain id " + std::to_string(domain_id) +
                           " (--domain-id or ROS_DOMAIN_ID) is outside [0, 232]");
  }
  if (odometry_depth < 1 || odometry_depth > 100000) {
    return Status::Invalid("--odometry-depth " + std::to_string(odometry_depth) +
                           " is outside [1, 100000]");
  }
  for (const auto& [from, to] : remaps) {
    if (ResolveName(node_namespace, node_name, from).empty() ||
        ResolveName(node_namespace, node_name, to).empty()) {
      return Status::Invalid("--remap '" + from + ":=" + to + "': not a valid ROS name");
    }
  }
  if (ResolveName(node_namespace, node_name, diagnostics_topic).empty()) {
    return Status::Invalid("--diagnostics-topic '" + diagnostics_topic +
                           "': not a valid ROS name");
  }
  for (const InputTopic& input : inputs) {
    if (ResolveName(node_namespace, node_name, input.topic).empty()) {
      return Status::Invalid("--input " + input.estimator + ": topic '" + input.topic +
                             "' is not a valid ROS name");
    }
  }
  if (imu_depth < 1 || imu_depth > 100000) {
    return Status::Invalid("--imu-depth " + std::to_string(imu_depth) +
                           " is outside [1, 100000]");
  }
  for (const ImuTopic& imu : imu_inputs) {
    if (ResolveName(node_namespace, node_name, imu.topic).empty()) {
      return Status::Invalid("--imu " + imu.estimator + ": topic '" + imu.topic +
                             "' is not a valid ROS name");
    }
  }
  return Status::Ok();
}

// One estimator's subscription and diagnostics.
struct Estimator {
  InputTopic input;
  dds_entity_t reader = 0;
  // The IMU channel's topic ("" none) and reader, the IMU samples
  // received, and the order they and the odometry go to the service in.
  std::string imu_topic;
  dds_entity_t imu_reader = 0;
  std::int64_t imu_samples = 0;
  std::unique_ptr<service::ImuSync> sync;
  int sync_grown = 0;  // sync->grown() when last said.
  // The odometry's child frame (the body frame the IMU is taken in), and
  // whether an IMU in another frame was said.
  std::string body_frame;
  bool imu_frame_said = false;
  std::int64_t wrong_frame = 0;
  double last_frame_report_s = -1e9;
  // The DiagnosticStatus strings this node owns.
  std::string name, hardware_id, message, config_path;
  char values[kKeyValues][kValueChars] = {};
};

// One service endpoint pair.
struct ServiceEndpoint {
  ServiceKind kind = ServiceKind::kLearn;
  int estimator = -1;  // -1: every estimator.
  std::string name;    // Resolved ROS name.
  dds_entity_t reader = 0, writer = 0;
};

// A reply waiting for its client's reply reader to be matched.
struct PendingReply {
  int endpoint = 0;
  std::uint64_t guid = 0;
  std::int64_t sequence = 0;
  bool success = false;
  std::string message;
  double deadline_s = 0.0;
};

struct Ros2Node::Impl : public service::ServiceListener {
  Ros2NodeOptions options;
  LogSink log;
  std::unique_ptr<service::Service> service;
  dds_entity_t participant = 0, waitset = 0, diagnostics = 0;
  std::vector<Estimator> estimators;
  std::vector<ServiceEndpoint> endpoints;
  std::deque<PendingReply> pending;
  std::vector<std::string> topics;
  std::vector<diagnostic_msgs_msg_dds__DiagnosticStatus_> status;
  std::vector<diagnostic_msgs_msg_dds__KeyValue_> key_values;
  diagnostic_msgs_msg_dds__DiagnosticArray_ array{};
  char empty[1] = {0};

  ~Impl() override {
    if (participant > 0) dds_delete(participant);
  }

  // The resolved and remapped name of `name`.
  std::string Name(const std::string& name) const {
    const std::string resolved = ResolveName(options.node_namespace, options.node_name, name);
    for (const auto& [from, to] : options.remaps) {
      if (ResolveName(options.node_namespace, options.node_name, from) == resolved) {
        return ResolveName(options.node_namespace, options.node_name, to);
      }
    }
    return resolved;
  }

  Status Check(dds_entity_t entity, const std::string& what) {
    if (entity >= 0) return Status::Ok();
    return Status::Input("lostplot_ros2: cannot create the DDS " + what + ": " +
                         dds_strretcode(entity));
  }

  // Creates a reader of `desc` on DDS topic `topic`, attached to the
  // waitset with `attach` (the estimator, or -1 for a service).
  Status CreateReader(const dds_topic_descriptor_t& desc, const std::string& topic,
                      const dds_qos_t* qos, dds_attach_t attach, dds_entity_t* reader) {
    const dds_entity_t t = dds_create_topic(participant, &desc, topic.c_str(), nullptr, nullptr);
    LOSTPLOT_RETURN_IF_ERROR(Check(t, "topic " + topic));
    *reader = dds_create_reader(participant, t, qos, nullptr);
    LOSTPLOT_RETURN_IF_ERROR(Check(*reader, "reader of " + topic));
    const dds_entity_t condition = dds_create_readcondition(*reader, DDS_ANY_STATE);
    LOSTPLOT_RETURN_IF_ERROR(Check(condition, "read condition of " + topic));
    if (attach != kNotAttached) dds_waitset_attach(waitset, condition, attach);
    topics.push_back(topic);
    return Status::Ok();
  }

  // Creates a writer of `desc` on DDS topic `topic`.
  Status CreateWriter(const dds_topic_descriptor_t& desc, const std::string& topic,
                      const dds_qos_t* qos, dds_entity_t* writer) {
    const dds_entity_t t = dds_create_topic(participant, &desc, topic.c_str(), nullptr, nullptr);
    LOSTPLOT_RETURN_IF_ERROR(Check(t, "topic " + topic));
    *writer = dds_create_writer(participant, t, qos, nullptr);
    LOSTPLOT_RETURN_IF_ERROR(Check(*writer, "writer of " + topic));
    topics.push_back(topic);
    return Status::Ok();
  }

  Status CreateEntities() {
    participant = dds_create_participant(static_cast<dds_domainid_t>(options.domain_id),
                                         nullptr, nullptr);
    LOSTPLOT_RETURN_IF_ERROR(Check(participant, "participant (domain " +
                                                    std::to_string(options.domain_id) + ")"));
    waitset = dds_create_waitset(participant);
    LOSTPLOT_RETURN_IF_ERROR(Check(waitset, "waitset"));
    // Odometry or TwistStamped readers, sensor-data QoS; diagnostics and
    // services reliable, keep last 10 (ROS 2's default profiles).
    std::unique_ptr<dds_qos_t, void (*)(dds_qos_t*)> sensor_qos(
        MakeQos(false, options.odometry_depth), dds_delete_qos);
    std::unique_ptr<dds_qos_t, void (*)(dds_qos_t*)> reliable_qos(MakeQos(true, 10),
                                                                   dds_delete_qos);
    std::unique_ptr<dds_qos_t, void (*)(dds_qos_t*)> imu_qos(MakeQos(false, options.imu_depth),
                                                              dds_delete_qos);
    for (std::size_t e = 0; e < estimators.size(); ++e) {
      Estimator& est = estimators[e];
      LOSTPLOT_RETURN_IF_ERROR(CreateReader(
          est.input.type == InputType::kOdometry ? nav_msgs_msg_dds__Odometry__desc
                                                 : geometry_msgs_msg_dds__TwistStamped__desc,
          "rt" + Name(est.input.topic), sensor_qos.get(), kNotAttached,
          &est.reader));
      if (!est.imu_topic.empty()) {
        LOSTPLOT_RETURN_IF_ERROR(CreateReader(sensor_msgs_msg_dds__Imu__desc,
                                              "rt" + Name(est.imu_topic), imu_qos.get(),
                                              kNotAttached, &est.imu_reader));
      }
    }
    LOSTPLOT_RETURN_IF_ERROR(CreateWriter(diagnostic_msgs_msg_dds__DiagnosticArray__desc,
                                          "rt" + Name(options.diagnostics_topic),
                                          reliable_qos.get(), &diagnostics));
    // Services: every estimator and each one.
    for (int e = -1; e < static_cast<int>(estimators.size()); ++e) {
      const std::string prefix = e < 0 ? "~/" : "~/" + estimators[e].input.estimator + "/";
      for (ServiceKind kind : {ServiceKind::kLearn, ServiceKind::kCommit, ServiceKind::kReload}) {
        ServiceEndpoint ep;
        ep.kind = kind;
        ep.estimator = e;
        ep.name = Name(prefix + (kind == ServiceKind::kLearn    ? "learn_healthy"
                                 : kind == ServiceKind::kCommit ? "commit"
                                                                : "reload"));
        const bool set_bool = kind == ServiceKind::kLearn;
        LOSTPLOT_RETURN_IF_ERROR(CreateReader(
            set_bool ? std_srvs_srv_dds__SetBool_Request__desc : std_srvs_srv_dds__Trigger_Request__desc,
            "rq" + ep.name + "Request", reliable_qos.get(), static_cast<dds_attach_t>(-1),
            &ep.reader));
        LOSTPLOT_RETURN_IF_ERROR(CreateWriter(
            set_bool ? std_srvs_srv_dds__SetBool_Response__desc
                     : std_srvs_srv_dds__Trigger_Response__desc,
            "rr" + ep.name + "Reply", reliable_qos.get(), &ep.writer));
        endpoints.push_back(std::move(ep));
      }
    }
    return Status::Ok();
  }

  // Sets up the DiagnosticArray: one status per estimator, kKeyValues
  // key-values each, all pointing at strings owned here.
  void InitDiagnostics() {
    const int n = static_cast<int>(estimators.size());
    status.resize(n);
    key_values.resize(static_cast<std::size_t>(n) * kKeyValues);
    for (int e = 0; e < n; ++e) {
      Estimator& est = estimators[e];
      est.name = "lostplot: " + est.input.estimator;
      est.hardware_id = est.input.estimator;
      est.message = "waiting for samples";
      est.config_path = service->GetStatus(service::MonotonicSeconds()).estimators[e].config_path;
      diagnostic_msgs_msg_dds__DiagnosticStatus_& s = status[e];
      s.level = 0;
      s.name = est.name.data();
      s.hardware_id = est.hardware_id.data();
      s.message = est.message.data();
      s.values._maximum = s.values._length = kKeyValues;
      s.values._buffer = &key_values[static_cast<std::size_t>(e) * kKeyValues];
      s.values._release = false;
      for (int k = 0; k < kKeyValues; ++k) {
        s.values._buffer[k].key = const_cast<char*>(kKeys[k]);
        s.values._buffer[k].value = est.values[k];
      }
      s.values._buffer[kKeyValues - 1].value = est.config_path.data();
      UpdateCounters(e);
    }
    array.header.frame_id = empty;
    array.status._maximum = array.status._length = static_cast<uint32_t>(n);
    array.status._buffer = status.data();
    array.status._release = false;
  }

  void SetValue(int e, int k, double value) {
    if (std::isfinite(value)) {
      std::snprintf(estimators[e].values[k], kValueChars, "%.9g", value);
    } else {
      estimators[e].values[k][0] = 0;
    }
  }
  void SetValue(int e, int k, std::int64_t value) {
    std::snprintf(estimators[e].values[k], kValueChars, "%lld", static_cast<long long>(value));
  }
  void SetValue(int e, int k, const char* value) {
    std::snprintf(estimators[e].values[k], kValueChars, "%s", value);
  }

  // Sample counters, learning state (allocation-free).
  void UpdateCounters(int e) {
    SetValue(e, 7, samples_[e]);
    SetValue(e, 8, rejected_[e]);
    SetValue(e, 9, estimators[e].wrong_frame);
    SetValue(e, 10, service->learning(e) ? "true" : "false");
    SetValue(e, 11, learned_[e]);
    SetValue(e, 12, invalid_[e]);
    SetValue(e, 13, service->imu_on(e) ? "on" : "off");
    SetValue(e, 14, estimators[e].imu_samples);
  }

  void SetMessage(int e, const char* message) {
    Estimator& est = estimators[e];
    est.message.assign(message);
    status[e].message = est.message.data();
  }

  // Whether a counter of dropped samples changed since the last publish,
  // and when the node last published (monotonic s).
  bool dropped_changed = false;
  double last_publish_s = 0.0;

  // Publishes when a drop counter changed, and at least once a second.
  void PublishIfDue(double now_s) {
    if (!dropped_changed && now_s - last_publish_s < 1.0) return;
    Publish();
  }

  // Publishes the array with every estimator's counters as they are now.
  void Publish() {
    for (std::size_t e = 0; e < estimators.size(); ++e) UpdateCounters(static_cast<int>(e));
    std::fill(unpublished.begin(), unpublished.end(), 0);
    publish_due = false;
    dropped_changed = false;
    last_publish_s = service::MonotonicSeconds();
    const double now = WallSeconds();
    array.header.stamp.sec = static_cast<int32_t>(std::floor(now));
    array.header.stamp.nanosec =
        static_cast<uint32_t>(std::min(999999999.0, (now - std::floor(now)) * 1e9));
    dds_write(diagnostics, &array);
  }

  // ServiceListener.
  // Decisions not yet published, per estimator; the array goes out once per
  // pass over the readers (so estimators deciding together share one
  // message), or before a second decision of the same estimator.
  std::vector<char> unpublished;
  bool publish_due = false;

  void OnDecision(int e, const Decision& d, Health) override {
    if (unpublished[e]) Publish();
    unpublished[e] = 1;
    publish_due = true;
    if (d.status == DecisionStatus::kInvalid) ++invalid_[e];
    // The service's rule: level and message (wrong_rate names both rates).
    const service::DiagnosticState diagnostic = service->Diagnose(e, &d);
    status[e].level = diagnostic.level;
    SetMessage(e, diagnostic.message);
    SetValue(e, 0, d.score_m2_s2);
    SetValue(e, 1, d.threshold_m2_s2);
    SetValue(e, 2, d.cutoff_hz);
    SetValue(e, 3, d.speed_mps);
    SetValue(e, 4, static_cast<std::int64_t>(d.bin));
    SetValue(e, 5, DecisionStatusName(d.status));
    SetValue(e, 6, d.t_end_s);
  }
  void OnHealthChange(int e, double t_s, Health from, Health to) override {
    log("lostplot_ros2: " + estimators[e].input.estimator + ": " + service::HealthName(from) +
        " -> " + service::HealthName(to) + " at t = " + FormatNumber(t_s) + " s");
    if (to == Health::kStale || from == Health::kStale || to == Health::kWrongRate ||
        from == Health::kWrongRate) {
      const service::DiagnosticState diagnostic = service->Diagnose(e, nullptr);
      status[e].level = diagnostic.level;
      SetMessage(e, diagnostic.message);
      Publish();
    }
  }
  void OnError(const service::ServiceError& error) override {
    const std::string who =
        error.estimator >= 0 ? estimators[error.estimator].input.estimator + ": " : "";
    log("lostplot_ros2: " + who + service::ErrorKindName(error.kind) + ": " + error.message);
  }
  void OnConfig(int e, const std::string& path, const std::string& reason, double) override {
    log("lostplot_ros2: " + estimators[e].input.estimator + " uses " + path + " (" + reason + ")");
    if (!status.empty()) {
      estimators[e].config_path = path;
      status[e].values._buffer[kKeyValues - 1].value = estimators[e].config_path.data();
    }
  }
  void OnLearning(int e, bool learning, std::int64_t windows) override {
    log("lostplot_ros2: " + estimators[e].input.estimator + " learning " +
        (learning ? "on" : "off") + " (" + std::to_string(windows) + " windows so far)");
    if (!status.empty()) UpdateCounters(e);
  }
  void OnCommit(int e, const std::string& config_path, const std::string&,
                const calib::StatsConfigSummary& summary, const DetectorConfig& config) override {
    log("lostplot_ros2: " + estimators[e].input.estimator + " committed " + config_path + ": " +
        std::to_string(summary.windows) + " windows, threshold " +
        FormatNumber(config.threshold_m2_s2) + " (bound " +
        FormatNumber(summary.relative_error_bound) + ")");
  }
  void OnStatus(const service::ServiceStatus& st) override {
    for (std::size_t e = 0; e < st.estimators.size() && e < learned_.size(); ++e) {
      learned_[e] = st.estimators[e].learned_windows;
      invalid_[e] = st.estimators[e].invalid;
    }
  }

  // Per estimator: messages received, samples the service rejected (not
  // after the previous one), samples it gave an "invalid" decision (a
  // velocity NaN, infinite or beyond input.max_speed_mps) and windows
  // learned (copied from the service's status at every tick).
  std::vector<std::int64_t> samples_, rejected_, invalid_, learned_;

  void RefreshCounters(double now_s) { OnStatus(service->GetStatus(now_s)); }

  // The message's stamp, s (the wall time when it is zero).
  static double StampSeconds(const std_msgs_msg_dds__Header_& header) {
    if (header.stamp.sec == 0 && header.stamp.nanosec == 0) return WallSeconds();
    return static_cast<double>(header.stamp.sec) + 1e-9 * header.stamp.nanosec;
  }

  // Gives the service the samples of estimator `e` that are ready
  // (service::ImuSync); `finish` gives every one.
  void Release(int e, double now_s, bool finish) {
    service::ImuSync& sync = *estimators[e].sync;
    const int rejected = sync.Release(service.get(), now_s, finish);
    if (rejected > 0) {
      rejected_[e] += rejected;
      dropped_changed = true;
    }
    if (sync.grown() > estimators[e].sync_grown) {
      estimators[e].sync_grown = sync.grown();
      log("lostplot_ros2: " + estimators[e].input.estimator + ": " + sync.GrownMessage());
    }
  }

  // Takes one sample of estimator `e`; `q` the Odometry's orientation
  // (x, y, z, w; nullptr for TwistStamped).
  void OnSample(int e, const std_msgs_msg_dds__Header_& header, const char* frame,
                const geometry_msgs_msg_dds__Vector3_& v,
                const geometry_msgs_msg_dds__Quaternion_* q, double now_s) {
    Estimator& est = estimators[e];
    ++samples_[e];
    if (!est.input.frame.empty() && std::strcmp(frame ? frame : "", est.input.frame.c_str()) != 0) {
      ++est.wrong_frame;
      dropped_changed = true;
      if (now_s - est.last_frame_report_s >= 1.0) {
        est.last_frame_report_s = now_s;
        log("lostplot_ros2: " + est.input.estimator + ": sample in frame '" +
            std::string(frame ? frame : "") + "', expected '" + est.input.frame +
            "'; dropped (" + std::to_string(est.wrong_frame) + " so far)");
      }
      return;
    }
    const double t_s = StampSeconds(header);
    const double v_body_mps[3] = {v.x, v.y, v.z};
    if (est.sync && service->imu_on(e) && q != nullptr) {
      // Held until its IMU has come (Release). (The frame is copied only
      // when it changes.)
      if (frame != nullptr && est.body_frame != frame) est.body_frame = frame;
      const double world_q_body[4] = {q->w, q->x, q->y, q->z};
      est.sync->AddSample(t_s, v_body_mps, world_q_body, now_s);
      return;
    }
    if (!service->PushSample(e, t_s, v_body_mps, now_s)) {
      ++rejected_[e];
      dropped_changed = true;
    }
  }

  // Takes every sample waiting; returns the most taken from one reader.
  int TakeInputs(double now_s) {
    void* samples[kTakeBatch];
    dds_sample_info_t infos[kTakeBatch];
    int most = 0;
    for (std::size_t e = 0; e < estimators.size(); ++e) {
      // The IMU first (its samples wait for the odometry they cover). Its
      // load counts as its share of its own history.
      if (estimators[e].imu_reader > 0) {
        const int imu_taken = TakeImu(static_cast<int>(e));
        most = std::max(most, static_cast<int>(static_cast<long long>(imu_taken) *
                                               options.odometry_depth / options.imu_depth));
      }
      int taken = 0;
      while (true) {
        for (void*& s : samples) s = nullptr;
        const int n = dds_take(estimators[e].reader, samples, infos, kTakeBatch, kTakeBatch);
        if (n <= 0) break;
        taken += n;
        for (int i = 0; i < n; ++i) {
          if (!infos[i].valid_data) continue;
          if (estimators[e].input.type == InputType::kOdometry) {
            const auto* m = static_cast<const nav_msgs_msg_dds__Odometry_*>(samples[i]);
            OnSample(static_cast<int>(e), m->header, m->child_frame_id, m->twist.twist.linear,
                     &m->pose.pose.orientation, now_s);
          } else {
            const auto* m = static_cast<const geometry_msgs_msg_dds__TwistStamped_*>(samples[i]);
            OnSample(static_cast<int>(e), m->header, m->header.frame_id, m->twist.linear,
                     nullptr, now_s);
          }
        }
        dds_return_loan(estimators[e].reader, samples, n);
        if (n < kTakeBatch) break;
      }
      if (estimators[e].imu_reader > 0) Release(static_cast<int>(e), now_s, false);
      most = std::max(most, taken);
    }
    return most;
  }

  // Takes every IMU sample waiting for estimator `e` into its pending
  // queue (while its channel is on); returns how many were taken.
  int TakeImu(int e) {
    Estimator& est = estimators[e];
    void* samples[kTakeBatch];
    dds_sample_info_t infos[kTakeBatch];
    int taken = 0;
    while (true) {
      for (void*& s : samples) s = nullptr;
      const int n = dds_take(est.imu_reader, samples, infos, kTakeBatch, kTakeBatch);
      if (n <= 0) break;
      taken += n;
      for (int i = 0; i < n; ++i) {
        if (!infos[i].valid_data) continue;
        const auto* m = static_cast<const sensor_msgs_msg_dds__Imu_*>(samples[i]);
        ++est.imu_samples;
        if (!service->imu_on(e)) continue;
        const char* frame = m->header.frame_id != nullptr ? m->header.frame_id : "";
        if (!est.imu_frame_said && !est.body_frame.empty() && frame[0] != 0 &&
            est.body_frame != frame) {
          est.imu_frame_said = true;
          log("lostplot_ros2: " + est.input.estimator + ": " +
              service::ImuFrameMessage(Name(est.imu_topic), frame, est.body_frame));
        }
        const double f[3] = {m->linear_acceleration.x, m->linear_acceleration.y,
                             m->linear_acceleration.z};
        const double w[3] = {m->angular_velocity.x, m->angular_velocity.y,
                             m->angular_velocity.z};
        est.sync->AddImu(StampSeconds(m->header), f, w);
      }
      dds_return_loan(est.imu_reader, samples, n);
      if (n < kTakeBatch) break;
    }
    return taken;
  }

  // The fastest arrival rate of one reader, decaying over kRateMemory_s,
  // Hz; and the pass period it gives, s.
  double arrival_hz = 0.0;
  double PassPeriod(int most, double since_last_pass_s) {
    if (since_last_pass_s > 0.0) {
      arrival_hz = std::max(most / since_last_pass_s,
                            arrival_hz * std::exp(-since_last_pass_s / kRateMemory_s));
    }
    return ros2::PassPeriod_s(options.odometry_depth, arrival_hz);
  }

  // Carries out one request; returns the reply's success and message. For
  // every estimator, learning and commit concern those that can learn
  // (learn.enabled), as `serve`'s `*` does.
  std::pair<bool, std::string> Execute(const ServiceEndpoint& ep, bool data) {
    std::vector<int> which;
    for (int e = 0; e < static_cast<int>(estimators.size()); ++e) {
      const bool can_learn = service->config().estimators[e].learn.enabled;
      if (ep.estimator == e || (ep.estimator < 0 && (ep.kind == ServiceKind::kReload || can_learn))) {
        which.push_back(e);
      }
    }
    if (which.empty()) return {false, "no estimator can learn (learn.enabled is false)"};
    Status status;
    if (ep.kind == ServiceKind::kLearn) status = service->SetHealthy(ep.estimator, data);
    if (ep.kind == ServiceKind::kCommit) status = service->Commit(ep.estimator);
    std::string message;
    bool success = status.ok();
    for (int e : which) {
      std::string done;
      if (ep.kind == ServiceKind::kLearn) {
        done = service->learning(e) ? "learning" : "not learning";
      } else if (ep.kind == ServiceKind::kCommit) {
        done = "config " + estimators[e].config_path;
      } else {
        const Status st = service->Reload(e, estimators[e].config_path);
        done = st.ok() ? "reloaded " + estimators[e].config_path : st.message();
        success = success && st.ok();
      }
      message += (message.empty() ? "" : "; ") + estimators[e].input.estimator + ": " + done;
      UpdateCounters(e);
    }
    if (!status.ok()) message = status.message() + "; " + message;
    return {success, message};
  }

  void TakeRequests(double now_s) {
    for (std::size_t i = 0; i < endpoints.size(); ++i) {
      const ServiceEndpoint& ep = endpoints[i];
      void* samples[1] = {nullptr};
      dds_sample_info_t info;
      while (dds_take(ep.reader, samples, &info, 1, 1) == 1) {
        PendingReply reply;
        reply.endpoint = static_cast<int>(i);
        bool data = false;
        if (ep.kind == ServiceKind::kLearn) {
          const auto* rq = static_cast<const std_srvs_srv_dds__SetBool_Request_*>(samples[0]);
          reply.guid = rq->client_guid;
          reply.sequence = rq->sequence_number;
          data = rq->data;
        } else {
          const auto* rq = static_cast<const std_srvs_srv_dds__Trigger_Request_*>(samples[0]);
          reply.guid = rq->client_guid;
          reply.sequence = rq->sequence_number;
        }
        const bool valid = info.valid_data;
        dds_return_loan(ep.reader, samples, 1);
        samples[0] = nullptr;
        if (!valid) continue;
        const auto [success, message] = Execute(ep, data);
        log("lostplot_ros2: " + ep.name + ": " + message);
        reply.success = success;
        reply.message = message;
        reply.deadline_s = now_s + kReplyWait_s;
        pending.push_back(std::move(reply));
      }
    }
  }

  // Sends the replies whose client is matched (rmw_cyclonedds' client
  // takes only replies that carry its own guid).
  void SendReplies(double now_s) {
    for (auto it = pending.begin(); it != pending.end();) {
      const ServiceEndpoint& ep = endpoints[it->endpoint];
      dds_publication_matched_status_t matched;
      dds_get_publication_matched_status(ep.writer, &matched);
      if (matched.current_count == 0 && now_s < it->deadline_s) {
        ++it;
        continue;
      }
      // SetBool_Response_ and Trigger_Response_ have the same fields.
      std_srvs_srv_dds__SetBool_Response_ reply;
      reply.client_guid = it->guid;
      reply.sequence_number = it->sequence;
      reply.success = it->success;
      reply.message = it->message.data();
      if (matched.current_count == 0) {
        log("lostplot_ros2: " + ep.name + ": no client reader matched; reply sent anyway");
      }
      dds_write(ep.writer, &reply);
      it = pending.erase(it);
    }
  }
};

Ros2Node::Ros2Node(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
Ros2Node::~Ros2Node() = default;

const std::vector<std::string>& Ros2Node::dds_topics() const { return impl_->topics; }

Status Ros2Node::Create(const service::ServiceConfig& config, const Ros2NodeOptions& options,
                        LogSink log, std::unique_ptr<Ros2Node>* node) {
  LOSTPLOT_RETURN_IF_ERROR(options.Validate());
  auto impl = std::make_unique<Impl>();
  impl->options = options;
  impl->log = log ? std::move(log) : [](const std::string&) {};
  // One input per estimator: the given one or <name>/odom.
  for (const service::EstimatorSpec& spec : config.estimators) {
    Estimator est;
    est.input.estimator = spec.name;
    est.input.topic = spec.name + "/odom";
    impl->estimators.push_back(std::move(est));
  }
  for (const InputTopic& input : options.inputs) {
    const int e = config.EstimatorIndex(input.estimator);
    if (e < 0) {
      return Status::Invalid("--input names '" + input.estimator +
                             "', which the service config does not");
    }
    impl->estimators[e].input = input;
  }
  for (const ImuTopic& imu : options.imu_inputs) {
    const int e = config.EstimatorIndex(imu.estimator);
    if (e < 0) {
      return Status::Invalid("--imu names '" + imu.estimator +
                             "', which the service config does not");
    }
    if (impl->estimators[e].input.type != InputType::kOdometry) {
      return Status::Invalid("--imu " + imu.estimator + ": the IMU channel takes the attitude "
                             "from the odometry's orientation; its --input must be odometry");
    }
    impl->estimators[e].imu_topic = imu.topic;
  }
  // Estimators without an IMU topic keep the velocity channel alone.
  service::ServiceOptions service_options = options.service;
  for (const Estimator& est : impl->estimators) {
    if (est.imu_topic.empty()) service_options.imu_off.push_back(est.input.estimator);
  }
  const std::size_t n = impl->estimators.size();
  impl->samples_.assign(n, 0);
  impl->rejected_.assign(n, 0);
  impl->invalid_.assign(n, 0);
  impl->learned_.assign(n, 0);
  impl->unpublished.assign(n, 0);
  Status status = service::Service::Create(config, service_options, impl.get(),
                                           service::MonotonicSeconds(), &impl->service);
  if (!status.ok()) return Status::Config(status.message());
  // The IMU order, its rings sized for the estimator's config.
  for (std::size_t e = 0; e < impl->estimators.size(); ++e) {
    if (impl->estimators[e].imu_topic.empty()) continue;
    const int i = static_cast<int>(e);
    impl->estimators[e].sync =
        std::make_unique<service::ImuSync>(i, impl->service->detector_config(i), kMaxImuWait_s);
  }
  LOSTPLOT_RETURN_IF_ERROR(impl->CreateEntities());
  impl->service->Start();
  impl->InitDiagnostics();
  for (std::size_t e = 0; e < impl->estimators.size(); ++e) {
    const Estimator& est = impl->estimators[e];
    if (est.imu_topic.empty()) continue;
    impl->log("lostplot_ros2: " + est.input.estimator + ": IMU channel " +
              (impl->service->imu_on(static_cast<int>(e))
                   ? "on (" + est.imu_topic + ", attitude from " + est.input.topic + ")"
                   : "off (" + est.config_path + " has no imu block; " + est.imu_topic +
                         " is read and ignored)"));
  }
  node->reset(new Ros2Node(std::move(impl)));
  return Status::Ok();
}

Status Ros2Node::Run(const std::atomic<bool>* stop, double max_duration_s) {
  Impl& m = *impl_;
  const double start_s = service::MonotonicSeconds();
  double last_tick_s = start_s;
  m.Publish();
  dds_attach_t triggered[8];
  double last_pass_s = start_s, next_pass_s = start_s + kMaxPass_s;
  while (!(stop && stop->load())) {
    const double now0 = service::MonotonicSeconds();
    if (max_duration_s > 0.0 && now0 - start_s >= max_duration_s) break;
    // Sleep until the next pass or a service request.
    double wait_s = next_pass_s - now0;
    if (max_duration_s > 0.0) wait_s = std::min(wait_s, start_s + max_duration_s - now0);
    const dds_return_t requests =
        wait_s > 0.0 ? dds_waitset_wait(m.waitset, triggered, 8,
                                        static_cast<dds_duration_t>(wait_s * 1e9))
                     : 0;
    const double now_s = service::MonotonicSeconds();
    if (requests > 0) m.TakeRequests(now_s);
    if (now_s >= next_pass_s) {
      const int most = m.TakeInputs(now_s);
      next_pass_s = now_s + m.PassPeriod(most, now_s - last_pass_s);
      last_pass_s = now_s;
      if (m.publish_due) m.Publish();
      if (now_s - last_tick_s >= 0.1) {
        last_tick_s = now_s;
        m.service->Tick(now_s);
        m.RefreshCounters(now_s);
        m.PublishIfDue(now_s);
      }
    }
    if (!m.pending.empty()) m.SendReplies(now_s);
  }
  const double end_s = service::MonotonicSeconds();
  for (std::size_t e = 0; e < m.estimators.size(); ++e) {
    if (m.estimators[e].imu_reader > 0) m.Release(static_cast<int>(e), end_s, true);
  }
  Status status = m.service->Finish(end_s);
  // Replies still waiting go out now.
  m.SendReplies(end_s + kReplyWait_s);
  m.RefreshCounters(end_s);
  m.Publish();
  return status;
}

}  // namespace lostplot::ros2
