// The IMU channel on the real ArduPilot spoof set (../shared/data,
// SOURCES.md; skipped with a message when absent), through the CLI
// (`calibrate`, `detect`), as scripts/imu-quality measures it: the spoofed
// flights stay flagged by the black box no later than the velocity channel
// alone (11.3, 11.3 and 27.1 s after the first window), and the held-out
// healthy flight's flagged share is pinned near what detector/
// IMU_CONSISTENCY.md reports (6.4 % since the black box combines on tail
// probabilities, 7.0 % with the larger ratio; the IMU channel alone before
// the full-baseline rule: 19.6 %).
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <memory>
#include <utility>
#include <string>

#include "test_util.h"

namespace lostplot {
namespace {

using testing::RunLostplot;

std::string Q(const std::string& path) { return "'" + path + "'"; }

std::string Spoof(const std::string& name) {
  return std::string(LOSTPLOT_SHARED_DATA_DIR) + "/ardupilot_sitl_gps_spoof/" + name + ".BIN";
}

// The first window flagged (column `column` == 1), s after the first row;
// NaN when none is.
double FirstFlagged(const testing::CsvTable& t, const std::string& column) {
  const int c = t.Column(column);
  for (const auto& row : t.rows) {
    if (row[c] == 1.0) return row[0] - t.rows.front()[0];
  }
  return NAN;
}

class ImuRealLogs : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!std::filesystem::exists(Spoof("00000001"))) {
      GTEST_SKIP() << "shared data folder " << LOSTPLOT_SHARED_DATA_DIR
                   << " (ardupilot_sitl_gps_spoof) is absent: real-log IMU tests skipped";
    }
    dir_ = std::make_unique<testing::TempDir>();
  }
  std::unique_ptr<testing::TempDir> dir_;
};

TEST_F(ImuRealLogs, SpoofedFlightsFlaggedNoLaterAndHeldOutRatePinned) {
  const std::string both = dir_->File("ap12.yaml"), one = dir_->File("ap1.yaml");
  ASSERT_EQ(RunLostplot("calibrate -q " + Q(Spoof("00000001")) + " " + Q(Spoof("00000002")) +
                        " -o " + Q(both)).exit_code, 0);
  for (const auto& [name, limit_s] : {std::make_pair("00000231", 11.3),
                                      std::make_pair("00000235", 11.3),
                                      std::make_pair("00000393", 27.1)}) {
    const auto d = RunLostplot("detect -q " + Q(Spoof(name)) + " --config " + Q(both));
    ASSERT_EQ(d.exit_code, 0) << d.err;
    const testing::CsvTable t = testing::ParseCsvTable(d.out);
    const double joint = FirstFlagged(t, "flagged"), velocity = FirstFlagged(t, "velocity_flagged");
    EXPECT_LE(joint, limit_s + 0.05) << name;
    EXPECT_LE(joint, velocity + 1e-9) << name;
  }
  // Held out: calibrated on 00000001, detect 00000002.
  ASSERT_EQ(RunLostplot("calibrate -q " + Q(Spoof("00000001")) + " -o " + Q(one)).exit_code, 0);
  const auto d = RunLostplot("detect -q " + Q(Spoof("00000002")) + " --config " + Q(one));
  ASSERT_EQ(d.exit_code, 0) << d.err;
  const testing::CsvTable t = testing::ParseCsvTable(d.out);
  const int flagged = t.Column("flagged");
  double count = 0;
  for (const auto& row : t.rows) count += row[flagged] == 1.0;
  const double share = count / static_cast<double>(t.rows.size());
  // 34 of 531 windows; still above the 1.5 % promise (IMU_CONSISTENCY.md).
  EXPECT_NEAR(share, 34.0 / 531.0, 1.5 / 531.0);
  // The reverse calibrates (the sampling floor keeps every bin's median
  // positive: with max(0, raw - F) it did not) and flags none of 00000001.
  const std::string two = dir_->File("ap2.yaml");
  const auto c2 = RunLostplot("calibrate -q " + Q(Spoof("00000002")) + " -o " + Q(two));
  ASSERT_EQ(c2.exit_code, 0) << c2.err;
  const auto d1 = RunLostplot("detect -q " + Q(Spoof("00000001")) + " --config " + Q(two));
  ASSERT_EQ(d1.exit_code, 0) << d1.err;
  const testing::CsvTable t1 = testing::ParseCsvTable(d1.out);
  const int flagged1 = t1.Column("flagged");
  for (const auto& row : t1.rows) EXPECT_EQ(row[flagged1], 0.0) << row[0];
}

}  // namespace
}  // namespace lostplot
