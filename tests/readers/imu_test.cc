// The readers' IMU channel (issue 16): sensor_combined + vehicle_attitude
// from PX4 ULog, IMU + the EKF's attitude from ArduPilot DataFlash,
// sensor_msgs/Imu beside nav_msgs/Odometry from ROS 1 bags and MCAP; the
// frame conversions (NED to world z up), and the errors of an IMU out of
// order, with gaps, slower than the velocity, or without attitude.
//
// Real logs are checked by physical properties an independent decode would
// also give: while the vehicle rests, |f| is g and the specific force in
// the body frame is the gravity reaction R^T (0, 0, g) through the logged
// attitude (world z up), which fails for any wrong frame, sign or axis
// order; every attitude quaternion is a unit one; and on a healthy log the
// residual of detector/IMU_CONSISTENCY.md stays small.
#include <sys/wait.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>

#include "lostplot/detector/imu_consistency.h"
#include "lostplot/detector/rotation.h"
#include "log_writers.h"
#include "reader_test_util.h"

namespace lostplot::test {
namespace {

constexpr double kG = 9.80665;

std::string Shared(const std::string& relative) {
  return std::string(LOSTPLOT_SHARED_DATA_DIR) + "/" + relative;
}

std::string RunLostplot(const std::string& args, int* exit_code) {
  std::string out;
  const std::string command = std::string(LOSTPLOT_EXE) + " " + args + " 2>&1";
  std::FILE* pipe = popen(command.c_str(), "r");
  if (pipe == nullptr) return out;
  std::array<char, 4096> buffer;
  std::size_t n;
  while ((n = std::fread(buffer.data(), 1, buffer.size(), pipe)) > 0) out.append(buffer.data(), n);
  const int status = pclose(pipe);
  *exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return out;
}

const std::vector<double>& Column(const VelocityStream& s, const char* name) {
  const std::vector<double>* c = s.FindExtra(name);
  EXPECT_NE(c, nullptr) << name;
  static const std::vector<double> empty;
  return c != nullptr ? *c : empty;
}

// R(q)^T (0, 0, g): the specific force of a resting IMU in the body frame,
// world z up.
std::array<double, 3> RestingForce(const VelocityStream& s, std::size_t i) {
  const double q[4] = {Column(s, "qw")[i], Column(s, "qx")[i], Column(s, "qy")[i],
                       Column(s, "qz")[i]};
  const double n = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
  const double unit[4] = {q[0] / n, q[1] / n, q[2] / n, q[3] / n};
  const double up[3] = {0.0, 0.0, kG};
  std::array<double, 3> f;
  RotateWorldToBody(unit, up, f.data());
  return f;
}

struct RestCheck {
  std::size_t rows = 0;        // Rows at rest checked.
  double max_norm_error = 0;   // max | |f| - g |, m/s^2
  double max_dir_error = 0;    // max |f - R^T (0, 0, g)|, m/s^2
  double max_q_norm_error = 0; // max | |q| - 1 |
};

// The rows of `s` with speed below `max_speed` within [t0, t1].
RestCheck CheckAtRest(const VelocityStream& s, double t0, double t1, double max_speed) {
  RestCheck r;
  const auto& ax = Column(s, "ax");
  const auto& ay = Column(s, "ay");
  const auto& az = Column(s, "az");
  for (std::size_t i = 1; i < s.size(); ++i) {
    const double q2 = Column(s, "qw")[i] * Column(s, "qw")[i] + Column(s, "qx")[i] * Column(s, "qx")[i] +
                      Column(s, "qy")[i] * Column(s, "qy")[i] + Column(s, "qz")[i] * Column(s, "qz")[i];
    r.max_q_norm_error = std::max(r.max_q_norm_error, std::fabs(std::sqrt(q2) - 1.0));
    const double speed = std::sqrt(s.vx_mps[i] * s.vx_mps[i] + s.vy_mps[i] * s.vy_mps[i] +
                                   s.vz_mps[i] * s.vz_mps[i]);
    if (s.t_s[i] < t0 || s.t_s[i] > t1 || speed > max_speed) continue;
    ++r.rows;
    const double norm = std::sqrt(ax[i] * ax[i] + ay[i] * ay[i] + az[i] * az[i]);
    r.max_norm_error = std::max(r.max_norm_error, std::fabs(norm - kG));
    const auto g = RestingForce(s, i);
    const double d = std::sqrt((ax[i] - g[0]) * (ax[i] - g[0]) + (ay[i] - g[1]) * (ay[i] - g[1]) +
                               (az[i] - g[2]) * (az[i] - g[2]));
    r.max_dir_error = std::max(r.max_dir_error, d);
  }
  return r;
}

class SharedImu : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!std::filesystem::exists(LOSTPLOT_SHARED_DATA_DIR)) {
      GTEST_SKIP() << "shared data folder " << LOSTPLOT_SHARED_DATA_DIR
                   << " is absent: real-log IMU tests skipped";
    }
  }
};

// PX4 SITL on the ground (SOURCES.md: |v| < 0.03 m/s): sensor_combined
// (FRD) against vehicle_attitude (NED from FRD, turned to ENU).
TEST_F(SharedImu, Px4SensorCombinedMatchesGravityThroughVehicleAttitude) {
  VelocityStream s;
  std::vector<std::string> notes;
  const std::string path = Shared("px4_ulog_pyulog/sample_logging_tagged_and_default_params.ulg");
  ASSERT_TRUE(readers::ReadVelocity(path, {}, &s, &notes).ok());
  ASSERT_TRUE(HasImuColumns(s, nullptr));
  const RestCheck r = CheckAtRest(s, -1e18, 1e18, 0.1);
  EXPECT_GT(r.rows, 1000u);
  EXPECT_LT(r.max_norm_error, 0.3);
  EXPECT_LT(r.max_dir_error, 0.3);
  EXPECT_LT(r.max_q_norm_error, 1e-6);
  // Resting FRD: the specific force points up, -z in FRD.
  EXPECT_NEAR(Column(s, "az")[10], -kG, 0.3);
  bool said = false;
  for (const std::string& n : notes) said = said || n.find("IMU channel on: --imu-topic sensor_combined") != std::string::npos;
  EXPECT_TRUE(said);
  // The residual of a healthy log at rest: |r| well under 1 m/s^2.
  std::vector<double> r3[3];
  ASSERT_TRUE(ComputeImuResidual(s, ImuResidualOptions(), 2.5, r3).ok());
  std::size_t big = 0, n = 0;
  for (std::size_t i = 0; i < s.size(); ++i) {
    if (std::isnan(r3[0][i])) continue;
    ++n;
    big += std::sqrt(r3[0][i] * r3[0][i] + r3[1][i] * r3[1][i] + r3[2][i] * r3[2][i]) > 0.5;
  }
  EXPECT_GT(n, 1000u);
  EXPECT_LT(big, n / 100);
}

// A real flight (CubeOrange hop): the IMU at its own 200 Hz, averaged over
// the velocity's intervals, and unit quaternions throughout; before the
// take-off (first 2 s) the resting check holds.
TEST_F(SharedImu, Px4RealFlightRestsBeforeTakeOff) {
  VelocityStream s;
  std::vector<std::string> notes;
  const std::string path = Shared("px4_ulog_pyulog/sample_log_small.ulg");
  // Its IMU resumes after the first velocity sample: named, the covered span.
  readers::ReadOptions named;
  named.imu_topic = "sensor_combined";
  ASSERT_TRUE(readers::ReadVelocity(path, named, &s, &notes).ok());
  ASSERT_TRUE(HasImuColumns(s, nullptr));
  const RestCheck r = CheckAtRest(s, s.t_s.front(), s.t_s.front() + 2.0, 0.05);
  EXPECT_GT(r.rows, 40u);
  EXPECT_LT(r.max_norm_error, 0.5);
  EXPECT_LT(r.max_dir_error, 0.5);
  EXPECT_LT(r.max_q_norm_error, 1e-6);
}

// ArduCopter SITL: IMU (FRD, instance 0 of the column I) against XKF1's
// own Roll/Pitch/Yaw (degrees, NED), on the ground before take-off.
TEST_F(SharedImu, ArduPilotImuMatchesGravityThroughTheEkfAttitude) {
  VelocityStream s;
  std::vector<std::string> notes;
  const std::string path = Shared("ardupilot_sitl_gps_spoof/00000001.BIN");
  ASSERT_TRUE(readers::ReadVelocity(path, {}, &s, &notes).ok());
  ASSERT_TRUE(HasImuColumns(s, nullptr));
  const RestCheck r = CheckAtRest(s, s.t_s.front() + 1.0, s.t_s.front() + 5.0, 0.05);
  EXPECT_GT(r.rows, 20u);
  EXPECT_LT(r.max_norm_error, 0.5);
  EXPECT_LT(r.max_dir_error, 0.5);
  EXPECT_LT(r.max_q_norm_error, 1e-6);
  // The IMU has two instances; instance 0 is the default.
  readers::LogContents c;
  ASSERT_TRUE(readers::ReadLog(path, {}, &c).ok());
  ASSERT_NE(c.Find("IMU", 0), nullptr);
  ASSERT_NE(c.Find("IMU", 1), nullptr);
  EXPECT_EQ(c.Find("IMU", 0)->kind, readers::SeriesKind::kImu);
  // Asking for ATT instead of XKF1's own attitude gives the same gravity.
  readers::ReadOptions o;
  o.attitude_topic = "ATT";
  o.imu_instance = 1;
  VelocityStream s2;
  const Status with_att = readers::ReadVelocity(path, o, &s2, &notes);
  ASSERT_TRUE(with_att.ok()) << with_att.message();
  const RestCheck r2 = CheckAtRest(s2, s2.t_s.front() + 1.0, s2.t_s.front() + 5.0, 0.05);
  EXPECT_GT(r2.rows, 20u);
  EXPECT_LT(r2.max_dir_error, 0.5);
}

// ROS 1 (Clearpath Jackal, REP 103/105): /imu/data sensor_msgs/Imu beside
// the wheel odometry, attitude the odometry's own orientation (ENU).
TEST_F(SharedImu, Ros1ImuBesideOdometry) {
  VelocityStream s;
  std::vector<std::string> notes;
  const std::string path = Shared("robot_localization_bags/test2.bag");
  readers::LogContents c;
  ASSERT_TRUE(readers::ReadLog(path, {}, &c).ok());
  const readers::Series* imu = c.Find("/imu/data", -1);
  ASSERT_NE(imu, nullptr);
  EXPECT_EQ(imu->kind, readers::SeriesKind::kImu);
  ASSERT_EQ(imu->f_mps2.size(), imu->t_s.size());
  // A ground robot: |f| is g throughout (it never leaves the ground), and
  // the gravity reaction is on +z of a level FLU body.
  // (the median, as wheels on rough ground shake it by several m/s^2).
  std::vector<double> norms, fz;
  for (std::size_t j = 0; j < imu->f_mps2.size(); ++j) {
    const auto& f = imu->f_mps2[j];
    norms.push_back(std::sqrt(f[0] * f[0] + f[1] * f[1] + f[2] * f[2]));
    fz.push_back(f[2]);
  }
  std::sort(norms.begin(), norms.end());
  std::sort(fz.begin(), fz.end());
  EXPECT_NEAR(norms[norms.size() / 2], kG, 0.3);
  EXPECT_NEAR(fz[fz.size() / 2], kG, 0.5);
  const Status status = readers::ReadVelocity(path, {}, &s, &notes);
  ASSERT_TRUE(status.ok()) << status.message();
  ASSERT_TRUE(HasImuColumns(s, nullptr));
  const RestCheck r = CheckAtRest(s, -1e18, 1e18, 1e9);
  EXPECT_GT(r.rows, 1000u);
  EXPECT_LT(r.max_q_norm_error, 1e-6);
}

// The odometry bag of MCAP has no sensor_msgs/Imu: the channel stays off
// and nothing is said about it.
TEST_F(SharedImu, McapWithoutImuLeavesTheChannelOffQuietly) {
  VelocityStream s;
  std::vector<std::string> notes;
  ASSERT_TRUE(readers::ReadVelocity(Shared("evo_testdata/nav2_turtlebot.mcap"), {}, &s, &notes).ok());
  EXPECT_FALSE(HasImuColumns(s, nullptr));
  for (const std::string& n : notes) EXPECT_EQ(n.find("IMU"), std::string::npos) << n;
}

TEST_F(SharedImu, InspectListsTheImuAndAttitude) {
  int code = -1;
  const std::string path = Shared("px4_ulog_pyulog/sample_log_small.ulg");
  const std::string text = RunLostplot("inspect '" + path + "'", &code);
  EXPECT_EQ(code, 0) << text;
  EXPECT_NE(text.find("imu source: --imu-topic sensor_combined --imu-instance 0 (sensor_combined, 204.6 Hz, body "
                      "frame FRD); PX4 default: sensor_combined"), std::string::npos) << text;
  EXPECT_NE(text.find("attitude source: --attitude-topic vehicle_attitude (vehicle_attitude, "),
            std::string::npos) << text;
  // Its IMU resumes after the first velocity sample: off by default, on when
  // named.
  EXPECT_NE(text.find("imu channel: off: the IMU ("), std::string::npos) << text;
  EXPECT_NE(text.find("leave 1 velocity samples uncovered"), std::string::npos) << text;
  const std::string named = RunLostplot("inspect --imu-topic sensor_combined '" + path + "'", &code);
  EXPECT_EQ(code, 0) << named;
  EXPECT_NE(named.find("imu channel: on"), std::string::npos) << named;
  EXPECT_NE(text.find("[--imu-topic sensor_combined --imu-instance 0]"), std::string::npos);
  const std::string json = RunLostplot("inspect --json '" + path + "'", &code);
  EXPECT_EQ(code, 0);
  EXPECT_NE(json.find("\"channel\": \"off\""), std::string::npos) << json;
  EXPECT_NE(json.find("\"use\": \"imu\", \"flags\": \"--imu-topic sensor_combined --imu-instance 0\""),
            std::string::npos) << json;
  EXPECT_NE(json.find("\"use\": \"attitude\", \"flags\": \"--attitude-topic vehicle_attitude\""),
            std::string::npos) << json;
  const std::string off = RunLostplot("inspect --imu-topic none '" + path + "'", &code);
  EXPECT_NE(off.find("imu channel: off: --imu-topic none"), std::string::npos) << off;
  // A log without IMU says nothing of it.
  const std::string mcap =
      RunLostplot("inspect '" + Shared("evo_testdata/nav2_turtlebot.mcap") + "'", &code);
  EXPECT_EQ(mcap.find("imu"), std::string::npos) << mcap;
  const std::string no_instance = RunLostplot("psd --imu-instance 3 '" + path + "'", &code);
  EXPECT_EQ(code, 2) << no_instance;
  EXPECT_NE(no_instance.find("--imu-instance 3: the log has no sensor_combined of that instance"),
            std::string::npos) << no_instance;
  // A topic that is no IMU: a command-line error naming it.
  const std::string bad = RunLostplot("psd --imu-topic vehicle_attitude '" + path + "'", &code);
  EXPECT_EQ(code, 2) << bad;
  EXPECT_NE(bad.find("'vehicle_attitude'"), std::string::npos) << bad;
}

// NED to world z up: a vehicle level and facing north has FRD x (forward)
// on ENU y (north) and FRD z (down) on ENU -z; facing east, forward is ENU
// x. Roll 90 deg (right wing down) puts the resting specific force on -y.
TEST(ImuFrames, EnuFromNed) {
  auto rotate = [](const readers::Quaternion& q, std::array<double, 3> v) {
    std::array<double, 3> out;
    // R(q) v = R(q*)^T v.
    const double conjugate[4] = {q[0], -q[1], -q[2], -q[3]};
    RotateWorldToBody(conjugate, v.data(), out.data());
    return out;
  };
  const readers::Quaternion north = readers::EnuFromNed(readers::QuaternionFromEuler(0, 0, 0));
  auto x = rotate(north, {1, 0, 0});
  EXPECT_NEAR(x[0], 0, 1e-12);
  EXPECT_NEAR(x[1], 1, 1e-12);
  EXPECT_NEAR(x[2], 0, 1e-12);
  auto z = rotate(north, {0, 0, 1});
  EXPECT_NEAR(z[2], -1, 1e-12);
  const readers::Quaternion east =
      readers::EnuFromNed(readers::QuaternionFromEuler(0, 0, M_PI / 2));
  x = rotate(east, {1, 0, 0});
  EXPECT_NEAR(x[0], 1, 1e-12);
  EXPECT_NEAR(x[1], 0, 1e-12);
  const readers::Quaternion rolled =
      readers::EnuFromNed(readers::QuaternionFromEuler(M_PI / 2, 0, 0.7));
  const double q[4] = {rolled[0], rolled[1], rolled[2], rolled[3]};
  const double up[3] = {0, 0, kG};
  double f[3];
  RotateWorldToBody(q, up, f);
  EXPECT_NEAR(f[0], 0, 1e-9);
  EXPECT_NEAR(f[1], -kG, 1e-9);
  EXPECT_NEAR(f[2], 0, 1e-9);
}

// A hand-made DataFlash-like log in memory: XKF1 velocity with its own
// attitude at 10 Hz and an IMU at `imu_hz`.
readers::LogContents MakeLog(double imu_hz, double duration_s) {
  readers::LogContents c;
  c.path = "made.bin";
  c.format = readers::LogFormat::kDataFlash;
  readers::Series v;
  v.topic = "XKF1";
  v.type = "XKF1 (test)";
  v.instance = 0;
  v.kind = readers::SeriesKind::kVelocityWorld;
  v.frame = "NED";
  for (double t = 1.0; t <= 1.0 + duration_s + 1e-9; t += 0.1) {
    v.t_s.push_back(t);
    v.v_mps.push_back({0, 0, 0});
    v.q.push_back(readers::QuaternionFromEuler(0.1, -0.05, 1.0));
  }
  v.count = v.t_s.size();
  readers::Series imu;
  imu.topic = "IMU";
  imu.type = "IMU (test)";
  imu.instance = 0;
  imu.kind = readers::SeriesKind::kImu;
  imu.frame = "FRD";
  for (double t = 0.5; t <= 1.6 + duration_s; t += 1.0 / imu_hz) {
    imu.t_s.push_back(t);
    imu.w_rps.push_back({0, 0, 0});
    imu.f_mps2.push_back({0, 0, -kG});
  }
  imu.count = imu.t_s.size();
  c.series = {v, imu};
  return c;
}

TEST(ImuErrors, ConsistentMadeLogIsOn) {
  const readers::LogContents c = MakeLog(100.0, 5.0);
  VelocityStream s;
  std::vector<std::string> notes;
  ASSERT_TRUE(readers::SelectVelocity(c, {}, &s, &notes).ok());
  ASSERT_TRUE(HasImuColumns(s, nullptr));
  EXPECT_EQ(s.size(), 51u);
  // Level-ish, resting: the residual is the IMU's disagreement with the
  // tilted attitude (0.1 rad roll, -0.05 pitch) on a level-reading IMU.
  std::vector<double> r[3];
  ASSERT_TRUE(ComputeImuResidual(s, ImuResidualOptions(), 2.5, r).ok());
  const double expected = kG * std::sqrt(2 - 2 * std::cos(0.1) * std::cos(0.05));
  EXPECT_NEAR(std::sqrt(r[0][5] * r[0][5] + r[1][5] * r[1][5] + r[2][5] * r[2][5]), expected, 1e-6);
}

// With the default choice a log whose IMU cannot be used keeps its
// velocity and says why the channel is off; asked for by name, it is an
// error naming the file, the topic and the sample.
TEST(ImuErrors, OutOfOrderGapSlowAndMissingAttitude) {
  readers::ReadOptions named;
  named.imu_topic = "IMU";
  {
    readers::LogContents c = MakeLog(100.0, 5.0);
    std::swap(c.series[1].t_s[40], c.series[1].t_s[41]);
    VelocityStream s;
    std::vector<std::string> notes;
    ASSERT_TRUE(readers::SelectVelocity(c, {}, &s, &notes).ok());
    EXPECT_FALSE(HasImuColumns(s, nullptr));
    EXPECT_EQ(s.size(), 51u);
    bool said = false;
    for (const std::string& n : notes) said = said || n.find("IMU channel off: made.bin --imu-topic IMU --imu-instance 0: IMU sample 41") != std::string::npos;
    EXPECT_TRUE(said);
    const Status status = readers::SelectVelocity(c, named, &s, &notes);
    EXPECT_EQ(status.code(), StatusCode::kInputError);
    EXPECT_NE(status.message().find("made.bin --imu-topic IMU --imu-instance 0: IMU sample 41"), std::string::npos)
        << status.message();
    EXPECT_NE(status.message().find("out of order"), std::string::npos);
  }
  {
    readers::LogContents c = MakeLog(100.0, 5.0);
    auto& imu = c.series[1];
    imu.t_s.erase(imu.t_s.begin() + 300, imu.t_s.begin() + 310);
    imu.f_mps2.erase(imu.f_mps2.begin() + 300, imu.f_mps2.begin() + 310);
    imu.w_rps.erase(imu.w_rps.begin() + 300, imu.w_rps.begin() + 310);
    VelocityStream s;
    std::vector<std::string> notes;
    const Status status = readers::SelectVelocity(c, named, &s, &notes);
    EXPECT_EQ(status.code(), StatusCode::kInputError);
    EXPECT_NE(status.message().find("IMU gap of 0.1"), std::string::npos)
        << status.message();
    EXPECT_NE(status.message().find("before sample 300 (t = 3."), std::string::npos);
  }
  {
    readers::LogContents c = MakeLog(5.0, 5.0);
    VelocityStream s;
    std::vector<std::string> notes;
    const Status status = readers::SelectVelocity(c, named, &s, &notes);
    EXPECT_EQ(status.code(), StatusCode::kInputError);
    EXPECT_NE(status.message().find("is slower than the velocity"), std::string::npos)
        << status.message();
  }
  {
    readers::LogContents c = MakeLog(100.0, 5.0);
    c.series[0].q.clear();  // No own attitude, and no ATT in the log.
    c.series[0].attitude_topic = "ATT";
    VelocityStream s;
    std::vector<std::string> notes;
    readers::ReadOptions world;
    world.accept_world_frame = true;
    ASSERT_TRUE(readers::SelectVelocity(c, world, &s, &notes).ok());
    EXPECT_FALSE(HasImuColumns(s, nullptr));
    bool said = false;
    for (const std::string& n : notes) said = said || n.find("IMU channel off: no attitude beside --topic XKF1 --instance 0 (looked for 'ATT')") != std::string::npos;
    EXPECT_TRUE(said);
    world.imu_topic = "IMU";
    const Status status = readers::SelectVelocity(c, world, &s, &notes);
    EXPECT_EQ(status.code(), StatusCode::kInputError);
    EXPECT_NE(status.message().find("made.bin --topic XKF1 --instance 0: IMU channel: no attitude"),
              std::string::npos) << status.message();
    world.attitude_topic = "ATT";
    EXPECT_EQ(readers::SelectVelocity(c, world, &s, &notes).code(), StatusCode::kInvalidArgument);
  }
  {
    // Attitude with a gap over 0.4 s inside the span.
    readers::LogContents c = MakeLog(100.0, 5.0);
    readers::Series att;
    att.topic = "ATT";
    att.type = "ATT (test)";
    att.kind = readers::SeriesKind::kAttitude;
    att.frame = "NED";
    for (double t = 0.9; t < 6.2; t += 0.05) {
      if (t > 3.0 && t < 3.6) continue;
      att.t_s.push_back(t);
      att.q.push_back(readers::QuaternionFromEuler(0, 0, 0));
    }
    c.series.push_back(att);
    readers::ReadOptions o = named;
    o.attitude_topic = "ATT";
    VelocityStream s;
    std::vector<std::string> notes;
    const Status status = readers::SelectVelocity(c, o, &s, &notes);
    EXPECT_EQ(status.code(), StatusCode::kInputError);
    EXPECT_NE(status.message().find("made.bin --topic ATT: attitude gap of"), std::string::npos)
        << status.message();
  }
}

// Velocity samples outside the IMU's span: by default the channel is off
// and the velocity whole; a named IMU drops them, with a note.
TEST(ImuErrors, VelocityOutsideTheImuSpanIsDropped) {
  readers::LogContents c = MakeLog(100.0, 5.0);
  auto& imu = c.series[1];
  // IMU from 1.56 s on (held back to 1.55 s): the velocity's first six
  // samples (1.0 .. 1.5 s) have none.
  std::size_t k = 0;
  while (imu.t_s[k] < 1.555) ++k;
  imu.t_s.erase(imu.t_s.begin(), imu.t_s.begin() + k);
  imu.f_mps2.erase(imu.f_mps2.begin(), imu.f_mps2.begin() + k);
  imu.w_rps.erase(imu.w_rps.begin(), imu.w_rps.begin() + k);
  VelocityStream s;
  std::vector<std::string> notes;
  ASSERT_TRUE(readers::SelectVelocity(c, {}, &s, &notes).ok());
  EXPECT_FALSE(HasImuColumns(s, nullptr));
  EXPECT_EQ(s.size(), 51u);
  bool off = false;
  for (const std::string& n : notes) off = off || n.find("IMU channel off: the IMU (") != std::string::npos;
  EXPECT_TRUE(off);
  readers::ReadOptions named;
  named.imu_topic = c.series[1].topic;
  notes.clear();
  ASSERT_TRUE(readers::SelectVelocity(c, named, &s, &notes).ok());
  ASSERT_TRUE(HasImuColumns(s, nullptr));
  EXPECT_EQ(s.size(), 45u);
  EXPECT_NEAR(s.t_s.front(), 1.6, 1e-9);
  bool said = false;
  for (const std::string& n : notes) said = said || n.find("6 velocity samples outside the span of the IMU") != std::string::npos;
  EXPECT_TRUE(said);
}

}  // namespace
}  // namespace lostplot::test

namespace lostplot::test {
namespace {

// Samples decoded by scripts/gen_golden_log_imu.py, a decoder of its own
// (struct and scipy only): the IMU as logged, and the attitude world z up.
TEST_F(SharedImu, ValuesMatchAnIndependentDecode) {
  std::string text;
  ASSERT_TRUE(ReadFile(std::string(LOSTPLOT_TEST_DATA_DIR) + "/golden/log_imu.csv", &text).ok());
  std::size_t at = text.find('\n') + 1, rows = 0;
  std::map<std::string, readers::LogContents> logs;
  std::map<std::string, VelocityStream> streams;
  while (at < text.size()) {
    const std::size_t end = text.find('\n', at);
    std::vector<std::string> f;
    const std::string line = text.substr(at, end - at);
    at = end + 1;
    // Split the line on commas.
    std::size_t p = 0;
    while (true) {
      const std::size_t c = line.find(',', p);
      f.push_back(line.substr(p, c == std::string::npos ? std::string::npos : c - p));
      if (c == std::string::npos) break;
      p = c + 1;
    }
    ASSERT_EQ(f.size(), 11u) << line;
    const std::string path = Shared(f[0]);
    if (!logs.count(path)) {
      ASSERT_TRUE(readers::ReadLog(path, {}, &logs[path]).ok());
      std::vector<std::string> notes;
      ASSERT_TRUE(readers::ReadVelocity(path, {}, &streams[path], &notes).ok());
    }
    const readers::LogContents& c = logs[path];
    const std::size_t k = std::stoul(f[3]);
    const double t = std::stod(f[4]);
    double v[6];
    for (int i = 0; i < 6; ++i) v[i] = std::stod(f[5 + i]);
    SCOPED_TRACE(line);
    ++rows;
    if (f[1] == "IMU" || f[1] == "sensor_combined") {
      const readers::Series* s = c.Find(f[1], std::stoi(f[2]));
      ASSERT_NE(s, nullptr);
      ASSERT_LT(k, s->t_s.size());
      EXPECT_NEAR(s->t_s[k], t, 1e-6);
      for (int i = 0; i < 3; ++i) {
        EXPECT_NEAR(s->f_mps2[k][i], v[i], 1e-6 * std::max(1.0, std::fabs(v[i])));
        EXPECT_NEAR(s->w_rps[k][i], v[3 + i], 1e-6 * std::max(1.0, std::fabs(v[3 + i])));
      }
    } else if (f[1] == "vehicle_attitude_enu") {
      const readers::Series* s = c.Find("vehicle_attitude", 0);
      ASSERT_NE(s, nullptr);
      EXPECT_NEAR(s->t_s[k], t, 1e-6);
      readers::Quaternion q = readers::EnuFromNed(s->q[k]);
      const double sign = q[0] * v[0] + q[1] * v[1] + q[2] * v[2] + q[3] * v[3] < 0 ? -1 : 1;
      for (int i = 0; i < 4; ++i) EXPECT_NEAR(sign * q[i], v[i], 1e-6);
    } else {
      // The IMU channel's attitude column at the velocity sample at t.
      const VelocityStream& s = streams[path];
      const auto it = std::lower_bound(s.t_s.begin(), s.t_s.end(), t - 1e-6);
      ASSERT_NE(it, s.t_s.end());
      EXPECT_NEAR(*it, t, 1e-6);
      const std::size_t i = it - s.t_s.begin();
      const double q[4] = {Column(s, "qw")[i], Column(s, "qx")[i], Column(s, "qy")[i],
                           Column(s, "qz")[i]};
      const double sign = q[0] * v[0] + q[1] * v[1] + q[2] * v[2] + q[3] * v[3] < 0 ? -1 : 1;
      for (int j = 0; j < 4; ++j) EXPECT_NEAR(sign * q[j], v[j], 1e-6);
    }
  }
  EXPECT_EQ(rows, 14u);
}

}  // namespace
}  // namespace lostplot::test

namespace lostplot::test {
namespace {

// sensor_msgs/msg/Imu as CDR (the layout ROS 2 writes), for a made MCAP.
std::string CdrImu(std::uint32_t sec, std::uint32_t nsec, const std::array<double, 3>& f,
                   const std::array<double, 3>& w) {
  std::string body;
  auto align = [&](std::size_t n) { while (body.size() % n) body.push_back('\0'); };
  auto u32 = [&](std::uint32_t x) { align(4); Put(&body, x); };
  auto f64 = [&](double x) { align(8); Put(&body, x); };
  u32(sec);
  u32(nsec);
  const std::string frame = "base_link";
  u32(static_cast<std::uint32_t>(frame.size() + 1));
  body += frame;
  body.push_back('\0');
  for (double x : {0.0, 0.0, 0.0, 1.0}) f64(x);  // orientation (unused)
  for (int i = 0; i < 9; ++i) f64(0.0);
  for (double x : w) f64(x);
  for (int i = 0; i < 9; ++i) f64(0.0);
  for (double x : f) f64(x);
  for (int i = 0; i < 9; ++i) f64(0.0);
  return std::string("\x00\x01\x00\x00", 4) + body;
}

// A robot at rest, tilted (roll 0.2 rad, yaw 0.5 rad, ENU): odometry at
// 50 Hz with that orientation, an IMU at 200 Hz reading the gravity
// reaction R^T (0, 0, g) in its body frame. The channel takes the
// odometry's orientation; the IMU columns are the IMU's interval means and
// the residual is zero.
TEST(ImuMcap, ImuBesideOdometryGivesAZeroResidualAtRest) {
  McapWriter w("zstd");
  const auto odom = w.Channel("/odom", "nav_msgs/msg/Odometry");
  const auto imu = w.Channel("/imu", "sensor_msgs/msg/Imu");
  // q_xyzw of yaw 0.5 after roll 0.2 (ZYX), world ENU.
  const readers::Quaternion q = readers::QuaternionFromEuler(0.2, 0.0, 0.5);
  const double qwxyz[4] = {q[0], q[1], q[2], q[3]};
  const double up[3] = {0, 0, kG};
  double f_body[3];
  RotateWorldToBody(qwxyz, up, f_body);
  for (int i = 0; i < 800; ++i) {
    const std::uint64_t t_ns = 100000000000ull + 5000000ull * i;
    w.Message(imu, t_ns, CdrImu(static_cast<std::uint32_t>(t_ns / 1000000000ull),
                                static_cast<std::uint32_t>(t_ns % 1000000000ull),
                                {f_body[0], f_body[1], f_body[2]}, {0, 0, 0}));
    if (i % 4 == 2) {
      RosMessage m;
      m.sec = static_cast<std::uint32_t>(t_ns / 1000000000ull);
      m.nsec = static_cast<std::uint32_t>(t_ns % 1000000000ull);
      m.q_xyzw = {q[1], q[2], q[3], q[0]};
      w.Message(odom, t_ns, CdrSerialize(m, RosKind::kOdometry));
    }
  }
  VelocityStream s;
  std::vector<std::string> notes;
  const std::string mcap = w.Finish();
  const Status status = ReadBuffer(mcap, readers::LogFormat::kMcap, {}, &s, &notes);
  ASSERT_TRUE(status.ok()) << status.message();
  ASSERT_TRUE(HasImuColumns(s, nullptr));
  EXPECT_EQ(s.size(), 200u);
  EXPECT_NEAR(Column(s, "ay")[10], f_body[1], 1e-9);
  EXPECT_NEAR(Column(s, "qw")[10], q[0], 1e-9);
  EXPECT_NEAR(Column(s, "qz")[10], q[3], 1e-9);
  std::vector<double> r[3];
  ASSERT_TRUE(ComputeImuResidual(s, ImuResidualOptions(), 2.5, r).ok());
  for (std::size_t i = 1; i < s.size(); ++i) {
    EXPECT_NEAR(std::hypot(r[0][i], r[1][i], r[2][i]), 0.0, 1e-9) << i;
  }
  // Asking for a different IMU topic that is not there: a command-line
  // error naming it.
  readers::ReadOptions o;
  o.imu_topic = "/imu/data";
  const Status missing = ReadBuffer(mcap, readers::LogFormat::kMcap, o, &s, &notes);
  EXPECT_EQ(missing.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(missing.message().find("test.log: --imu-topic: no topic '/imu/data'"), std::string::npos)
      << missing.message();
}

}  // namespace
}  // namespace lostplot::test
