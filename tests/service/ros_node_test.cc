// The ROS 1 node end to end: the test starts its own roscore on a free
// loopback port, writes a bag (a healthy part, then an injected fault: from
// `lostplot simulate` when it runs, else a synthetic stream), launches the
// node with its launch file, plays the bag, and checks that /diagnostics
// goes OK -> ERROR within the latency `lostplot evaluate` reports for the
// same stream, and back to OK; then plays the healthy flight at a quarter
// of the config's rate and checks ERROR "wrong_rate" naming both rates. Skips with a message when the node was not
// built (no ROS 1 packages).
#include <gtest/gtest.h>

#include <arpa/inet.h>
#include <netdb.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>
#include <string>
#include <tuple>
#include <vector>

#include "lostplot/detector/detector_config.h"
#include "lostplot/base/number_format.h"
#include "serve_test_util.h"
#include "synthetic_streams.h"
#include "test_util.h"

namespace lostplot::testing {
namespace {

#ifndef LOSTPLOT_ROS_NODE
#define LOSTPLOT_ROS_NODE ""
#define LOSTPLOT_ROS_DIR ""
#endif

int FreeLoopbackPort() {
  const int fd = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in address{};
  address.sin_family = AF_INET;
  address.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  address.sin_port = 0;
  bind(fd, reinterpret_cast<sockaddr*>(&address), sizeof(address));
  socklen_t length = sizeof(address);
  getsockname(fd, reinterpret_cast<sockaddr*>(&address), &length);
  close(fd);
  return ntohs(address.sin_port);
}

// Ends, at destruction, every process whose command line holds `marker`
// (the test's temporary folder, in every ROS process's __log argument):
// roslaunch starts the master, rosout and the node in sessions of their own.
class ProcessSweep {
 public:
  explicit ProcessSweep(std::string marker) : marker_(std::move(marker)) {}
  ~ProcessSweep() {
    for (int signal : {SIGINT, SIGKILL}) {
      for (const std::string& entry : Lines(RunCommand("ls /proc").out)) {
        if (entry.empty() || entry.find_first_not_of("0123456789") != std::string::npos) continue;
        const int pid = std::stoi(entry);
        if (pid == getpid()) continue;
        std::string cmdline = ReadText("/proc/" + entry + "/cmdline");
        std::replace(cmdline.begin(), cmdline.end(), '\0', ' ');
        if (cmdline.find(marker_) != std::string::npos) kill(pid, signal);
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(300));
    }
  }

 private:
  std::string marker_;
};

// True when something listens on 127.0.0.1:port.
bool PortOpen(int port) {
  const int fd = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in address{};
  address.sin_family = AF_INET;
  address.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  address.sin_port = htons(static_cast<uint16_t>(port));
  const bool open = connect(fd, reinterpret_cast<sockaddr*>(&address), sizeof(address)) == 0;
  close(fd);
  return open;
}

// Shifts a stream CSV's times by `offset_s` (ROS stamps must not be zero),
// keeping t,vx,vy,vz,label. Sets the times of the first and the last faulty
// sample (NaN when none).
void ShiftedStream(const std::string& in, const std::string& out, double offset_s,
                   double* first_fault_s = nullptr, double* last_fault_s = nullptr) {
  std::vector<std::string> header;
  std::string text = "t,vx,vy,vz,label\n";
  double first_fault = NAN, last_fault = NAN;
  int ct = -1, cx = -1, cy = -1, cz = -1, cl = -1;
  for (const std::string& line : Lines(ReadText(in))) {
    if (line.empty() || line[0] == '#') continue;
    std::vector<std::string> f;
    std::size_t start = 0;
    while (true) {
      const auto comma = line.find(',', start);
      f.push_back(line.substr(start, comma - start));
      if (comma == std::string::npos) break;
      start = comma + 1;
    }
    if (ct < 0) {
      for (std::size_t i = 0; i < f.size(); ++i) {
        if (f[i] == "t") ct = i;
        if (f[i] == "vx") cx = i;
        if (f[i] == "vy") cy = i;
        if (f[i] == "vz") cz = i;
        if (f[i] == "label") cl = i;
      }
      continue;
    }
    const double t = std::stod(f[ct]) + offset_s;
    AppendNumber(t, &text);
    text += "," + f[cx] + "," + f[cy] + "," + f[cz] + "," + f[cl] + "\n";
    if (std::isnan(first_fault) && f[cl] == "1") first_fault = t;
    if (f[cl] == "1") last_fault = t;
  }
  WriteText(out, text);
  if (first_fault_s) *first_fault_s = first_fault;
  if (last_fault_s) *last_fault_s = last_fault;
}

// Why the ROS tests cannot run here ("" when they can): the node was not
// built, or roslaunch cannot resolve 'localhost' for its own machine (a
// bare system without /etc/hosts).
std::string RosSkipReason() {
  if (std::string(LOSTPLOT_ROS_NODE).empty()) {
    return "the ROS node was not built (ROS 1 packages not found): skipping";
  }
  addrinfo* found = nullptr;
  if (getaddrinfo("localhost", nullptr, nullptr, &found) != 0) {
    return "'localhost' does not resolve here (no /etc/hosts?); roslaunch needs it: skipping";
  }
  freeaddrinfo(found);
  return "";
}

// The environment of every ROS command of a test in `dir`: the master on
// 127.0.0.1:port, logs in `dir`, the node's package folder.
std::string RosEnv(const TempDir& dir, int port) {
  return "env ROS_MASTER_URI=http://127.0.0.1:" + std::to_string(port) +
         " ROS_IP=127.0.0.1 ROS_HOME='" + dir.path() + "' ROS_LOG_DIR='" + dir.File("log") +
         "' ROS_PACKAGE_PATH='" +
         std::string(LOSTPLOT_ROS_NODE).substr(0, std::string(LOSTPLOT_ROS_NODE).rfind("/lostplot/")) +
         "' ";
}

// The IMU tests' healthy flight and its config: simulates dir/h.csv
// (figure8, seed 1, 30 s at 100 Hz with the IMU columns) and calibrates
// dir/est.yaml (estimator "est") on it.
::testing::AssertionResult HealthyImuFlightAndConfig(const TempDir& dir) {
  const std::string source = LOSTPLOT_SOURCE_DIR;
  CommandResult r = RunLostplot("simulate -q --scenario '" + source +
                                "/configs/sim/figure8.yaml' --seed 1 --duration 30 --rate 100 "
                                "--imu-columns -o '" + dir.File("h.csv") + "'");
  if (r.exit_code != 0) return ::testing::AssertionFailure() << "simulate: " << r.err;
  r = RunLostplot("calibrate -q '" + dir.File("h.csv") + "' --name est -o '" +
                  dir.File("est.yaml") + "'");
  if (r.exit_code != 0) return ::testing::AssertionFailure() << "calibrate: " << r.err;
  return ::testing::AssertionSuccess();
}

// Waits up to 15 s for the master on `port`.
bool WaitForMaster(int port) {
  for (int i = 0; i < 150; ++i) {
    if (PortOpen(port)) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  return false;
}

// roscore on a free loopback port, the node by its launch file (with the
// service config dir/service.yaml and `launch_args`) and a /diagnostics
// listener writing dir/diag.csv; why() is not empty when the master or the
// listener did not come up. Stop() ends them, listener first.
class RosRun {
 public:
  RosRun(const TempDir& dir, const std::string& launch_args) {
    const int port = FreeLoopbackPort();
    env_ = RosEnv(dir, port);
    roscore_ = std::make_unique<Background>(env_ + "roscore -p " + std::to_string(port) +
                                            " > '" + dir.File("roscore.txt") + "' 2>&1");
    if (!WaitForMaster(port)) {
      why_ = "no master: " + ReadText(dir.File("roscore.txt"));
      return;
    }
    node_ = std::make_unique<Background>(env_ + "roslaunch lostplot lostplot.launch service_config:='" +
                                         dir.File("service.yaml") + "' " + launch_args + " > '" +
                                         dir.File("node.txt") + "' 2>&1");
    listener_ = std::make_unique<Background>(
        env_ + "/usr/bin/python3 '" + std::string(LOSTPLOT_SOURCE_DIR) +
        "/tests/service/ros_helper.py' listen '" + dir.File("diag.csv") + "' 300 > '" +
        dir.File("listener.txt") + "' 2>&1");
    for (int i = 0; i < 150 && !FileExists(dir.File("diag.csv.ready")); ++i) {
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
    if (!FileExists(dir.File("diag.csv.ready"))) {
      why_ = "no listener: " + ReadText(dir.File("listener.txt"));
    }
  }
  const std::string& env() const { return env_; }
  const std::string& why() const { return why_; }
  void Stop() {
    for (auto [process, wait_s] : {std::make_pair(listener_.get(), 5.0),
                                   std::make_pair(node_.get(), 10.0),
                                   std::make_pair(roscore_.get(), 10.0)}) {
      if (process == nullptr) continue;
      process->Signal(SIGINT);
      process->Wait(wait_s);
    }
  }

 private:
  std::string env_, why_;
  std::unique_ptr<Background> roscore_, node_, listener_;
};

TEST(RosNodeTest, DiagnosticsGoOkErrorOkWithinEvaluateLatency) {
  const std::string skip = RosSkipReason();
  if (!skip.empty()) GTEST_SKIP() << skip;
  TempDir dir;
  const ProcessSweep sweep(dir.path());
  const std::string exe = std::string("'") + LOSTPLOT_EXE + "'";
  const std::string source = LOSTPLOT_SOURCE_DIR;
  // Streams: the simulator's (hover, noise inflation) when it runs and its
  // healthy part is clean enough to show OK -> ERROR (evaluate's false
  // positive rate at most 5 %), else synthetic ones.
  double fault_t = NAN, fault_end_t = NAN, latency_s = NAN;
  auto prepare = [&](bool simulate, std::string* why) {
    if (simulate) {
      const CommandResult h = RunLostplot(
          "simulate -q --scenario '" + source + "/configs/sim/hover.yaml' --seed 3 --duration 60 "
          "-o '" + dir.File("healthy_raw.csv") + "'");
      const CommandResult f = RunLostplot(
          "simulate -q --scenario '" + source + "/configs/sim/hover.yaml' --fault '" + source +
          "/configs/faults/noise_inflation.yaml' --seed 4 --duration 40 -o '" +
          dir.File("fault_raw.csv") + "'");
      if (h.exit_code != 0 || f.exit_code != 0) {
        *why = "lostplot simulate failed: " + (h.err + f.err).substr(0, 200);
        return false;
      }
    } else {
      SyntheticSpec spec;
      spec.rate_hz = 100.0;
      spec.duration_s = 40.0;
      spec.seed = 3;
      VelocityStream healthy = MakeSyntheticStream(spec);
      healthy.label.assign(healthy.size(), 0);
      WriteText(dir.File("healthy_raw.csv"), StreamCsv(healthy));
      spec.seed = 4;
      spec.fault_start_s = 20.0;
      spec.fault_end_s = 28.0;
      WriteText(dir.File("fault_raw.csv"), StreamCsv(MakeSyntheticStream(spec)));
    }
    ShiftedStream(dir.File("healthy_raw.csv"), dir.File("healthy.csv"), 1000.0);
    ShiftedStream(dir.File("fault_raw.csv"), dir.File("fault.csv"), 1000.0, &fault_t,
                  &fault_end_t);
    if (std::isnan(fault_t)) return (*why = "the faulted stream has no faulty sample"), false;
    // The paper's rule: this tests the node, not the rule (the default,
    // from this one flight, flags 6.4 % of the faulted stream's healthy
    // windows, over the 5 % this test allows).
    CommandResult c = RunLostplot("calibrate -q '" + dir.File("healthy.csv") +
                                  "' --cutoff relative --threshold-pooling windows "
                                  "--extrapolated-threshold global --name est -o '" +
                                  dir.File("est.yaml") + "'");
    if (c.exit_code != 0) return (*why = "calibrate failed: " + c.err), false;
    c = RunLostplot("evaluate -q '" + dir.File("fault.csv") + "' --config '" +
                    dir.File("est.yaml") + "' --json '" + dir.File("eval.json") + "'");
    if (c.exit_code != 0) return (*why = "evaluate failed: " + c.err), false;
    const std::string eval = ReadText(dir.File("eval.json"));
    const std::string latency_text = JsonField(eval, "median_latency_s");
    const std::string fp_text = JsonField(eval, "false_positive_rate");
    if (latency_text.empty() || latency_text == "null") {
      return (*why = "evaluate detected no fault event: " + eval.substr(0, 300)), false;
    }
    latency_s = std::stod(latency_text);
    if (!(std::stod(fp_text) <= 0.05)) {
      return (*why = "evaluate's false positive rate is " + fp_text + " (over 5 %)"), false;
    }
    return true;
  };
  std::string why;
  bool simulated = prepare(true, &why);
  if (!simulated) {
    std::printf("[ ros ] simulated stream not used (%s); using a synthetic stream\n",
                why.c_str());
    ASSERT_TRUE(prepare(false, &why)) << why;
  }

  WriteText(dir.File("service.yaml"),
            // block: a replay at 20x must not lose samples when the
            // machine is loaded (the default drop is for live robots).
            "schema_version: 1\ninput: {on_full: block}\nestimators:\n"
            "  - name: est\n    config: est.yaml\n"
            "    learned_config: est.learned.yaml\n    learn: {enabled: true}\n"
            "    stale_timeout_s: 60\n    hysteresis: {degrade_after: 1, recover_after: 5}\n");
  // The bag.
  CommandResult r = RunCommand("/usr/bin/python3 '" + source + "/tests/service/ros_helper.py' write-bag '" +
                 dir.File("fault.csv") + "' '" + dir.File("fault.bag") + "' /est/odometry");
  ASSERT_EQ(r.exit_code, 0) << r.err;

  // roscore on a free port, loopback only; the node; the listener.
  RosRun ros(dir, "inputs:='[est:/est/odometry:odometry]'");
  ASSERT_TRUE(ros.why().empty()) << ros.why();
  const std::string& env = ros.env();
  // Learning through the node's std_srvs/SetBool service.
  r = RunCommand(env + "timeout 60 rosservice call --wait /lostplot/est/set_healthy 'data: true'");
  EXPECT_EQ(r.exit_code, 0) << r.err << r.out;
  EXPECT_NE(r.out.find("success: True"), std::string::npos) << r.out;
  // Play at 20x once the node subscribes; rosbag's outgoing queue (100 by
  // default) would drop messages while a loaded machine delays the node.
  r = RunCommand(env + "timeout 120 rosbag play -q -r 20 -d 0.5 --queue=100000 --wait-for-subscribers '" +
                 dir.File("fault.bag") + "'");
  ASSERT_EQ(r.exit_code, 0) << r.err << ReadText(dir.File("node.txt"))
                            << RunCommand(env + "rostopic info /est/odometry").out
                            << RunCommand("cat '" + dir.path() + "'/log/*/lostplot*.log").out;
  std::this_thread::sleep_for(std::chrono::milliseconds(1000));
  // Commit through std_srvs/Trigger: the learned config is written.
  r = RunCommand(env + "timeout 60 rosservice call /lostplot/est/commit");
  EXPECT_EQ(r.exit_code, 0) << r.err << r.out;
  EXPECT_NE(r.out.find("success: True"), std::string::npos) << r.out;
  DetectorConfig learned;
  EXPECT_TRUE(LoadDetectorConfig(dir.File("est.learned.yaml"), &learned).ok());
  // Issue 20: then the healthy flight at a quarter of the config's rate
  // (every fourth sample, 15 s, after the fault's stamps).
  DetectorConfig est;
  ASSERT_TRUE(LoadDetectorConfig(dir.File("est.yaml"), &est).ok());
  ShiftedStream(dir.File("healthy_raw.csv"), dir.File("slow_all.csv"), 2000.0);
  std::string slow;
  int row = 0;
  for (const std::string& line : Lines(ReadText(dir.File("slow_all.csv")))) {
    if (row++ == 0) {
      slow += line + "\n";
    } else if ((row - 2) % 4 == 0 && std::stod(line.substr(0, line.find(','))) < 2015.0) {
      slow += line + "\n";
    }
  }
  WriteText(dir.File("slow.csv"), slow);
  r = RunCommand("/usr/bin/python3 '" + source + "/tests/service/ros_helper.py' write-bag '" +
                 dir.File("slow.csv") + "' '" + dir.File("slow.bag") + "' /est/odometry");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  r = RunCommand(env + "timeout 120 rosbag play -q -r 20 --queue=100000 '" +
                 dir.File("slow.bag") + "'");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  std::this_thread::sleep_for(std::chrono::milliseconds(1000));
  ros.Stop();

  // OK before the fault; ERROR within evaluate's latency of the fault onset
  // (the start of the first faulty 0.1 s label window, at most one label
  // window before the first faulty sample); OK again after the fault.
  double first_ok = NAN, first_error = NAN, ok_after_fault = NAN;
  int statuses = 0, errors_before_fault = 0, level_before_fault = -1;
  for (const std::string& line : Lines(ReadText(dir.File("diag.csv")))) {
    if (line.find(",lostplot: est,") == std::string::npos) continue;
    ++statuses;
    const double stamp = std::stod(line.substr(0, line.find(',')));
    const int level = std::stoi(line.substr(line.find(",lostplot: est,") + 15));
    if (level == 0 && std::isnan(first_ok)) first_ok = stamp;
    if (level == 2 && stamp < fault_t - 0.1) ++errors_before_fault;
    if (stamp < fault_t - 0.1) level_before_fault = level;
    if (level == 2 && std::isnan(first_error) && stamp >= fault_t - 0.1) first_error = stamp;
    if (level == 0 && std::isnan(ok_after_fault) && stamp > fault_end_t) ok_after_fault = stamp;
  }
  ASSERT_GT(statuses, 100) << ReadText(dir.File("node.txt"));
  // Every sample reached the node (else the windows would shift).
  const std::string node_log = ReadText(dir.File("node.txt"));
  const std::size_t samples = Lines(ReadText(dir.File("fault.csv"))).size() - 1;
  EXPECT_NE(node_log.find("est: healthy, " + std::to_string(samples) + " samples"),
            std::string::npos) << node_log;
  ASSERT_FALSE(std::isnan(first_ok));
  ASSERT_FALSE(std::isnan(first_error)) << ReadText(dir.File("diag.csv")).substr(0, 3000);
  EXPECT_LT(first_ok, fault_t);
  // Healthy (OK) when the fault begins: the ERROR below is a transition.
  EXPECT_EQ(level_before_fault, 0);
  const double latency_ros_s = first_error - fault_t;
  std::printf("[ ros ] %s stream: ERROR %.3f s after the first faulty sample (evaluate "
              "latency %.3f s); %d ERROR windows before the fault; OK again %.3f s after it\n",
              simulated ? "simulated" : "synthetic", latency_ros_s, latency_s,
              errors_before_fault, ok_after_fault - fault_end_t);
  EXPECT_LE(latency_ros_s, latency_s + 1e-6);
  EXPECT_FALSE(std::isnan(ok_after_fault)) << "no OK after the fault";
  // The quarter-rate flight: ERROR with a message naming both rates.
  const std::string wrong_rate = ",lostplot: est,2,wrong_rate: sample rate " +
                                 FormatNumber(est.signal.sample_rate_hz / 4) + " Hz, config's " +
                                 FormatNumber(est.signal.sample_rate_hz) + " Hz";
  int wrong_rate_statuses = 0;
  for (const std::string& line : Lines(ReadText(dir.File("diag.csv")))) {
    if (line.find(wrong_rate) != std::string::npos) {
      ++wrong_rate_statuses;
      EXPECT_GE(std::stod(line.substr(0, line.find(','))), 2000.0) << line;
    }
  }
  EXPECT_GT(wrong_rate_statuses, 10) << wrong_rate << "\n" << node_log;
  std::printf("[ ros ] a %s Hz stream for a %s Hz config: %d ERROR statuses naming both rates\n",
              FormatNumber(est.signal.sample_rate_hz / 4).c_str(),
              FormatNumber(est.signal.sample_rate_hz).c_str(), wrong_rate_statuses);
}

// The IMU channel on ROS 1: a simulated faulty flight with the IMU the EKF
// took in a bag (nav_msgs/Odometry with the attitude as its orientation,
// sensor_msgs/Imu at twice its rate on a topic of its own). GIVEN a config
// with the imu block and serve's decisions on the same samples as lines in
// time order (written by the bag writer with the stamps the node reads),
// WHEN the node takes both (~imu_inputs) and the bag is played, THEN every
// decision is serve's, flagged (WARN) on the same windows, and the
// diagnostics say imu_channel on.
TEST(RosNodeTest, ImuInputGivesServesBlackBoxDecisions) {
  const std::string skip = RosSkipReason();
  if (!skip.empty()) GTEST_SKIP() << skip;
  TempDir dir;
  const ProcessSweep sweep(dir.path());
  const std::string source = LOSTPLOT_SOURCE_DIR;
  ASSERT_TRUE(HealthyImuFlightAndConfig(dir));
  CommandResult r = RunLostplot(
      "simulate -q --scenario '" + source + "/configs/sim/figure8.yaml' --seed 3 --duration 30 "
      "--rate 100 --imu-columns --fault '" + source + "/configs/faults/noise_inflation.yaml' -o '" +
      dir.File("f.csv") + "'");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  // Never degraded: each decision's level is its flag (WARN flagged).
  WriteText(dir.File("service.yaml"),
            "schema_version: 1\ninput: {on_full: block}\nestimators:\n"
            "  - name: est\n    config: est.yaml\n    stale_timeout_s: 60\n"
            "    hysteresis: {degrade_after: 10000, recover_after: 1}\n");
  r = RunCommand("/usr/bin/python3 '" + source + "/tests/service/ros_helper.py' write-bag-imu '" +
                 dir.File("f.csv") + "' '" + dir.File("f.bag") + "' /est/odometry /est/imu '" +
                 dir.File("lines.txt") + "' est 1000");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const CommandResult serve = RunCommand(std::string("'") + LOSTPLOT_EXE + "' serve --config '" +
                                         dir.File("service.yaml") + "' < '" +
                                         dir.File("lines.txt") + "'");
  ASSERT_EQ(serve.exit_code, 0) << serve.err;
  std::vector<std::pair<double, bool>> reference;
  for (const std::string& line : Lines(serve.out)) {
    if (line.find("\"type\":\"decision\"") == std::string::npos) continue;
    reference.emplace_back(std::stod(line.substr(line.find("\"t\":") + 4)),
                           line.find("\"flagged\":true") != std::string::npos);
  }
  int reference_flagged = 0;
  for (const auto& d : reference) reference_flagged += d.second;
  ASSERT_GT(reference.size(), 200u) << serve.out.substr(0, 2000);
  ASSERT_GT(reference_flagged, 5);

  RosRun ros(dir, "inputs:='[est:/est/odometry:odometry]' imu_inputs:='[est:/est/imu]'");
  ASSERT_TRUE(ros.why().empty()) << ros.why();
  r = RunCommand(ros.env() + "timeout 120 rosbag play -q -r 20 -d 0.5 --queue=100000 "
                 "--wait-for-subscribers '" + dir.File("f.bag") + "'");
  ASSERT_EQ(r.exit_code, 0) << r.err << ReadText(dir.File("node.txt"));
  std::this_thread::sleep_for(std::chrono::milliseconds(1500));
  ros.Stop();

  // The node's decisions: one status per decision, stamped at its t_end.
  std::vector<std::pair<double, bool>> got;
  for (const std::string& line : Lines(ReadText(dir.File("diag.csv")))) {
    if (line.find(",lostplot: est,") == std::string::npos) continue;
    const double stamp = std::stod(line.substr(0, line.find(',')));
    const int level = std::stoi(line.substr(line.find(",lostplot: est,") + 15));
    got.emplace_back(stamp, level == 1);
  }
  const std::string node_log = ReadText(dir.File("node.txt"));
  EXPECT_NE(node_log.find("est: IMU channel on (/est/imu"), std::string::npos) << node_log;
  ASSERT_EQ(got.size(), reference.size()) << node_log;
  int same = 0;
  for (std::size_t i = 0; i < got.size(); ++i) {
    EXPECT_NEAR(got[i].first, reference[i].first, 1e-6) << i;
    EXPECT_EQ(got[i].second, reference[i].second) << i << " at t_end " << reference[i].first;
    same += got[i].second == reference[i].second;
  }
  std::printf("[ ros ] IMU channel: %zu decisions, %d flagged by serve, %d the same in the "
              "node\n", got.size(), reference_flagged, same);
}

// ~imu_inputs that cannot work: GIVEN a service config with estimator
// "est", WHEN the node starts (on one master) with an entry that is not
// NAME:TOPIC, one naming an estimator the config does not have, and one
// for an estimator whose input is TwistStamped (no orientation, so no
// attitude), THEN each time it exits with 2 (command line) and a fatal line
// naming the entry and what is wrong (roslaunch reports the exit code).
TEST(RosNodeTest, ImuInputsErrorsExitWithTwoNamingTheEntry) {
  const std::string skip = RosSkipReason();
  if (!skip.empty()) GTEST_SKIP() << skip;
  TempDir dir;
  const ProcessSweep sweep(dir.path());
  ASSERT_TRUE(HealthyImuFlightAndConfig(dir));
  WriteText(dir.File("service.yaml"),
            "schema_version: 1\nestimators:\n  - name: est\n    config: " + dir.File("est.yaml") +
                "\n");
  const int port = FreeLoopbackPort();
  const std::string env = RosEnv(dir, port);
  Background roscore(env + "roscore -p " + std::to_string(port) + " > '" +
                     dir.File("roscore.txt") + "' 2>&1");
  ASSERT_TRUE(WaitForMaster(port)) << ReadText(dir.File("roscore.txt"));
  for (const auto& [inputs, imu_inputs, message] :
       std::vector<std::tuple<std::string, std::string, std::string>>{
           {"[est:/est/odometry:odometry]", "[est]",
            "~imu_inputs entry 'est' is not NAME:TOPIC"},
           {"[est:/est/odometry:odometry]", "[nobody:/nobody/imu]",
            "~imu_inputs names 'nobody', which the service config does not"},
           {"[est:/est/twist:twist_stamped]", "[est:/est/imu]",
            "~imu_inputs 'est:/est/imu': the IMU channel takes the attitude from the "
            "odometry's orientation; give the estimator an odometry input"}}) {
    SCOPED_TRACE(imu_inputs + " with " + inputs);
    // By the launch file, on the running master: the node is required, so
    // roslaunch ends with it and says its exit code.
    const CommandResult node =
        RunCommand(env + "timeout 60 roslaunch lostplot lostplot.launch service_config:='" +
                   dir.File("service.yaml") + "' inputs:='" + inputs + "' imu_inputs:='" +
                   imu_inputs + "' 2>&1");
    const std::string said = node.out + node.err;
    EXPECT_NE(node.exit_code, 124) << "the node did not exit: " << said;
    EXPECT_NE(said.find("exit code 2"), std::string::npos) << said;
    EXPECT_NE(said.find(message), std::string::npos) << said;
  }
  roscore.Signal(SIGINT);
  roscore.Wait(10.0);
}

// An Imu in another frame than the odometry's child frame: GIVEN a healthy
// flight's bag whose Imu messages say frame_id imu_link while the odometry's
// child_frame_id is base_link, WHEN the node takes both, THEN it warns once
// naming both frames and still runs the IMU channel on every decision
// (same count as serve on the same lines).
TEST(RosNodeTest, ImuInAnotherFrameWarnsOnceAndIsUsed) {
  const std::string skip = RosSkipReason();
  if (!skip.empty()) GTEST_SKIP() << skip;
  TempDir dir;
  const ProcessSweep sweep(dir.path());
  const std::string source = LOSTPLOT_SOURCE_DIR;
  ASSERT_TRUE(HealthyImuFlightAndConfig(dir));
  WriteText(dir.File("service.yaml"),
            "schema_version: 1\ninput: {on_full: block}\nestimators:\n"
            "  - name: est\n    config: est.yaml\n    stale_timeout_s: 60\n");
  CommandResult r = RunCommand(
      "/usr/bin/python3 '" + source + "/tests/service/ros_helper.py' write-bag-imu '" +
      dir.File("h.csv") + "' '" + dir.File("h.bag") + "' /est/odometry /est/imu '" +
      dir.File("lines.txt") + "' est 1000 imu_link");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const CommandResult serve = RunCommand(std::string("'") + LOSTPLOT_EXE + "' serve --config '" +
                                         dir.File("service.yaml") + "' < '" +
                                         dir.File("lines.txt") + "'");
  ASSERT_EQ(serve.exit_code, 0) << serve.err;
  std::size_t reference = 0;
  for (const std::string& line : Lines(serve.out)) {
    reference += line.find("\"type\":\"decision\"") != std::string::npos;
  }
  ASSERT_GT(reference, 100u);
  RosRun ros(dir, "inputs:='[est:/est/odometry:odometry]' imu_inputs:='[est:/est/imu]'");
  ASSERT_TRUE(ros.why().empty()) << ros.why();
  r = RunCommand(ros.env() + "timeout 120 rosbag play -q -r 20 -d 0.5 --queue=100000 "
                 "--wait-for-subscribers '" + dir.File("h.bag") + "'");
  ASSERT_EQ(r.exit_code, 0) << r.err << ReadText(dir.File("node.txt"));
  std::this_thread::sleep_for(std::chrono::milliseconds(1500));
  ros.Stop();
  const std::string node_log = ReadText(dir.File("node.txt"));
  const std::string warning =
      "est: IMU /est/imu is in frame 'imu_link', the odometry's body frame (child_frame_id) "
      "is 'base_link'";
  const auto first = node_log.find(warning);
  ASSERT_NE(first, std::string::npos) << node_log;
  EXPECT_EQ(node_log.find(warning, first + 1), std::string::npos) << "said twice:\n" << node_log;
  std::size_t got = 0;
  for (const std::string& line : Lines(ReadText(dir.File("diag.csv")))) {
    got += line.find(",lostplot: est,") != std::string::npos;
  }
  EXPECT_EQ(got, reference) << node_log;
}

}  // namespace
}  // namespace lostplot::testing
