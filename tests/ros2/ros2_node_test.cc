// lostplot_ros2 end to end on the loopback: a test peer (CycloneDDS, the
// node's own IDL) replays the nav2 turtlebot recording's /odom and a
// simulated faulty flight, reads /diagnostics through DDS, calls the
// services as `ros2 service call` would (rmw_cyclonedds' request header),
// and reads the node's QoS from DDS discovery. CYCLONEDDS_URI keeps
// discovery on 127.0.0.1 and every test uses a ROS_DOMAIN_ID of its own.
#include <gtest/gtest.h>
#include <fcntl.h>
#include <signal.h>
#include <sys/file.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstring>
#include <fstream>
#include <map>
#include <mutex>
#include <sstream>
#include <thread>

#include "dds/dds.h"
#include "diagnostic_msgs.h"
#include "geometry_msgs.h"
#include "lostplot/detector/detector_config.h"
#include "lostplot/detector/stream.h"
#include "lostplot/readers/log_reader.h"
#include "mcap_messages.h"
#include "nav_msgs.h"
#include "sensor_msgs.h"
#include "ros2_cdr.h"
#include "ros2_node.h"
#include "std_srvs.h"
#include "test_util.h"

namespace lostplot::ros2 {
namespace {

using Clock = std::chrono::steady_clock;
namespace lt = lostplot::testing;

// One DiagnosticStatus as received.
struct StatusCopy {
  int level = 0;
  std::string message;
  std::map<std::string, std::string> values;
  double Value(const std::string& key) const {
    const auto it = values.find(key);
    return it == values.end() || it->second.empty() ? NAN : std::stod(it->second);
  }
};
// One DiagnosticArray: hardware_id -> status.
using Snapshot = std::map<std::string, StatusCopy>;

// A DDS domain of this test process alone, on the loopback only. ctest runs
// these tests in parallel processes: each holds an flock on a file named for
// its domain for as long as it lives (the kernel drops it when the process
// ends, even on a crash), so no two tests can share a domain and hear each
// other's nodes. (A domain from the pid alone did collide in CI.)
int SetUpDomain() {
  static int domain = -1;
  if (domain < 0) {
    constexpr int kFirst = 1;
    constexpr int kLast = 232;
    const int start = static_cast<int>(getpid() % (kLast - kFirst + 1));
    for (int i = 0; i <= kLast - kFirst && domain < 0; ++i) {
      const int candidate = kFirst + (start + i) % (kLast - kFirst + 1);
      const std::string lock = "/tmp/lostplot-test-dds-domain-" + std::to_string(candidate) + ".lock";
      const int fd = open(lock.c_str(), O_CREAT | O_RDONLY | O_CLOEXEC, 0666);
      if (fd < 0) continue;
      if (flock(fd, LOCK_EX | LOCK_NB) == 0) {
        domain = candidate;  // fd stays open: the lock lasts the process
      } else {
        close(fd);
      }
    }
    if (domain < 0) {
      ADD_FAILURE() << "no free DDS domain in [1, 232]: every /tmp/lostplot-test-dds-domain-*.lock is held";
      domain = kFirst;
    }
  }
  setenv("CYCLONEDDS_URI",
         "<CycloneDDS><Domain Id=\"any\"><General><Interfaces>"
         "<NetworkInterface address=\"127.0.0.1\"/></Interfaces>"
         "<AllowMulticast>false</AllowMulticast></General><Discovery>"
         "<ParticipantIndex>auto</ParticipantIndex>"
         "<MaxAutoParticipantIndex>20</MaxAutoParticipantIndex>"
         "<Peers><Peer address=\"127.0.0.1\"/></Peers></Discovery></Domain></CycloneDDS>",
         1);
  setenv("ROS_DOMAIN_ID", std::to_string(domain).c_str(), 1);
  return domain;
}

dds_qos_t* Qos(bool reliable, bool keep_all, int depth) {
  dds_qos_t* qos = dds_create_qos();
  dds_qset_reliability(qos, reliable ? DDS_RELIABILITY_RELIABLE : DDS_RELIABILITY_BEST_EFFORT,
                       DDS_SECS(1));
  dds_qset_history(qos, keep_all ? DDS_HISTORY_KEEP_ALL : DDS_HISTORY_KEEP_LAST, depth);
  const dds_data_representation_id_t xcdr1 = DDS_DATA_REPRESENTATION_XCDR1;
  dds_qset_data_representation(qos, 1, &xcdr1);
  return qos;
}

// The test's side: publishers, a /diagnostics reader and service clients.
class Peer {
 public:
  explicit Peer(int domain) {
    participant_ = dds_create_participant(domain, nullptr, nullptr);
    EXPECT_GT(participant_, 0) << dds_strretcode(participant_);
    dds_qos_t* qos = Qos(true, true, 0);
    const dds_entity_t topic = dds_create_topic(
        participant_, &diagnostic_msgs_msg_dds__DiagnosticArray__desc, "rt/diagnostics", nullptr,
        nullptr);
    diagnostics_ = dds_create_reader(participant_, topic, qos, nullptr);
    dds_delete_qos(qos);
    reader_thread_ = std::thread([this] { ReadDiagnostics(); });
  }
  ~Peer() {
    stop_ = true;
    reader_thread_.join();
    dds_delete(participant_);
  }

  // A best-effort writer of Odometry (or `desc`) on DDS topic `topic`,
  // waiting until the node's reader is matched.
  dds_entity_t OdometryWriter(const std::string& topic,
                              const dds_topic_descriptor_t& desc = nav_msgs_msg_dds__Odometry__desc) {
    dds_qos_t* qos = Qos(false, false, 100);
    const dds_entity_t t = dds_create_topic(participant_, &desc, topic.c_str(), nullptr, nullptr);
    const dds_entity_t w = dds_create_writer(participant_, t, qos, nullptr);
    dds_delete_qos(qos);
    EXPECT_TRUE(WaitMatched(w)) << topic;
    return w;
  }

  static bool WaitMatched(dds_entity_t writer) {
    const auto end = Clock::now() + std::chrono::seconds(20);
    while (Clock::now() < end) {
      dds_publication_matched_status_t st;
      dds_get_publication_matched_status(writer, &st);
      if (st.current_count > 0) return true;
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    return false;
  }

  // Calls the ROS 2 service `name` (e.g. /lostplot/commit): SetBool with
  // `data` when `set_bool`, else Trigger. Returns the reply's success.
  bool Call(const std::string& name, bool set_bool, bool data, std::string* message) {
    dds_qos_t* qos = Qos(true, false, 10);
    const dds_entity_t tq = dds_create_topic(
        participant_,
        set_bool ? &std_srvs_srv_dds__SetBool_Request__desc : &std_srvs_srv_dds__Trigger_Request__desc,
        ("rq" + name + "Request").c_str(), nullptr, nullptr);
    const dds_entity_t tr = dds_create_topic(
        participant_,
        set_bool ? &std_srvs_srv_dds__SetBool_Response__desc : &std_srvs_srv_dds__Trigger_Response__desc,
        ("rr" + name + "Reply").c_str(), nullptr, nullptr);
    const dds_entity_t reader = dds_create_reader(participant_, tr, qos, nullptr);
    const dds_entity_t writer = dds_create_writer(participant_, tq, qos, nullptr);
    dds_delete_qos(qos);
    EXPECT_TRUE(WaitMatched(writer)) << name;
    // Wait until the node's reply writer has matched our reply reader.
    EXPECT_TRUE(WaitReaderMatched(reader)) << name;
    const std::uint64_t guid = 0xabcdef0012345678ull;
    const std::int64_t sequence = ++sequence_;
    if (set_bool) {
      std_srvs_srv_dds__SetBool_Request_ rq{guid, sequence, data};
      dds_write(writer, &rq);
    } else {
      std_srvs_srv_dds__Trigger_Request_ rq{guid, sequence, 0};
      dds_write(writer, &rq);
    }
    bool success = false, got = false;
    const auto end = Clock::now() + std::chrono::seconds(20);
    while (!got && Clock::now() < end) {
      void* samples[1] = {nullptr};
      dds_sample_info_t info;
      if (dds_take(reader, samples, &info, 1, 1) == 1) {
        const auto* r = static_cast<const std_srvs_srv_dds__SetBool_Response_*>(samples[0]);
        if (info.valid_data && r->client_guid == guid && r->sequence_number == sequence) {
          got = true;
          success = r->success;
          *message = r->message;
        }
        dds_return_loan(reader, samples, 1);
      } else {
        std::this_thread::sleep_for(std::chrono::milliseconds(5));
      }
    }
    EXPECT_TRUE(got) << "no reply from " << name;
    dds_delete(writer);
    dds_delete(reader);
    dds_delete(tq);
    dds_delete(tr);
    return success;
  }

  // Waits (up to 20 s) until a writer is matched with `reader`.
  static bool WaitReaderMatched(dds_entity_t reader) {
    const auto end = Clock::now() + std::chrono::seconds(20);
    while (Clock::now() < end) {
      dds_subscription_matched_status_t st;
      dds_get_subscription_matched_status(reader, &st);
      if (st.current_count > 0) return true;
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    return false;
  }
  bool WaitDiagnosticsMatched() { return WaitReaderMatched(diagnostics_); }

  // One endpoint as DDS discovery shows it.
  struct Endpoint {
    std::string type;
    dds_reliability_kind_t reliability = DDS_RELIABILITY_BEST_EFFORT;
    int depth = -1;  // Keep-last depth, -1 for keep-all.
  };
  // The endpoints discovery has shown, by "sub TOPIC" or "pub TOPIC", once
  // every one of `wanted` is among them (or, after 30 s, as they are).
  std::map<std::string, Endpoint> DiscoveredEndpoints(const std::vector<std::string>& wanted) {
    const dds_entity_t readers[2] = {
        dds_create_reader(participant_, DDS_BUILTIN_TOPIC_DCPSSUBSCRIPTION, nullptr, nullptr),
        dds_create_reader(participant_, DDS_BUILTIN_TOPIC_DCPSPUBLICATION, nullptr, nullptr)};
    std::map<std::string, Endpoint> endpoints;
    const auto end = Clock::now() + std::chrono::seconds(30);
    while (true) {
      for (int r = 0; r < 2; ++r) {
        void* samples[256] = {nullptr};
        dds_sample_info_t infos[256];
        const int n = dds_read(readers[r], samples, infos, 256, 256);
        for (int i = 0; i < n; ++i) {
          const auto* e = static_cast<const dds_builtintopic_endpoint_t*>(samples[i]);
          if (!infos[i].valid_data) continue;
          Endpoint endpoint;
          endpoint.type = e->type_name;
          dds_duration_t blocking;
          dds_qget_reliability(e->qos, &endpoint.reliability, &blocking);
          dds_history_kind_t history;
          int32_t depth = 0;
          dds_qget_history(e->qos, &history, &depth);
          endpoint.depth = history == DDS_HISTORY_KEEP_LAST ? depth : -1;
          endpoints[(r == 0 ? "sub " : "pub ") + std::string(e->topic_name)] = endpoint;
        }
        if (n > 0) dds_return_loan(readers[r], samples, n);
      }
      const bool all = std::all_of(wanted.begin(), wanted.end(), [&](const std::string& w) {
        return endpoints.count(w) > 0;
      });
      if (all || Clock::now() >= end) break;
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    for (dds_entity_t reader : readers) dds_delete(reader);
    return endpoints;
  }

  std::vector<Snapshot> snapshots() {
    std::lock_guard<std::mutex> lock(mutex_);
    return snapshots_;
  }
  // Waits until a snapshot satisfies `pred`.
  template <typename Pred>
  bool WaitFor(Pred pred, double timeout_s) {
    const auto end = Clock::now() + std::chrono::milliseconds(static_cast<int>(timeout_s * 1e3));
    while (Clock::now() < end) {
      {
        std::lock_guard<std::mutex> lock(mutex_);
        if (!snapshots_.empty() && pred(snapshots_.back())) return true;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    return false;
  }
  // Waits (up to 20 s) until `value` of the snapshots has stayed the same
  // over `quiet_s` of them (the node publishes at least once a second), so
  // that nothing written before is still on its way to the node's counts.
  template <typename Value>
  bool WaitQuiet(Value value, double quiet_s) {
    const auto end = Clock::now() + std::chrono::seconds(20);
    while (Clock::now() < end) {
      {
        std::lock_guard<std::mutex> lock(mutex_);
        if (!snapshots_.empty()) {
          const auto newest = value(snapshots_.back());
          std::size_t since = snapshots_.size() - 1;
          while (since > 0 && value(snapshots_[since - 1]) == newest) --since;
          if (std::chrono::duration<double>(received_.back() - received_[since]).count() >=
              quiet_s) {
            return true;
          }
        }
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    return false;
  }
  dds_entity_t participant() const { return participant_; }

 private:
  void ReadDiagnostics() {
    while (!stop_) {
      void* samples[16] = {nullptr};
      dds_sample_info_t infos[16];
      const int n = dds_take(diagnostics_, samples, infos, 16, 16);
      if (n <= 0) {
        std::this_thread::sleep_for(std::chrono::milliseconds(2));
        continue;
      }
      std::lock_guard<std::mutex> lock(mutex_);
      for (int i = 0; i < n; ++i) {
        if (!infos[i].valid_data) continue;
        const auto* a = static_cast<const diagnostic_msgs_msg_dds__DiagnosticArray_*>(samples[i]);
        Snapshot snapshot;
        for (uint32_t s = 0; s < a->status._length; ++s) {
          const auto& st = a->status._buffer[s];
          StatusCopy copy;
          copy.level = st.level;
          copy.message = st.message;
          for (uint32_t k = 0; k < st.values._length; ++k) {
            copy.values[st.values._buffer[k].key] = st.values._buffer[k].value;
          }
          snapshot[st.hardware_id] = copy;
        }
        snapshots_.push_back(std::move(snapshot));
        received_.push_back(Clock::now());
      }
      dds_return_loan(diagnostics_, samples, n);
    }
  }

  dds_entity_t participant_ = 0, diagnostics_ = 0;
  std::int64_t sequence_ = 0;
  std::atomic<bool> stop_{false};
  std::mutex mutex_;
  std::vector<Snapshot> snapshots_;
  std::vector<Clock::time_point> received_;  // When each snapshot came.
  std::thread reader_thread_;
};

// The node as a child process; stderr goes to a file.
class NodeProcess {
 public:
  NodeProcess(const std::vector<std::string>& args, const std::string& log_path) {
    pid_ = fork();
    if (pid_ == 0) {
      std::vector<char*> argv;
      static std::string exe = LOSTPLOT_ROS2_EXE;
      argv.push_back(exe.data());
      std::vector<std::string> copy = args;
      for (std::string& a : copy) argv.push_back(a.data());
      argv.push_back(nullptr);
      freopen(log_path.c_str(), "w", stderr);
      execv(exe.c_str(), argv.data());
      _exit(127);
    }
  }
  // Sends SIGTERM and returns the exit code.
  int Stop() {
    if (pid_ <= 0) return -1;
    kill(pid_, SIGTERM);
    int status = 0;
    waitpid(pid_, &status, 0);
    pid_ = -1;
    return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  }
  ~NodeProcess() { Stop(); }

 private:
  pid_t pid_ = -1;
};

std::string Num(double v) {
  char buffer[40];
  std::snprintf(buffer, sizeof(buffer), "%.17g", v);
  return buffer;
}

struct Sample {
  double t_s;
  double v[3];
};

std::vector<Sample> ReadStream(const std::string& path, double offset_s) {
  const lt::CsvTable table = lt::ReadCsvTable(path);
  const int t = table.Column("t"), x = table.Column("vx"), y = table.Column("vy"),
            z = table.Column("vz");
  std::vector<Sample> out;
  for (const auto& row : table.rows) out.push_back({row[t] + offset_s, {row[x], row[y], row[z]}});
  return out;
}

// The ROS time of `t_s` (whole seconds below it, nanoseconds rounded).
builtin_interfaces_msg_dds__Time_ StampOf(double t_s) {
  double sec = std::floor(t_s);
  long long nanosec = std::llround((t_s - sec) * 1e9);
  if (nanosec >= 1000000000) {
    sec += 1.0;
    nanosec -= 1000000000;
  }
  return {static_cast<int32_t>(sec), static_cast<uint32_t>(nanosec)};
}

// The stamp as the node reads it back (sec + nanosec * 1e-9).
double Stamped(double t_s) {
  const builtin_interfaces_msg_dds__Time_ stamp = StampOf(t_s);
  return static_cast<double>(stamp.sec) + stamp.nanosec * 1e-9;
}

void Write(dds_entity_t writer, const Sample& s, const char* frame) {
  nav_msgs_msg_dds__Odometry_ m;
  std::memset(&m, 0, sizeof(m));
  m.header.stamp = StampOf(s.t_s);
  char odom[] = "odom";
  m.header.frame_id = odom;
  m.child_frame_id = const_cast<char*>(frame);
  m.pose.pose.orientation.w = 1.0;
  m.twist.twist.linear = {s.v[0], s.v[1], s.v[2]};
  dds_write(writer, &m);
}

void WriteTwist(dds_entity_t writer, const Sample& s, const char* frame) {
  geometry_msgs_msg_dds__TwistStamped_ m;
  std::memset(&m, 0, sizeof(m));
  m.header.stamp = StampOf(s.t_s);
  m.header.frame_id = const_cast<char*>(frame);
  m.twist.linear = {s.v[0], s.v[1], s.v[2]};
  dds_write(writer, &m);
}

// Decisions of `estimator` in `serve`'s JSON lines: (t, health).
std::vector<std::pair<double, std::string>> ServeDecisions(const std::string& jsonl,
                                                           const std::string& estimator) {
  std::vector<std::pair<double, std::string>> out;
  std::istringstream in(jsonl);
  std::string line;
  const std::string tag = "\"estimator\":\"" + estimator + "\"";
  while (std::getline(in, line)) {
    if (line.find("\"type\":\"decision\"") == std::string::npos || line.find(tag) == std::string::npos) {
      continue;
    }
    const std::size_t t = line.find("\"t\":") + 4, h = line.find("\"health\":\"") + 10;
    out.emplace_back(std::stod(line.substr(t)), line.substr(h, line.find('"', h) - h));
  }
  return out;
}

class Ros2NodeTest : public ::testing::Test {
 protected:
  void SetUp() override {
    domain_ = SetUpDomain();
    const std::string src = LOSTPLOT_SOURCE_DIR;
    ASSERT_EQ(lt::RunLostplot("simulate --scenario " + src + "/configs/sim/figure8.yaml --seed 1 "
                              "--duration 40 --rate 200 -o " + dir_.File("healthy.csv")).exit_code, 0);
    ASSERT_EQ(lt::RunLostplot("calibrate -q " + dir_.File("healthy.csv") + " --name drone -o " +
                              dir_.File("drone.yaml")).exit_code, 0);
  }
  int domain_ = 0;
  lt::TempDir dir_;
};

TEST_F(Ros2NodeTest, ReplaysGiveServesHealthAndTheServicesLearnLikeCalibrate) {
  const std::string mcap = lt::SharedDataPath("evo_testdata/nav2_turtlebot.mcap");
  if (!lt::FileExists(mcap)) GTEST_SKIP() << mcap << " absent: skipped";
  const std::string src = LOSTPLOT_SOURCE_DIR;
  // GIVEN a faulty flight (noise inflation from 15 s for 10 s; replayed
  // from 5 s on, after the take-off transient), the turtlebot's
  // /odom with a config calibrated on it, and serve's decisions on both.
  ASSERT_EQ(lt::RunLostplot("simulate --scenario " + src + "/configs/sim/figure8.yaml --fault " +
                            src + "/configs/faults/noise_inflation.yaml --seed 3 --duration 30 --rate 200 -o " +
                            dir_.File("faulty.csv")).exit_code, 0);
  const lt::CommandResult cal =
      lt::RunLostplot("calibrate -q " + mcap + " --name turtlebot -o " + dir_.File("turtle.yaml"));
  ASSERT_EQ(cal.exit_code, 0) << cal.err;
  lt::WriteText(dir_.File("service.yaml"),
                "schema_version: 1\ninput: {on_full: block}\nestimators:\n"
                "  - name: turtlebot\n    config: turtle.yaml\n"
                "  - name: drone\n    config: drone.yaml\n    learned_config: drone.learned.yaml\n"
                "    learn: {enabled: true}\n");
  const std::vector<ros2_test::McapMessage> odom = ros2_test::ReadMcapTopic(mcap, "/odom");
  std::vector<Sample> faulty = ReadStream(dir_.File("faulty.csv"), 0.0);
  faulty.erase(faulty.begin(), std::find_if(faulty.begin(), faulty.end(),
                                            [](const Sample& s) { return s.t_s >= 5.0; }));
  const lt::CsvTable faulty_table = lt::ReadCsvTable(dir_.File("faulty.csv"));
  double first_label_s = NAN;
  for (const auto& row : faulty_table.rows) {
    if (row[faulty_table.Column("label")] == 1.0) {
      first_label_s = row[faulty_table.Column("t")];
      break;
    }
  }
  ASSERT_FALSE(std::isnan(first_label_s));
  std::string lines;
  std::string turtle_frame;
  for (const auto& m : odom) {
    nav_msgs_msg_dds__Odometry_ o;
    std::memset(&o, 0, sizeof(o));
    ASSERT_TRUE(DecodeCdr(m.data, nav_msgs_msg_dds__Odometry__desc, "odom", &o).ok());
    turtle_frame = o.child_frame_id;
    lines += "turtlebot," + Num(o.header.stamp.sec + o.header.stamp.nanosec * 1e-9) +
             "," + Num(o.twist.twist.linear.x) + "," +
             Num(o.twist.twist.linear.y) + "," +
             Num(o.twist.twist.linear.z) + "\n";
    FreeSample(nav_msgs_msg_dds__Odometry__desc, &o);
  }
  for (const Sample& s : faulty) {
    lines += "drone," + Num(Stamped(s.t_s)) + "," + Num(s.v[0]) + "," +
             Num(s.v[1]) + "," + Num(s.v[2]) + "\n";
  }
  std::printf("ros2 node: %zu /odom messages, child_frame_id '%s'\n", odom.size(),
              turtle_frame.c_str());
  lt::WriteText(dir_.File("lines.txt"), lines);
  const lt::CommandResult serve =
      lt::RunCommand(std::string("'") + LOSTPLOT_EXE + "' serve --config " +
                     dir_.File("service.yaml") + " < " + dir_.File("lines.txt"));
  ASSERT_EQ(serve.exit_code, 0) << serve.err;
  const auto serve_drone = ServeDecisions(serve.out, "drone");
  const auto serve_turtle = ServeDecisions(serve.out, "turtlebot");
  ASSERT_GT(serve_drone.size(), 200u) << serve.out.substr(0, 3000);
  ASSERT_GT(serve_turtle.size(), 10u);
  const lt::CommandResult eval = lt::RunLostplot("evaluate -q " + dir_.File("faulty.csv") +
                                                 " --config " + dir_.File("drone.yaml") +
                                                 " --json " + dir_.File("eval.json"));
  ASSERT_EQ(eval.exit_code, 0) << eval.err;
  const std::string eval_json = lt::ReadText(dir_.File("eval.json"));
  const std::size_t p90 = eval_json.find("\"p90_latency_s\":");
  ASSERT_NE(p90, std::string::npos);
  const double p90_latency_s = std::stod(eval_json.substr(p90 + 16));

  // WHEN the node runs (the drone's topic remapped, its frame checked) and
  // the peer replays both at 4x real time.
  Peer peer(domain_);
  NodeProcess node({"--config", dir_.File("service.yaml"), "--input",
                    "turtlebot:/odom:odometry:" + turtle_frame,
                    "--input", "drone:drone/odom:odometry:base_link", "-r",
                    "drone/odom:=/sim/odom", "--odometry-depth", "1000"},
                   dir_.File("node.log"));
  const dds_entity_t turtle_writer = peer.OdometryWriter("rt/odom");
  const dds_entity_t drone_writer = peer.OdometryWriter("rt/sim/odom");
  ASSERT_TRUE(peer.WaitDiagnosticsMatched());
  // Discovery is over when the node has taken a sample from each writer
  // (DDS drops what a reader gets before it knows the writer): prime with
  // samples in a wrong frame, which the node counts and drops.
  auto prime = [&peer](dds_entity_t writer, const std::string& name) {
    for (int k = 0; k < 100; ++k) {
      Write(writer, {1.0 + k, {0.0, 0.0, 0.0}}, "priming");
      if (peer.WaitFor([&name](const Snapshot& s) {
            return s.count(name) && s.at(name).Value("wrong_frame_samples") >= 1.0;
          }, 0.5)) {
        return true;
      }
    }
    return false;
  };
  ASSERT_TRUE(prime(turtle_writer, "turtlebot"));
  ASSERT_TRUE(prime(drone_writer, "drone"));
  ASSERT_TRUE(peer.WaitQuiet([](const Snapshot& s) {
    return s.count("drone") ? s.at("drone").Value("wrong_frame_samples") : NAN;
  }, 1.2));
  const double wrong_frame_base = peer.snapshots().back().at("drone").Value("wrong_frame_samples");
  {
    // Merge both by their own clocks, from their first samples.
    struct Event { double at_s; int which; std::size_t i; };
    std::vector<Event> events;
    nav_msgs_msg_dds__Odometry_ o;
    std::memset(&o, 0, sizeof(o));
    double t0 = NAN;
    for (std::size_t i = 0; i < odom.size(); ++i) {
      ASSERT_TRUE(DecodeCdr(odom[i].data, nav_msgs_msg_dds__Odometry__desc, "odom", &o).ok());
      const double t = o.header.stamp.sec + o.header.stamp.nanosec * 1e-9;
      if (std::isnan(t0)) t0 = t;
      events.push_back({(t - t0) / 4.0, 0, i});
    }
    FreeSample(nav_msgs_msg_dds__Odometry__desc, &o);
    for (std::size_t i = 0; i < faulty.size(); ++i) {
      events.push_back({(faulty[i].t_s - faulty[0].t_s) / 4.0, 1, i});
    }
    std::stable_sort(events.begin(), events.end(),
                     [](const Event& a, const Event& b) { return a.at_s < b.at_s; });
    const auto start = Clock::now();
    for (const Event& e : events) {
      std::this_thread::sleep_until(start + std::chrono::microseconds(static_cast<long long>(e.at_s * 1e6)));
      if (e.which == 0) {
        std::memset(&o, 0, sizeof(o));
        ASSERT_TRUE(DecodeCdr(odom[e.i].data, nav_msgs_msg_dds__Odometry__desc, "odom", &o).ok());
        dds_write(turtle_writer, &o);
        FreeSample(nav_msgs_msg_dds__Odometry__desc, &o);
      } else {
        Write(drone_writer, faulty[e.i], "base_link");
      }
    }
  }
  // Bad samples: a NaN (an invalid decision), a time going back
  // (rejected), a wrong frame (dropped).
  const Sample last = faulty.back();
  Write(drone_writer, {last.t_s + 0.005, {NAN, 0.0, 0.0}}, "base_link");
  Write(drone_writer, {last.t_s - 1.0, {0.0, 0.0, 0.0}}, "base_link");
  Write(drone_writer, {last.t_s + 0.010, {0.0, 0.0, 0.0}}, "map");
  ASSERT_TRUE(peer.WaitFor(
      [wrong_frame_base](const Snapshot& s) {
        return s.count("drone") &&
               s.at("drone").Value("wrong_frame_samples") == wrong_frame_base + 1.0 &&
               s.at("drone").Value("rejected_samples") == 1.0 &&
               s.at("drone").Value("invalid_samples") == 1.0;
      },
      10.0));

  // THEN the drone's and the turtlebot's decisions are serve's, one by one.
  const std::vector<Snapshot> snapshots = peer.snapshots();
  auto decisions = [&](const std::string& name) {
    std::vector<std::pair<double, int>> out;
    for (const Snapshot& s : snapshots) {
      if (!s.count(name)) continue;
      const double t = s.at(name).Value("t_end_s");
      if (std::isnan(t) || (!out.empty() && out.back().first == t)) continue;
      if (s.at(name).values.at("decision") == "invalid") continue;  // the NaN above
      out.emplace_back(t, s.at(name).level);
    }
    return out;
  };
  for (const auto& [name, reference] : {std::make_pair(std::string("drone"), serve_drone),
                                        std::make_pair(std::string("turtlebot"), serve_turtle)}) {
    const auto got = decisions(name);
    ASSERT_EQ(got.size(), reference.size()) << name;
    for (std::size_t i = 0; i < got.size(); ++i) {
      EXPECT_NEAR(got[i].first, reference[i].first, 1e-6) << name << " " << i;
      EXPECT_EQ(got[i].second == 2, reference[i].second == "degraded") << name << " " << i;
    }
  }
  // OK, then ERROR not before the fault's onset (15 s) and within
  // evaluate's latency (plus the hysteresis' two more windows) of the first
  // faulty label, then OK again.
  const auto drone = decisions("drone");
  double first_error_s = NAN, ok_after_s = NAN;
  for (const auto& [t, level] : drone) {
    if (std::isnan(first_error_s) && level == 2) first_error_s = t;
    if (!std::isnan(first_error_s) && std::isnan(ok_after_s) && level == 0) ok_after_s = t;
  }
  EXPECT_EQ(drone.front().second, 0);
  ASSERT_FALSE(std::isnan(first_error_s));
  EXPECT_GE(first_error_s, 15.0);
  EXPECT_LE(first_error_s, first_label_s + p90_latency_s + 0.2 + 1e-6)
      << "first label " << first_label_s << ", evaluate p90 latency " << p90_latency_s;
  EXPECT_FALSE(std::isnan(ok_after_s));
  std::printf("ros2 node: ERROR at t = %.2f s (fault from 15 s, first faulty label %.2f s, "
              "evaluate p90 latency %.2f s), OK again at t = %.2f s\n",
              first_error_s, first_label_s, p90_latency_s, ok_after_s);

  // WHEN the drone learns a healthy flight through the services and commits.
  std::string message;
  EXPECT_TRUE(peer.Call("/lostplot/drone/learn_healthy", true, true, &message)) << message;
  const std::vector<Sample> healthy = ReadStream(dir_.File("healthy.csv"), 1000.0);
  {
    const auto start = Clock::now();
    for (std::size_t i = 0; i < healthy.size(); ++i) {
      std::this_thread::sleep_until(
          start + std::chrono::microseconds(static_cast<long long>((healthy[i].t_s - healthy[0].t_s) / 4.0 * 1e6)));
      Write(drone_writer, healthy[i], "base_link");
    }
  }
  // Every sample taken and learned before learning stops.
  ASSERT_TRUE(peer.WaitQuiet([](const Snapshot& s) {
    return s.count("drone") ? std::make_pair(s.at("drone").Value("samples"),
                                             s.at("drone").Value("learned_windows"))
                            : std::make_pair(-1.0, -1.0);
  }, 1.2));
  EXPECT_TRUE(peer.Call("/lostplot/learn_healthy", true, false, &message)) << message;
  EXPECT_TRUE(peer.Call("/lostplot/drone/commit", false, false, &message)) << message;
  EXPECT_NE(message.find("drone.learned.yaml"), std::string::npos) << message;
  // THEN the learned config's threshold is within the stated bound
  // (1.16 %) of calibrate's on the same flight, and it reloads.
  // The same windows in every speed bin and the same cut-offs, too.
  ASSERT_TRUE(lt::FileExists(dir_.File("drone.learned.yaml")));
  DetectorConfig learned_config, exact_config;
  ASSERT_TRUE(LoadDetectorConfig(dir_.File("drone.learned.yaml"), &learned_config).ok());
  ASSERT_TRUE(LoadDetectorConfig(dir_.File("drone.yaml"), &exact_config).ok());
  ASSERT_EQ(learned_config.bins.size(), exact_config.bins.size());
  int same_cutoffs = 0;
  for (std::size_t b = 0; b < exact_config.bins.size(); ++b) {
    EXPECT_EQ(learned_config.bins[b].healthy_windows, exact_config.bins[b].healthy_windows) << b;
    same_cutoffs += learned_config.bins[b].cutoff_hz == exact_config.bins[b].cutoff_hz;
  }
  EXPECT_EQ(same_cutoffs, static_cast<int>(exact_config.bins.size()));
  const double learned = learned_config.threshold_m2_s2, exact = exact_config.threshold_m2_s2;
  EXPECT_NEAR(learned / exact, 1.0, std::pow(10.0, 0.005) - 1.0) << learned << " vs " << exact;
  std::printf("ros2 node: learned threshold %.6g, calibrate %.6g (ratio %.5f), %d of %zu "
              "cut-offs equal\n", learned, exact, learned / exact, same_cutoffs,
              exact_config.bins.size());
  EXPECT_TRUE(peer.Call("/lostplot/reload", false, false, &message)) << message;
  EXPECT_NE(message.find("drone.learned.yaml"), std::string::npos) << message;
  // Silence makes both stale; the node ends cleanly on SIGTERM.
  EXPECT_TRUE(peer.WaitFor(
      [](const Snapshot& s) {
        return s.count("drone") && s.at("drone").level == 3 && s.at("turtlebot").level == 3;
      },
      10.0));
  EXPECT_EQ(node.Stop(), 0) << lt::ReadText(dir_.File("node.log"));
}

// The IMU channel on ROS 2: a simulated faulty flight with the IMU the EKF
// took, its attitude as the odometry's orientation and its IMU as
// sensor_msgs/Imu at twice the odometry's rate (each interval's mean held
// over its two halves), on topics of their own. GIVEN a config with the imu
// block and serve's decisions on the same samples as lines in time order,
// WHEN the node takes /drone/odom and /drone/imu (--imu), THEN every
// decision is serve's: the same windows, flagged (WARN) on the same ones;
// and the diagnostics say the channel is on. Without --imu it is off.
TEST_F(Ros2NodeTest, ImuTopicGivesServesBlackBoxDecisions) {
  const std::string src = LOSTPLOT_SOURCE_DIR;
  for (const char* run : {"h", "f"}) {
    const bool faulty = run[0] == 'f';
    ASSERT_EQ(lt::RunLostplot("simulate -q --scenario " + src + "/configs/sim/figure8.yaml --seed " +
                              (faulty ? "3" : "1") + " --duration 30 --rate 100 --imu-columns " +
                              (faulty ? "--fault " + src + "/configs/faults/noise_inflation.yaml " : "") +
                              "-o " + dir_.File(std::string(run) + ".csv")).exit_code, 0);
  }
  ASSERT_EQ(lt::RunLostplot("calibrate -q " + dir_.File("h.csv") + " --name drone -o " +
                            dir_.File("imu.yaml")).exit_code, 0);
  DetectorConfig imu_config;
  ASSERT_TRUE(LoadDetectorConfig(dir_.File("imu.yaml"), &imu_config).ok());
  ASSERT_TRUE(imu_config.has_imu());
  // Never degraded: each decision's level is its flag (WARN flagged).
  lt::WriteText(dir_.File("service.yaml"),
                "schema_version: 1\ninput: {on_full: block}\nestimators:\n"
                "  - name: drone\n    config: imu.yaml\n"
                "    hysteresis: {degrade_after: 10000, recover_after: 1}\n");
  VelocityStream f;
  ASSERT_TRUE(ReadStreamCsv(dir_.File("f.csv"), &f).ok());
  const std::vector<double>* c[10];
  const char* names[10] = {"qw", "qx", "qy", "qz", "ax", "ay", "az", "wx", "wy", "wz"};
  for (int k = 0; k < 10; ++k) {
    c[k] = f.FindExtra(names[k]);
    ASSERT_NE(c[k], nullptr) << names[k];
  }
  // The samples, 1000 s later (ROS stamps are not zero), as the node reads
  // the stamps back; IMU k of row i at the interval's middle and its end.
  struct Imu { double t_s; std::size_t row; };
  std::vector<Imu> imu;
  std::vector<double> t(f.size());
  for (std::size_t i = 0; i < f.size(); ++i) {
    t[i] = Stamped(f.t_s[i] + 1000.0);
    if (i > 0) imu.push_back({Stamped((f.t_s[i - 1] + f.t_s[i]) / 2.0 + 1000.0), i});
    imu.push_back({t[i], i});
  }
  // serve's lines: each velocity after the IMU up to its stamp and its attitude.
  std::string lines;
  std::size_t k = 0;
  for (std::size_t i = 0; i < f.size(); ++i) {
    for (; k < imu.size() && imu[k].t_s <= t[i]; ++k) {
      const std::size_t r = imu[k].row;
      lines += "drone,imu," + Num(imu[k].t_s);
      for (int j = 4; j < 10; ++j) lines += "," + Num((*c[j])[r]);
      lines += "\n";
    }
    lines += "drone,att," + Num(t[i]);
    for (int j = 0; j < 4; ++j) lines += "," + Num((*c[j])[i]);
    lines += "\ndrone," + Num(t[i]) + "," + Num(f.vx_mps[i]) + "," + Num(f.vy_mps[i]) + "," +
             Num(f.vz_mps[i]) + "\n";
  }
  lt::WriteText(dir_.File("lines.txt"), lines);
  const lt::CommandResult serve =
      lt::RunCommand(std::string("'") + LOSTPLOT_EXE + "' serve --config " +
                     dir_.File("service.yaml") + " < " + dir_.File("lines.txt"));
  ASSERT_EQ(serve.exit_code, 0) << serve.err;
  std::vector<std::pair<double, bool>> reference;
  {
    std::istringstream in(serve.out);
    std::string line;
    while (std::getline(in, line)) {
      if (line.find("\"type\":\"decision\"") == std::string::npos) continue;
      const std::size_t at = line.find("\"t\":") + 4;
      reference.emplace_back(std::stod(line.substr(at)),
                             line.find("\"flagged\":true") != std::string::npos);
    }
  }
  int reference_flagged = 0;
  for (const auto& r : reference) reference_flagged += r.second;
  ASSERT_GT(reference.size(), 200u);
  ASSERT_GT(reference_flagged, 5);

  Peer peer(domain_);
  NodeProcess node({"--config", dir_.File("service.yaml"), "--input",
                    "drone:/drone/odom:odometry:base_link", "--imu", "drone:/drone/imu",
                    "--odometry-depth", "1000", "--imu-depth", "2000"},
                   dir_.File("node.log"));
  const dds_entity_t odom_writer = peer.OdometryWriter("rt/drone/odom");
  const dds_entity_t imu_writer = peer.OdometryWriter("rt/drone/imu", sensor_msgs_msg_dds__Imu__desc);
  ASSERT_TRUE(peer.WaitDiagnosticsMatched());
  auto write_imu = [&](std::size_t k) {
    sensor_msgs_msg_dds__Imu_ m;
    std::memset(&m, 0, sizeof(m));
    m.header.stamp = StampOf(imu[k].t_s);
    char frame[] = "base_link";
    m.header.frame_id = frame;
    m.orientation.w = 1.0;
    const std::size_t r = imu[k].row;
    m.linear_acceleration = {(*c[4])[r], (*c[5])[r], (*c[6])[r]};
    m.angular_velocity = {(*c[7])[r], (*c[8])[r], (*c[9])[r]};
    dds_write(imu_writer, &m);
  };
  auto write_odom = [&](std::size_t i, const char* frame) {
    nav_msgs_msg_dds__Odometry_ m;
    std::memset(&m, 0, sizeof(m));
    m.header.stamp = StampOf(t[i]);
    char odom[] = "odom";
    m.header.frame_id = odom;
    m.child_frame_id = const_cast<char*>(frame);
    m.pose.pose.orientation = {(*c[1])[i], (*c[2])[i], (*c[3])[i], (*c[0])[i]};
    m.twist.twist.linear = {f.vx_mps[i], f.vy_mps[i], f.vz_mps[i]};
    dds_write(odom_writer, &m);
  };
  // Discovery: odometry in a wrong frame (dropped), and the first IMU
  // sample again and again (the copies after the first are out of order:
  // dropped by the service) until the node has seen each.
  bool primed = false;
  for (int n = 0; n < 100 && !primed; ++n) {
    write_odom(0, "priming");
    write_imu(0);
    primed = peer.WaitFor([](const Snapshot& s) {
      return s.count("drone") && s.at("drone").Value("wrong_frame_samples") >= 1.0 &&
             s.at("drone").Value("imu_samples") >= 1.0;
    }, 0.5);
  }
  ASSERT_TRUE(primed);
  EXPECT_EQ(peer.snapshots().back().at("drone").values.at("imu_channel"), "on");
  {
    // At 4x real time, each odometry after its IMU (as a robot publishes).
    const auto start = Clock::now();
    std::size_t k = 1;
    for (std::size_t i = 0; i < f.size(); ++i) {
      std::this_thread::sleep_until(
          start + std::chrono::microseconds(static_cast<long long>((t[i] - t[0]) / 4.0 * 1e6)));
      for (; k < imu.size() && imu[k].t_s <= t[i]; ++k) write_imu(k);
      write_odom(i, "base_link");
    }
  }
  const double last_t_end = reference.back().first;
  ASSERT_TRUE(peer.WaitFor([last_t_end](const Snapshot& s) {
    return s.count("drone") && std::fabs(s.at("drone").Value("t_end_s") - last_t_end) < 1e-6;
  }, 20.0)) << lt::ReadText(dir_.File("node.log"));
  std::vector<std::pair<double, bool>> got;
  for (const Snapshot& s : peer.snapshots()) {
    if (!s.count("drone")) continue;
    const double t_end = s.at("drone").Value("t_end_s");
    if (std::isnan(t_end) || (!got.empty() && got.back().first == t_end)) continue;
    got.emplace_back(t_end, s.at("drone").level == 1);
  }
  ASSERT_EQ(got.size(), reference.size()) << lt::ReadText(dir_.File("node.log"));
  int same = 0;
  for (std::size_t i = 0; i < got.size(); ++i) {
    EXPECT_NEAR(got[i].first, reference[i].first, 1e-6) << i;
    EXPECT_EQ(got[i].second, reference[i].second) << i << " at t_end " << reference[i].first;
    same += got[i].second == reference[i].second;
  }
  std::printf("ros2 node, IMU channel: %zu decisions, %d flagged by serve, %d of them the same "
              "in the node\n", got.size(), reference_flagged, same);
  EXPECT_NE(lt::ReadText(dir_.File("node.log")).find("drone: IMU channel on (/drone/imu"),
            std::string::npos);
  node.Stop();

  // Without --imu the channel is off, though the config has the block.
  NodeProcess plain({"--config", dir_.File("service.yaml"), "--duration", "60"},
                    dir_.File("plain.log"));
  ASSERT_TRUE(peer.WaitFor([](const Snapshot& s) {
    return s.count("drone") && s.at("drone").values.count("imu_channel") &&
           s.at("drone").values.at("imu_channel") == "off";
  }, 20.0));
}

// The IMU path's warnings, as the ROS 1 node's. GIVEN a config with the imu
// block, WHEN the IMU comes in frame imu_link while the odometry's child
// frame is base_link, THEN the node warns once, naming both frames, and
// still uses the IMU (the service never says the IMU is missing). WHEN
// then 400 odometry samples come in a burst with no IMU to cover them
// (each waits up to 0.25 s for it), more than the IMU order was sized for
// (ImuSync::SampleCapacityFor(100 Hz, 0.25 s) = 114), THEN the node says
// that its queues grew, and every sample is kept.
TEST_F(Ros2NodeTest, ImuInAnotherFrameIsSaidOnceAndUsedAndAGrownQueueIsSaid) {
  const std::string src = LOSTPLOT_SOURCE_DIR;
  ASSERT_EQ(lt::RunLostplot("simulate -q --scenario " + src + "/configs/sim/figure8.yaml "
                            "--seed 1 --duration 30 --rate 100 --imu-columns -o " +
                            dir_.File("h.csv")).exit_code, 0);
  ASSERT_EQ(lt::RunLostplot("calibrate -q " + dir_.File("h.csv") + " --name drone -o " +
                            dir_.File("imu.yaml")).exit_code, 0);
  lt::WriteText(dir_.File("service.yaml"),
                "schema_version: 1\ninput: {on_full: block}\nestimators:\n"
                "  - name: drone\n    config: imu.yaml\n");
  VelocityStream h;
  ASSERT_TRUE(ReadStreamCsv(dir_.File("h.csv"), &h).ok());
  const std::vector<double>* c[10];
  const char* names[10] = {"qw", "qx", "qy", "qz", "ax", "ay", "az", "wx", "wy", "wz"};
  for (int k = 0; k < 10; ++k) {
    c[k] = h.FindExtra(names[k]);
    ASSERT_NE(c[k], nullptr) << names[k];
  }
  Peer peer(domain_);
  NodeProcess node({"--config", dir_.File("service.yaml"), "--input",
                    "drone:/drone/odom:odometry:base_link", "--imu", "drone:/drone/imu",
                    "--odometry-depth", "1000", "--imu-depth", "2000"},
                   dir_.File("node.log"));
  const dds_entity_t odom_writer = peer.OdometryWriter("rt/drone/odom");
  const dds_entity_t imu_writer = peer.OdometryWriter("rt/drone/imu", sensor_msgs_msg_dds__Imu__desc);
  ASSERT_TRUE(peer.WaitDiagnosticsMatched());
  // Row i's IMU (in imu_link), and its odometry `later_s` later in `frame`.
  auto write_imu = [&](std::size_t i) {
    sensor_msgs_msg_dds__Imu_ m;
    std::memset(&m, 0, sizeof(m));
    m.header.stamp = StampOf(h.t_s[i] + 1000.0);
    char frame[] = "imu_link";
    m.header.frame_id = frame;
    m.orientation.w = 1.0;
    m.linear_acceleration = {(*c[4])[i], (*c[5])[i], (*c[6])[i]};
    m.angular_velocity = {(*c[7])[i], (*c[8])[i], (*c[9])[i]};
    dds_write(imu_writer, &m);
  };
  auto write_odom = [&](std::size_t i, const char* frame, double later_s) {
    nav_msgs_msg_dds__Odometry_ m;
    std::memset(&m, 0, sizeof(m));
    m.header.stamp = StampOf(h.t_s[i] + 1000.0 + later_s);
    char odom[] = "odom";
    m.header.frame_id = odom;
    m.child_frame_id = const_cast<char*>(frame);
    m.pose.pose.orientation = {(*c[1])[i], (*c[2])[i], (*c[3])[i], (*c[0])[i]};
    m.twist.twist.linear = {h.vx_mps[i], h.vy_mps[i], h.vz_mps[i]};
    dds_write(odom_writer, &m);
  };
  // Discovery: odometry in a wrong frame (dropped) and the first IMU sample
  // (its copies out of order, dropped) until the node has seen each.
  bool primed = false;
  for (int n = 0; n < 100 && !primed; ++n) {
    write_odom(0, "priming", 0.0);
    write_imu(0);
    primed = peer.WaitFor([](const Snapshot& s) {
      return s.count("drone") && s.at("drone").Value("wrong_frame_samples") >= 1.0 &&
             s.at("drone").Value("imu_samples") >= 1.0;
    }, 0.5);
  }
  ASSERT_TRUE(primed);
  // WHEN 12 s of the flight come at 4x real time, each odometry after its IMU.
  std::size_t rows = 0;
  while (rows < h.size() && h.t_s[rows] < h.t_s[0] + 12.0) ++rows;
  {
    const auto start = Clock::now();
    for (std::size_t i = 0; i < rows; ++i) {
      std::this_thread::sleep_until(start + std::chrono::microseconds(static_cast<long long>(
                                                (h.t_s[i] - h.t_s[0]) / 4.0 * 1e6)));
      if (i > 0) write_imu(i);
      write_odom(i, "base_link", 0.0);
    }
  }
  const double last_s = Stamped(h.t_s[rows - 1] + 1000.0);
  ASSERT_TRUE(peer.WaitFor([last_s](const Snapshot& s) {
    return s.count("drone") && s.at("drone").Value("t_end_s") >= last_s - 0.2;
  }, 20.0)) << lt::ReadText(dir_.File("node.log"));
  // THEN one warning naming both frames, and the IMU covered every sample.
  std::string log = lt::ReadText(dir_.File("node.log"));
  const std::string warning =
      "drone: IMU /drone/imu is in frame 'imu_link', the odometry's body frame "
      "(child_frame_id) is 'base_link'";
  const std::size_t first = log.find(warning);
  ASSERT_NE(first, std::string::npos) << log;
  EXPECT_EQ(log.find(warning, first + 1), std::string::npos) << "said twice:\n" << log;
  EXPECT_EQ(log.find("the IMU channel restarts"), std::string::npos) << log;
  EXPECT_EQ(log.find("queues now hold"), std::string::npos) << log;
  EXPECT_EQ(peer.snapshots().back().at("drone").values.at("imu_channel"), "on");
  auto samples = [](const Snapshot& s) {
    return s.count("drone") ? s.at("drone").Value("samples") : -1.0;
  };
  ASSERT_TRUE(peer.WaitQuiet(samples, 1.2));
  const double before = samples(peer.snapshots().back());

  // WHEN 400 odometry samples come within 0.2 s, 100 s later, with no IMU.
  const int burst = 400;
  for (int k = 0; k < burst; ++k) {
    write_odom(static_cast<std::size_t>(k), "base_link", 100.0 + h.t_s[rows] - h.t_s[0]);
    std::this_thread::sleep_for(std::chrono::microseconds(500));
  }
  // THEN the node says its queues grew, and keeps (counts, never rejects) each.
  const bool all = peer.WaitFor([before, burst](const Snapshot& s) {
    return s.count("drone") && s.at("drone").Value("samples") == before + burst &&
           s.at("drone").Value("rejected_samples") == 0.0;
  }, 20.0);
  log = lt::ReadText(dir_.File("node.log"));
  EXPECT_TRUE(all) << "samples " << peer.snapshots().back().at("drone").Value("samples")
                   << " of " << before << " + " << burst << ", rejected "
                   << peer.snapshots().back().at("drone").Value("rejected_samples") << "\n"
                   << log;
  const std::string grown =
      "drone: more odometry or IMU samples waited for each other than the IMU order was sized "
      "for (the config's rate, a 0.25 s hold, 4096 IMU samples): they are all kept, the queues "
      "now hold ";
  const std::size_t at = log.find(grown);
  ASSERT_NE(at, std::string::npos) << log;
  EXPECT_GT(std::stoi(log.substr(at + grown.size())), 114) << log.substr(at);
  EXPECT_EQ(node.Stop(), 0) << log;
}

// Three estimators at 200 Hz in real time with the default sensor-data QoS
// (best effort, keep last 50): nothing is lost; the node's endpoints carry ROS 2's names,
// types and QoS.
TEST_F(Ros2NodeTest, NothingLostAt200HzForThreeEstimatorsAndRos2Qos) {
  lt::WriteText(dir_.File("service.yaml"),
                "schema_version: 1\nestimators:\n"
                "  - {name: a, config: drone.yaml}\n  - {name: b, config: drone.yaml}\n"
                "  - {name: c, config: drone.yaml}\n");
  Peer peer(domain_);
  // c sends geometry_msgs/TwistStamped.
  NodeProcess node({"--config", dir_.File("service.yaml"), "--namespace", "/robot", "--input",
                    "c:c/twist:twist_stamped:base_link"},
                   dir_.File("node.log"));
  std::vector<dds_entity_t> writers;
  for (const char* name : {"a", "b"}) {
    writers.push_back(peer.OdometryWriter(std::string("rt/robot/") + name + "/odom"));
  }
  writers.push_back(
      peer.OdometryWriter("rt/robot/c/twist", geometry_msgs_msg_dds__TwistStamped__desc));
  auto write = [&writers](std::size_t w, const Sample& s) {
    if (w < 2) {
      Write(writers[w], s, "base_link");
    } else {
      WriteTwist(writers[w], s, "base_link");
    }
  };
  // The node's endpoints as DDS discovery shows them, once all are there
  // (the peer has no subscription to odom and publishes no diagnostics).
  std::map<std::string, Peer::Endpoint> endpoints = peer.DiscoveredEndpoints(
      {"sub rt/robot/a/odom", "sub rt/robot/c/twist", "pub rt/diagnostics",
       "sub rq/robot/lostplot/learn_healthyRequest", "sub rq/robot/lostplot/b/commitRequest",
       "sub rq/robot/lostplot/c/reloadRequest", "pub rr/robot/lostplot/commitReply"});
  ASSERT_TRUE(endpoints.count("sub rt/robot/a/odom"));
  EXPECT_EQ(endpoints["sub rt/robot/a/odom"].type, "nav_msgs::msg::dds_::Odometry_");
  EXPECT_EQ(endpoints["sub rt/robot/a/odom"].reliability, DDS_RELIABILITY_BEST_EFFORT);
  EXPECT_EQ(endpoints["sub rt/robot/a/odom"].depth, 50);
  ASSERT_TRUE(endpoints.count("sub rt/robot/c/twist"));
  EXPECT_EQ(endpoints["sub rt/robot/c/twist"].type, "geometry_msgs::msg::dds_::TwistStamped_");
  ASSERT_TRUE(endpoints.count("pub rt/diagnostics"));
  EXPECT_EQ(endpoints["pub rt/diagnostics"].type, "diagnostic_msgs::msg::dds_::DiagnosticArray_");
  EXPECT_EQ(endpoints["pub rt/diagnostics"].reliability, DDS_RELIABILITY_RELIABLE);
  for (const char* rq : {"sub rq/robot/lostplot/learn_healthyRequest",
                         "sub rq/robot/lostplot/b/commitRequest", "sub rq/robot/lostplot/c/reloadRequest"}) {
    ASSERT_TRUE(endpoints.count(rq)) << rq;
    EXPECT_EQ(endpoints[rq].reliability, DDS_RELIABILITY_RELIABLE) << rq;
  }
  EXPECT_EQ(endpoints["sub rq/robot/lostplot/learn_healthyRequest"].type,
            "std_srvs::srv::dds_::SetBool_Request_");
  ASSERT_TRUE(endpoints.count("pub rr/robot/lostplot/commitReply"));
  EXPECT_EQ(endpoints["pub rr/robot/lostplot/commitReply"].type,
            "std_srvs::srv::dds_::Trigger_Response_");

  // Discovery is over when the node has taken a sample from every writer
  // (DDS drops what a reader gets before it knows the writer): prime with
  // samples before the flight, then read the counts once they stay still.
  const std::vector<Sample> healthy = ReadStream(dir_.File("healthy.csv"), 0.0);
  auto seen_all = [](const Snapshot& s) {
    for (const char* e : {"a", "b", "c"}) {
      if (!s.count(e) || !(s.at(e).Value("samples") >= 1.0)) return false;
    }
    return true;
  };
  double t_prime_s = healthy[0].t_s - 100.0;
  bool primed = false;
  for (int k = 0; k < 100 && !primed; ++k) {
    for (std::size_t w = 0; w < writers.size(); ++w) write(w, {t_prime_s, {0.0, 0.0, 0.0}});
    t_prime_s += 0.005;
    primed = peer.WaitFor(seen_all, 0.5);
  }
  ASSERT_TRUE(primed);
  ASSERT_TRUE(peer.WaitQuiet([](const Snapshot& s) {
    std::vector<double> samples;
    for (const char* e : {"a", "b", "c"}) {
      samples.push_back(s.count(e) ? s.at(e).Value("samples") : -1.0);
    }
    return samples;
  }, 1.2));
  std::map<std::string, double> base;
  for (const char* e : {"a", "b", "c"}) base[e] = peer.snapshots().back().at(e).Value("samples");

  // WHEN 10 s of the healthy flight go to each estimator at 200 Hz.
  const std::size_t n = 2000;
  ASSERT_GE(healthy.size(), n);
  const auto start = Clock::now();
  for (std::size_t i = 0; i < n; ++i) {
    std::this_thread::sleep_until(start + std::chrono::microseconds(5000 * i));
    for (std::size_t w = 0; w < writers.size(); ++w) write(w, healthy[i]);
  }
  // THEN every sample arrived, none was rejected.
  const bool all = peer.WaitFor(
      [n, &base](const Snapshot& s) {
        for (const char* e : {"a", "b", "c"}) {
          if (!s.count(e) || s.at(e).Value("samples") != base.at(e) + static_cast<double>(n)) {
            return false;
          }
        }
        return true;
      },
      10.0);
  const std::vector<Snapshot> snapshots = peer.snapshots();
  ASSERT_FALSE(snapshots.empty());
  for (const char* e : {"a", "b", "c"}) {
    ASSERT_TRUE(snapshots.back().count(e));
    EXPECT_EQ(snapshots.back().at(e).Value("samples") - base[e], static_cast<double>(n)) << e;
    EXPECT_EQ(snapshots.back().at(e).Value("rejected_samples"), 0.0) << e;
  }
  EXPECT_TRUE(all);
  EXPECT_EQ(node.Stop(), 0) << lt::ReadText(dir_.File("node.log"));
}

// Bad command lines and configs give the documented exit codes; inspect
// reports the node.
TEST_F(Ros2NodeTest, BadArgumentsGiveExitCodes) {
  const std::string exe = LOSTPLOT_ROS2_EXE;
  lt::WriteText(dir_.File("service.yaml"),
                "schema_version: 1\nestimators:\n  - {name: a, config: drone.yaml}\n");
  EXPECT_EQ(lt::RunCommand(exe + " --config " + dir_.File("service.yaml") + " --input a").exit_code, 2);
  EXPECT_EQ(lt::RunCommand(exe + " --config " + dir_.File("service.yaml") + " --input x:/odom").exit_code, 2);
  EXPECT_EQ(lt::RunCommand(exe + " --config " + dir_.File("service.yaml") + " --domain-id 300").exit_code, 2);
  // --imu: not NAME:TOPIC, an unknown estimator, an input without orientation.
  EXPECT_EQ(lt::RunCommand(exe + " --config " + dir_.File("service.yaml") + " --imu a").exit_code, 2);
  EXPECT_EQ(lt::RunCommand(exe + " --config " + dir_.File("service.yaml") + " --imu x:/imu").exit_code, 2);
  const lt::CommandResult twist = lt::RunCommand(exe + " --config " + dir_.File("service.yaml") +
                                                 " --input a:/t:twist_stamped --imu a:/imu");
  EXPECT_EQ(twist.exit_code, 2);
  EXPECT_NE(twist.err.find("its --input must be odometry"), std::string::npos) << twist.err;
  EXPECT_EQ(lt::RunCommand("ROS_DOMAIN_ID=abc " + exe + " --config " + dir_.File("service.yaml")).exit_code, 2);
  const lt::CommandResult missing = lt::RunCommand(exe + " --config " + dir_.File("none.yaml"));
  EXPECT_EQ(missing.exit_code, 4);
  EXPECT_NE(missing.err.find("none.yaml"), std::string::npos) << missing.err;
  // `inspect --features` says the node was built.
  const lt::CommandResult features = lt::RunLostplot("inspect --features");
  EXPECT_EQ(features.exit_code, 0);
  EXPECT_NE(features.out.find("ros2-node: built"), std::string::npos) << features.out;
  // A short run with --duration ends by itself with 0.
  EXPECT_EQ(lt::RunCommand(exe + " --config " + dir_.File("service.yaml") + " --duration 0.5").exit_code, 0);
}

// The pass period keeps a pass to a quarter of a reader's history at the
// fastest arrival rate, within [5, 100] ms.
TEST(Ros2PassPeriod, QuarterOfTheHistoryWithinBounds) {
  EXPECT_DOUBLE_EQ(PassPeriod_s(50, 200.0), 0.0625);   // 12.5 samples a pass
  EXPECT_DOUBLE_EQ(PassPeriod_s(50, 1000.0), 0.0125);  // 12.5 samples a pass
  EXPECT_DOUBLE_EQ(PassPeriod_s(200, 1000.0), 0.05);
  EXPECT_DOUBLE_EQ(PassPeriod_s(50, 100.0), 0.1);      // 125 ms, bounded
  EXPECT_DOUBLE_EQ(PassPeriod_s(1, 1e5), 0.005);       // 2.5 us, bounded
  EXPECT_DOUBLE_EQ(PassPeriod_s(50, 0.0), 0.1);        // nothing arrives
  EXPECT_DOUBLE_EQ(PassPeriod_s(50, std::nan("")), 0.1);
}

// Issue 20: an estimator publishing at 50 Hz for a 200 Hz config is ERROR
// on /diagnostics with a message naming both rates, its decisions
// wrong_rate; back at 200 Hz it is OK again.
TEST_F(Ros2NodeTest, WrongRateIsAnErrorNamingBothRates) {
  lt::WriteText(dir_.File("service.yaml"),
                "schema_version: 1\nestimators:\n  - {name: drone, config: drone.yaml}\n");
  Peer peer(domain_);
  NodeProcess node({"--config", dir_.File("service.yaml"), "--odometry-depth", "1000"},
                   dir_.File("node.log"));
  const dds_entity_t writer = peer.OdometryWriter("rt/drone/odom");
  ASSERT_TRUE(peer.WaitDiagnosticsMatched());
  // Prime until the node has a sample (discovery over), far before the
  // flight so that the gap restarts everything.
  bool primed = false;
  for (int k = 0; k < 100 && !primed; ++k) {
    Write(writer, {-100.0 + 0.005 * k, {0.0, 0.0, 0.0}}, "base_link");
    primed = peer.WaitFor(
        [](const Snapshot& s) { return s.count("drone") && s.at("drone").Value("samples") >= 1.0; },
        0.5);
  }
  ASSERT_TRUE(primed);
  const std::vector<Sample> healthy = ReadStream(dir_.File("healthy.csv"), 0.0);
  // WHEN every fourth sample (50 Hz) of 8 s goes out at 4x real time.
  auto play = [&](double from_s, double to_s, int every) {
    const auto start = Clock::now();
    for (std::size_t i = 0; i < healthy.size(); i += every) {
      if (healthy[i].t_s < from_s || healthy[i].t_s >= to_s) continue;
      std::this_thread::sleep_until(start + std::chrono::microseconds(static_cast<long long>(
                                                (healthy[i].t_s - from_s) / 4.0 * 1e6)));
      Write(writer, healthy[i], "base_link");
    }
  };
  play(0.0, 8.0, 4);
  // THEN ERROR, the message naming both rates, decisions wrong_rate.
  const std::string want = "wrong_rate: sample rate 50 Hz, config's 200 Hz";
  EXPECT_TRUE(peer.WaitFor(
      [&want](const Snapshot& s) {
        return s.count("drone") && s.at("drone").level == 2 && s.at("drone").message == want &&
               s.at("drone").values.at("decision") == "wrong_rate";
      },
      10.0))
      << (peer.snapshots().empty() ? std::string("no diagnostics")
                                   : peer.snapshots().back().at("drone").message)
      << lt::ReadText(dir_.File("node.log"));
  for (const Snapshot& s : peer.snapshots()) {
    if (!s.count("drone")) continue;
    const std::string decision = s.at("drone").values.at("decision");
    EXPECT_TRUE(decision != "ok" && decision != "extrapolated") << decision;  // never scored
  }
  // WHEN the flight goes on at 200 Hz, THEN OK (or a flagged WARN) again.
  const std::size_t before = peer.snapshots().size();
  play(8.0, 20.0, 1);
  ASSERT_TRUE(peer.WaitQuiet([](const Snapshot& s) {
    return s.count("drone") ? s.at("drone").Value("samples") : -1.0;
  }, 1.2));
  const std::vector<Snapshot> after = peer.snapshots();
  int scored_ok = 0;
  for (std::size_t k = before; k < after.size(); ++k) {
    if (!after[k].count("drone")) continue;
    const StatusCopy& st = after[k].at("drone");
    const std::string decision = st.values.at("decision");
    if ((decision == "ok" || decision == "extrapolated") && st.level <= 1 &&
        (st.message == "healthy" || st.message == "flagged window")) {
      ++scored_ok;
    }
  }
  EXPECT_GT(scored_ok, 20) << after.back().at("drone").message;
  EXPECT_NE(lt::ReadText(dir_.File("node.log")).find("sample rate 50 Hz does not match the config's 200 Hz"),
            std::string::npos)
      << lt::ReadText(dir_.File("node.log"));
  EXPECT_EQ(node.Stop(), 0) << lt::ReadText(dir_.File("node.log"));
}

}  // namespace
}  // namespace lostplot::ros2
