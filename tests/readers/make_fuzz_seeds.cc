// Writes the fuzz corpus seeds (tests/readers/fuzz_corpus/<reader>/) from
// the test writers: small valid logs of each format, plus a few cut or
// compressed variants. Run by hand when the writers change:
//   build/tests/readers/readers_make_fuzz_seeds tests/readers/fuzz_corpus
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>

#include "log_writers.h"

using namespace lostplot::test;

namespace {

void Write(const std::string& dir, const std::string& name, const std::string& data) {
  std::filesystem::create_directories(dir);
  std::FILE* f = std::fopen((dir + "/" + name).c_str(), "wb");
  if (f == nullptr) return;
  std::fwrite(data.data(), 1, data.size(), f);
  std::fclose(f);
}

std::string Ulog() {
  ULogWriter w;
  w.Format(ULogWriter::kLocalPosition);
  w.Format(ULogWriter::kAttitude);
  w.Format(ULogWriter::kOdometry);
  w.Subscribe(0, 1, "vehicle_local_position");
  w.Subscribe(0, 2, "vehicle_attitude");
  w.Subscribe(1, 3, "vehicle_odometry");
  for (int i = 0; i < 6; ++i) {
    w.Data(2, ULogWriter::Attitude(1000 * i, {0.7f, 0, 0, 0.7f}));
    w.Data(1, ULogWriter::LocalPosition(1000 * i, 1, 2, 3));
    w.Data(3, ULogWriter::Odometry(1000 * i, {1, 0, 0, 0}, {1, 0, 0}, i % 4));
  }
  w.Log(500, "hello");
  w.Dropout(20);
  w.Sync();
  return w.data();
}

std::string DataFlash() {
  DataFlashWriter w;
  w.DefineXkf1AndMsg();
  w.Message(DataFlashWriter::kMsg, DataFlashWriter::Msg(1, "EKF variance"));
  for (int i = 0; i < 6; ++i) {
    w.Message(DataFlashWriter::kXkf1, DataFlashWriter::Xkf1(100000 * i, i % 2, 10, 20, 30, 1, 2, 3));
  }
  return w.data();
}

std::string Bag(const std::string& compression) {
  BagWriter w(compression);
  const auto a = w.Connection("/odom", "nav_msgs/Odometry");
  const auto b = w.Connection("/pose", "geometry_msgs/PoseStamped");
  for (int i = 0; i < 4; ++i) {
    RosMessage m;
    m.sec = 1;
    m.nsec = 1000000u * i;
    m.p = {0.1 * i, 0, 0};
    w.Message(a, 1, m.nsec, Ros1Serialize(m, RosKind::kOdometry));
    w.Message(b, 1, m.nsec, Ros1Serialize(m, RosKind::kPoseStamped));
  }
  return w.Finish();
}

std::string Mcap(const std::string& compression) {
  McapWriter w(compression);
  const auto a = w.Channel("/odom", "nav_msgs/msg/Odometry");
  const auto b = w.Channel("/vel", "geometry_msgs/msg/TwistStamped");
  for (int i = 0; i < 4; ++i) {
    RosMessage m;
    m.sec = 1;
    m.nsec = 1000000u * i;
    w.Message(a, 1000000000ull + m.nsec, CdrSerialize(m, RosKind::kOdometry));
    w.Message(b, 1000000000ull + m.nsec, CdrSerialize(m, RosKind::kTwistStamped));
  }
  return w.Finish();
}

}  // namespace

int main(int argc, char** argv) {
  const std::string root = argc > 1 ? argv[1] : "fuzz_corpus";
  const std::string ulog = Ulog();
  Write(root + "/ulog", "valid.ulg", ulog);
  Write(root + "/ulog", "cut.ulg", ulog.substr(0, ulog.size() * 2 / 3));
  const std::string df = DataFlash();
  Write(root + "/dataflash", "valid.bin", df);
  Write(root + "/dataflash", "cut.bin", df.substr(0, df.size() - 20));
  for (const char* c : {"none", "bz2", "lz4"}) {
    Write(root + "/ros1_bag", std::string(c) + ".bag", Bag(c));
  }
  for (const char* c : {"", "lz4", "zstd"}) {
    Write(root + "/mcap", std::string(*c ? c : "none") + ".mcap", Mcap(c));
  }
  Write(root + "/text", "euroc.csv",
        "#timestamp, p_RS_R_x [m], p_RS_R_y [m], p_RS_R_z [m], q_RS_w [], q_RS_x [], "
        "q_RS_y [], q_RS_z [], v_RS_R_x [m s^-1], v_RS_R_y [m s^-1], v_RS_R_z [m s^-1]\n"
        "1000000000,0,0,0,1,0,0,0,1,0,0\n1005000000,0,0,0,1,0,0,0,1,0,0\n");
  Write(root + "/tum", "tum.txt", "1.0 0 0 0 0 0 0 1\n1.1 0.1 0 0 0 0 0 1\n1.2 0.2 0 0 0 0 0 1\n");
  return 0;
}
