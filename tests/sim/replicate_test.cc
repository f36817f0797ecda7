// A short version of the replication (issue 9): `lostplot replicate` on a
// two-flight campaign, then scripts/replicate end to end on its flights.
// The full 23-minute replication is not part of the test suite.
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "lostplot/base/file_io.h"
#include "test_util.h"

namespace {

std::string Campaign(const std::string& scenario) {
  return "schema_version: 1\nname: short\nscenario: " + scenario +
         "\nflights:\n"
         "  - seed: 1\n    duration_s: 20\n    fly_on: rovio\n    faults:\n"
         "      - {name: garbage_lidar, type: uniform_garbage, sensor: lidar,"
         " start_s: 9, duration_s: 4, parameters: {probability: 0.5,"
         " half_range: 1.0}}\n"
         "  - seed: 2\n    duration_s: 20\n    faults:\n"
         "      - {name: noise_radar, type: noise_inflation, sensor: radar,"
         " start_s: 9, duration_s: 4, parameters: {factor: 40}}\n";
}

TEST(ReplicateTest, ShortCampaignEndToEnd) {
  // GIVEN a two-flight campaign, each with a fault on one sensor
  const lostplot::testing::TempDir dir;
  const std::string source = LOSTPLOT_SOURCE_DIR;
  ASSERT_TRUE(lostplot::WriteFileAtomically(
                  dir.File("short.yaml"),
                  Campaign(source + "/configs/sim/three_estimators.yaml"))
                  .ok());
  // WHEN the replication script runs it end to end
  const lostplot::testing::CommandResult result = lostplot::testing::RunCommand(
      "'" + source + "/scripts/replicate' --lostplot '" + LOSTPLOT_EXE +
      "' --campaign '" + dir.File("short.yaml") + "' --out '" +
      dir.File("out") + "'");
  ASSERT_EQ(result.exit_code, 0) << result.out << result.err;
  // THEN every estimator of every flight has a stream and an index row
  std::string index;
  ASSERT_TRUE(
      lostplot::ReadFile(dir.File("out/flights/index.csv"), &index).ok());
  for (const char* name : {"000_rovio", "000_dlio", "000_rio", "001_rovio",
                           "001_dlio", "001_rio"}) {
    EXPECT_NE(index.find(std::string("streams/") + name + ".csv"),
              std::string::npos)
        << name;
  }
  // AND the table holds our rows beside the paper's and the consensus score
  std::string table;
  ASSERT_TRUE(lostplot::ReadFile(dir.File("out/table1.md"), &table).ok());
  EXPECT_NE(table.find("| dlio, best fixed |"), std::string::npos) << table;
  EXPECT_NE(table.find("| all, paper: 0.5 % cut-off + 1.5 % FP, no labels |"),
            std::string::npos) << table;
  EXPECT_NE(table.find("| all, default: detectable cut-off + next-flight threshold, no labels |"),
            std::string::npos) << table;
  EXPECT_NE(table.find("| DLIO (LiDAR, 100 Hz), best fixed | 25 Hz |"),
            std::string::npos);
  // AND the default rule calibrates each estimator on the flights whose
  // plan puts no fault on its sensors (lidar fault in 000, radar in 001),
  // the paper's rule on every flight
  const lostplot::testing::CommandResult free = lostplot::testing::RunCommand(
      "'" + source + "/scripts/fault-free' '" + dir.File("out/flights/streams") +
      "'/*.csv");
  ASSERT_EQ(free.exit_code, 0) << free.err;
  std::string listed;
  for (const char* name : {"000_rio", "000_rovio", "001_dlio", "001_rovio"}) {
    listed += dir.File("out/flights/streams/") + name + ".csv\n";
  }
  EXPECT_EQ(free.out, listed);
  std::string dlio, dlio_paper;
  ASSERT_TRUE(lostplot::ReadFile(dir.File("out/configs/dlio.yaml"), &dlio).ok());
  ASSERT_TRUE(lostplot::ReadFile(dir.File("out/configs/dlio.paper.yaml"), &dlio_paper).ok());
  EXPECT_EQ(dlio.find("000_dlio.csv"), std::string::npos);
  EXPECT_NE(dlio.find("001_dlio.csv"), std::string::npos);
  EXPECT_NE(dlio_paper.find("000_dlio.csv"), std::string::npos);
  EXPECT_NE(dlio_paper.find("001_dlio.csv"), std::string::npos);
  // AND consensus labels agree with the truth on most windows of all
  // (row "| all | windows | unknown | agreement | ...")
  const std::size_t row = table.find("| all | ");
  ASSERT_NE(row, std::string::npos) << table;
  const std::string line = table.substr(row, table.find('\n', row) - row);
  std::vector<std::string> cells;
  for (std::size_t at = 1, next;
       (next = line.find('|', at)) != std::string::npos; at = next + 1) {
    cells.push_back(line.substr(at, next - at));
  }
  ASSERT_GE(cells.size(), 4u) << line;
  EXPECT_GT(std::stod(cells[3]), 0.9) << line;
}

TEST(ReplicateTest, FaultFreeNeedsTheReplicateHeader) {
  // GIVEN a velocity CSV without lostplot replicate's comment header
  const lostplot::testing::TempDir dir;
  ASSERT_TRUE(lostplot::WriteFileAtomically(dir.File("plain.csv"), "t,vx,vy,vz\n0,0,0,0\n").ok());
  // WHEN scripts/fault-free reads it
  const lostplot::testing::CommandResult result = lostplot::testing::RunCommand(
      "'" + std::string(LOSTPLOT_SOURCE_DIR) + "/scripts/fault-free' '" +
      dir.File("plain.csv") + "'");
  // THEN it is an input error naming the file
  EXPECT_EQ(result.exit_code, 3);
  EXPECT_NE(result.err.find("plain.csv: no lostplot replicate header"), std::string::npos)
      << result.err;
}

TEST(ReplicateTest, FaultFreeReadsThePlanOfEverySensorAndTheSharedImu) {
  // GIVEN streams of an estimator fusing vo and lidar, with a fault on the
  // imu, on radar and on lidar
  const lostplot::testing::TempDir dir;
  std::string files;
  for (const char* sensor : {"imu", "radar", "lidar"}) {
    const std::string path = dir.File(std::string(sensor) + ".csv");
    ASSERT_TRUE(lostplot::WriteFileAtomically(
                    path, "# lostplot replicate: scenario s, estimator a (ekf on vo+lidar), seed 1\n"
                          "# faults: f (noise_inflation on " + std::string(sensor) +
                          ", 1 s for 2 s)\nt,vx,vy,vz\n0,0,0,0\n").ok());
    files += " '" + path + "'";
  }
  // WHEN scripts/fault-free reads them
  const lostplot::testing::CommandResult result = lostplot::testing::RunCommand(
      "'" + std::string(LOSTPLOT_SOURCE_DIR) + "/scripts/fault-free'" + files);
  // THEN only the flight whose fault is on a sensor the estimator does not fuse is listed
  EXPECT_EQ(result.exit_code, 0) << result.err;
  EXPECT_EQ(result.out, dir.File("radar.csv") + "\n");
}

TEST(ReplicateTest, BadCampaignIsAConfigError) {
  // GIVEN a campaign naming an unknown estimator to fly on
  const lostplot::testing::TempDir dir;
  const std::string source = LOSTPLOT_SOURCE_DIR;
  std::string text = Campaign(source + "/configs/sim/three_estimators.yaml");
  text.replace(text.find("fly_on: rovio"), 13, "fly_on: nobody");
  ASSERT_TRUE(lostplot::WriteFileAtomically(dir.File("bad.yaml"), text).ok());
  // WHEN lostplot replicate reads it
  const lostplot::testing::CommandResult result = lostplot::testing::RunCommand(
      "'" + std::string(LOSTPLOT_EXE) + "' replicate '" + dir.File("bad.yaml") +
      "' -o '" + dir.File("out") + "'");
  // THEN it fails with the configuration exit code and names the key
  EXPECT_EQ(result.exit_code, 4);
  EXPECT_NE(result.err.find("fly_on"), std::string::npos) << result.err;
}

}  // namespace
