// Shard-and-merge and MPI (issue 10) through the executable: campaign shards
// merged equal the whole campaign, calibration statistics merged equal one
// pass, and `mpirun -np 2` writes the same files as one process; a corrupt
// input on one rank ends the job with its name and a non-zero exit, without
// hanging (every MPI command runs under `timeout`).
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <random>
#include <string>

#include "lostplot/detector/detector_config.h"
#include "lostplot/detector/stream.h"
#include "test_util.h"

namespace lostplot {
namespace {

using testing::ReadText;
using testing::RunCommand;
using testing::RunLostplot;

std::string Q(const std::string& path) { return "'" + path + "'"; }

std::string SmokeCampaign() {
  return std::string(LOSTPLOT_SOURCE_DIR) + "/configs/campaigns/smoke.yaml";
}

// The config text without its creation time (the only line that differs
// between two runs of the same calibration).
std::string WithoutCreationTime(const std::string& yaml) {
  std::string out;
  std::size_t start = 0;
  while (start < yaml.size()) {
    std::size_t end = yaml.find('\n', start);
    if (end == std::string::npos) end = yaml.size();
    const std::string line = yaml.substr(start, end - start);
    if (line.find("created_utc:") == std::string::npos) out += line + "\n";
    start = end + 1;
  }
  return out;
}

// Every regular file under `dir`, relative path -> bytes, except those
// whose name contains `skip`.
std::map<std::string, std::string> Files(const std::string& dir,
                                         const std::string& skip = "\x01") {
  std::map<std::string, std::string> files;
  for (const auto& e : std::filesystem::recursive_directory_iterator(dir)) {
    if (!e.is_regular_file()) continue;
    const std::string rel = std::filesystem::relative(e.path(), dir).string();
    if (rel.find(skip) != std::string::npos) continue;
    files[rel] = ReadText(e.path().string());
  }
  return files;
}

// A 100 Hz healthy flight with speed sweeping 0.05..1.2 m/s and noise.
VelocityStream Flight(double seconds, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> n01(0.0, 1.0);
  VelocityStream s;
  const int count = static_cast<int>(seconds * 100.0);
  for (int i = 0; i < count; ++i) {
    const double t = i / 100.0;
    const double phase = std::fabs(std::fmod(t / 30.0, 2.0) - 1.0);
    const double speed = 0.05 + 1.15 * (1.0 - phase);
    s.Append(t, speed + 0.05 * std::sin(2 * M_PI * t) + 0.003 * n01(rng),
             0.04 * std::cos(2 * M_PI * 0.7 * t) + 0.003 * n01(rng),
             0.003 * n01(rng));
  }
  return s;
}

// `mpirun -np 2` of the lostplot executable, in a container without ssh,
// under a 60 s timeout.
std::string Mpirun(const std::string& arguments) {
  return std::string(
             "OMPI_MCA_plm=isolated "
             "OMPI_MCA_btl_vader_single_copy_mechanism=none "
             "OMPI_MCA_rmaps_base_oversubscribe=1 timeout 60 ") +
         LOSTPLOT_MPIEXEC + (geteuid() == 0 ? " --allow-run-as-root" : "") +
         // The sanitizer build's options (tests/apps/CMakeLists.txt) reach
         // the ranks only when forwarded.
         (std::getenv("ASAN_OPTIONS") != nullptr ? " -x ASAN_OPTIONS" : "") +
         " --oversubscribe -np 2 " + LOSTPLOT_EXE + " " + arguments;
}

bool MpiBuilt() {
  if (LOSTPLOT_TEST_HAVE_MPI) return true;
  std::printf(
      "[ SKIPPED ] lostplot was built without MPI (libopenmpi-dev "
      "missing or LOSTPLOT_MPI=OFF): MPI test skipped\n");
  return false;
}

class DistributedTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new testing::TempDir();
    // The whole smoke campaign in one process, the reference.
    const auto r = RunLostplot("campaign -q --config " + Q(SmokeCampaign()) +
                               " --jobs 2 -o " + Q(dir_->File("whole")));
    ASSERT_EQ(r.exit_code, 0) << r.err;
    for (int i = 0; i < 3; ++i) {
      ASSERT_TRUE(WriteStreamCsv(dir_->File("f" + std::to_string(i) + ".csv"),
                                 Flight(60.0 + 20.0 * i, 10 + i))
                      .ok());
    }
  }
  static void TearDownTestSuite() {
    delete dir_;
    dir_ = nullptr;
  }
  static std::string File(const std::string& name) { return dir_->File(name); }
  static std::string Flights() {
    return Q(File("f0.csv")) + " " + Q(File("f1.csv")) + " " +
           Q(File("f2.csv"));
  }
  static testing::TempDir* dir_;
};
testing::TempDir* DistributedTest::dir_ = nullptr;

TEST_F(DistributedTest, CampaignShardsMergeIntoTheWholeCampaign) {
  // GIVEN the smoke campaign run as three shards into one folder
  const std::string out = File("shards");
  for (int i = 0; i < 3; ++i) {
    const auto r =
        RunLostplot("campaign -q --config " + Q(SmokeCampaign()) + " --shard " +
                    std::to_string(i) + "/3 -o " + Q(out));
    ASSERT_EQ(r.exit_code, 0) << r.err;
  }
  // THEN each shard wrote only its runs (run ids 1+i, 4+i, ...)
  const auto shard1 = testing::ReadCsvTable(out + "/index.shard-1-of-3.csv");
  ASSERT_EQ(shard1.rows.size(), 3u);
  EXPECT_EQ(shard1.rows[0][0], 2.0);
  EXPECT_EQ(shard1.rows[2][0], 8.0);
  // WHEN a merge lacks a shard, or has one twice, it fails and names it
  auto r = RunLostplot("merge -q " + Q(out + "/index.shard-0-of-3.csv") + " " +
                       Q(out + "/index.shard-2-of-3.csv") + " -o " +
                       Q(out + "/index.csv"));
  EXPECT_EQ(r.exit_code, 3);
  EXPECT_NE(r.err.find("shard 1/3"), std::string::npos) << r.err;
  r = RunLostplot("merge -q " + Q(out + "/index.shard-0-of-3.csv") + " " +
                  Q(out + "/index.shard-0-of-3.csv") + " -o " +
                  Q(out + "/index.csv"));
  EXPECT_EQ(r.exit_code, 3);
  EXPECT_NE(r.err.find("given twice"), std::string::npos) << r.err;
  EXPECT_FALSE(testing::FileExists(out + "/index.csv"));
  // WHEN all shards are merged
  r = RunLostplot("merge -q " + Q(out + "/index.shard-2-of-3.csv") + " " +
                  Q(out + "/index.shard-0-of-3.csv") + " " +
                  Q(out + "/index.shard-1-of-3.csv") + " -o " +
                  Q(out + "/index.csv"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  // THEN the folder equals the whole campaign's, byte for byte
  EXPECT_EQ(Files(out, "index.shard-"), Files(File("whole")));
  EXPECT_EQ(Files(out, "index.shard-").size(), 12u);  // 10 streams, 2 files
  // AND a bad shard spec is a command-line error
  r = RunLostplot("campaign -q --config " + Q(SmokeCampaign()) +
                  " --shard 3/3 -o " + Q(File("bad")));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("0 <= I < N"), std::string::npos) << r.err;
}

TEST_F(DistributedTest, CalibrationStatisticsMergeIntoOnePass) {
  // GIVEN the statistics of three flights in one pass, and of two parts
  auto r = RunLostplot("calibrate -q " + Flights() + " --stats-out " +
                       Q(File("all.stats")));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  r = RunLostplot("calibrate -q " + Q(File("f0.csv")) + " " +
                  Q(File("f1.csv")) + " --stats-out " + Q(File("p1.stats")));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  r = RunLostplot("calibrate -q " + Q(File("f2.csv")) + " --stats-out " +
                  Q(File("p2.stats")));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  // WHEN the parts are merged
  r = RunLostplot("merge -q " + Q(File("p1.stats")) + " " +
                  Q(File("p2.stats")) + " --stats-out " +
                  Q(File("merged.stats")) + " -o " + Q(File("merged.yaml")) +
                  " --name fleet");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  r = RunLostplot("merge -q " + Q(File("all.stats")) + " -o " +
                  Q(File("all.yaml")) + " --name fleet");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  // THEN statistics and config equal one pass's exactly
  const std::string all = ReadText(File("all.stats"));
  ASSERT_FALSE(all.empty());
  EXPECT_EQ(ReadText(File("merged.stats")), all);
  EXPECT_NE(all.find("\ninput "), std::string::npos);
  EXPECT_EQ(WithoutCreationTime(ReadText(File("merged.yaml"))),
            WithoutCreationTime(ReadText(File("all.yaml"))));
  // AND the config is within the stated bound of the exact calibration
  r = RunLostplot("calibrate -q " + Flights() + " --name fleet -o " +
                  Q(File("exact.yaml")));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  DetectorConfig exact, merged;
  ASSERT_TRUE(
      ParseDetectorConfig(ReadText(File("exact.yaml")), "exact", &exact).ok());
  ASSERT_TRUE(
      ParseDetectorConfig(ReadText(File("merged.yaml")), "merged", &merged)
          .ok());
  // (the same cut-offs; the threshold within 1.16 %, the flights-pooling
  // factor's included: calib/DETECTABLE.md)
  ASSERT_EQ(merged.bins.size(), exact.bins.size());
  for (std::size_t b = 0; b < merged.bins.size(); ++b) {
    EXPECT_EQ(merged.bins[b].cutoff_hz, exact.bins[b].cutoff_hz) << "bin " << b;
  }
  EXPECT_EQ(merged.threshold_pooling, exact.threshold_pooling);
  EXPECT_LE(std::fabs(merged.threshold_m2_s2 / exact.threshold_m2_s2 - 1.0),
            std::pow(10.0, 0.005) - 1.0);
  std::printf("[ merge ] cut-off %g Hz (calibrate %g Hz), threshold %.6g vs %.6g (%s)\n",
              merged.bins[0].cutoff_hz, exact.bins[0].cutoff_hz, merged.threshold_m2_s2,
              exact.threshold_m2_s2, ThresholdPoolingName(merged.threshold_pooling));
  EXPECT_EQ(merged.provenance.inputs.size(), 3u);
  // AND statistics of another geometry do not merge
  r = RunLostplot("calibrate -q " + Q(File("f2.csv")) +
                  " --window-s 2 --stats-out " + Q(File("w2.stats")));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  r = RunLostplot("merge -q " + Q(File("p1.stats")) + " " +
                  Q(File("w2.stats")) + " -o " + Q(File("w2.yaml")));
  EXPECT_EQ(r.exit_code, 3);
  EXPECT_NE(r.err.find("w2.stats"), std::string::npos) << r.err;
}

TEST_F(DistributedTest, MpiCampaignEqualsOneProcess) {
  if (!MpiBuilt()) GTEST_SKIP() << "MPI not built";
  // WHEN the smoke campaign runs on two MPI ranks
  const auto r = RunCommand(Mpirun(
      "campaign -q --config " + Q(SmokeCampaign()) + " -o " + Q(File("mpi"))));
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
  // THEN it wrote the same files as one process
  EXPECT_EQ(Files(File("mpi")), Files(File("whole")));
  // AND a shard under MPI equals the shard in one process
  const auto s =
      RunCommand(Mpirun("campaign -q --config " + Q(SmokeCampaign()) +
                        " --shard 0/3 -o " + Q(File("mpi-shard"))));
  ASSERT_EQ(s.exit_code, 0) << s.out << s.err;
  const auto one = RunLostplot("campaign -q --config " + Q(SmokeCampaign()) +
                               " --shard 0/3 -o " + Q(File("one-shard")));
  ASSERT_EQ(one.exit_code, 0) << one.err;
  EXPECT_EQ(Files(File("mpi-shard")), Files(File("one-shard")));
}

TEST_F(DistributedTest, MpiCalibrationEqualsOneProcess) {
  if (!MpiBuilt()) GTEST_SKIP() << "MPI not built";
  // GIVEN one-process calibration and statistics of three flights
  auto r = RunLostplot("calibrate -q " + Flights() + " --name fleet -o " +
                       Q(File("one.yaml")));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  r = RunLostplot("calibrate -q " + Flights() + " --stats-out " +
                  Q(File("one.stats")));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  // WHEN both run on two MPI ranks
  r = RunCommand(Mpirun("calibrate -q " + Flights() + " --name fleet -o " +
                        Q(File("mpi.yaml"))));
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
  r = RunCommand(Mpirun("calibrate -q " + Flights() + " --stats-out " +
                        Q(File("mpi.stats"))));
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
  // THEN the outputs are byte-identical (the config's creation time aside)
  const std::string one = ReadText(File("one.yaml"));
  ASSERT_FALSE(one.empty());
  EXPECT_EQ(WithoutCreationTime(ReadText(File("mpi.yaml"))),
            WithoutCreationTime(one));
  EXPECT_EQ(ReadText(File("mpi.stats")), ReadText(File("one.stats")));
}

TEST_F(DistributedTest, MpiCorruptInputIsNamedAndDoesNotHang) {
  if (!MpiBuilt()) GTEST_SKIP() << "MPI not built";
  // GIVEN a corrupt log among healthy ones
  const std::string bad = File("corrupt.csv");
  testing::WriteText(bad, "t,vx,vy,vz\n0,0,0,0\n0.01,1,x,0\n");
  for (const std::string& mode :
       {std::string("-o ") + Q(File("never.yaml")),
        std::string("--stats-out ") + Q(File("never.stats"))}) {
    SCOPED_TRACE(mode);
    // WHEN two ranks calibrate from them
    const auto r =
        RunCommand(Mpirun("calibrate -q " + Q(File("f0.csv")) + " " + Q(bad) +
                          " " + Q(File("f1.csv")) + " " + mode));
    // THEN the job ends (no timeout: 124) with the input error, naming it
    EXPECT_NE(r.exit_code, 0);
    EXPECT_NE(r.exit_code, 124) << "mpirun timed out";
    EXPECT_NE(r.err.find("corrupt.csv"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("1 of 3 inputs failed"), std::string::npos) << r.err;
  }
  EXPECT_FALSE(testing::FileExists(File("never.yaml")));
  EXPECT_FALSE(testing::FileExists(File("never.stats")));
}

TEST_F(DistributedTest, MpiFailedRunIsNamedAndNothingIsWritten) {
  if (!MpiBuilt()) GTEST_SKIP() << "MPI not built";
  // GIVEN a campaign of two good runs and two whose airframe does not load
  const std::string campaign = testing::TestDataPath("campaigns/failing.yaml");
  const auto one = RunLostplot("campaign -q --config " + Q(campaign) + " -o " +
                               Q(File("fail-one")));
  // WHEN it runs on two MPI ranks
  const auto r = RunCommand(Mpirun("campaign -q --config " + Q(campaign) +
                                   " -o " + Q(File("fail-mpi"))));
  // THEN the job ends with the single process's exit code, naming the
  // first broken run, and (issue 20: every run is checked before anything
  // is written) neither wrote a stream or an index
  EXPECT_EQ(one.exit_code, 4) << one.err;
  EXPECT_EQ(r.exit_code, one.exit_code) << r.err;
  EXPECT_NE(r.err.find("run 3 (") , std::string::npos) << r.err;
  EXPECT_NE(r.err.find("broken"), std::string::npos) << r.err;
  for (const char* dir : {"fail-one", "fail-mpi"}) {
    EXPECT_FALSE(testing::FileExists(File(dir) + "/streams/run0002_hover_none_100hz_s2.csv"));
    EXPECT_FALSE(testing::FileExists(File(dir) + "/index.csv"));
  }
}

// Real flights (EuRoC ground truth at 200 Hz, three rooms): each flight's
// --stats-out merged gives calibrate's cut-off on the three, the threshold
// within the stated bound.
TEST(RealFlightsMergeTest, PerFlightStatisticsMergeToCalibratesCutoff) {
  const char* names[] = {"V1_02_medium", "V2_01_easy", "MH_04_difficult"};
  testing::TempDir dir;
  std::string all, parts;
  for (const char* name : names) {
    const std::string path =
        testing::SharedDataPath("euroc_groundtruth/" + std::string(name) + "_state_groundtruth.csv");
    if (!testing::FileExists(path)) {
      GTEST_SKIP() << "skipping: ../shared/data/euroc_groundtruth is absent";
    }
    all += " " + Q(path);
    const std::string part = dir.File(std::string(name) + ".stats");
    const auto r = RunLostplot("calibrate -q " + Q(path) + " --stats-out " + Q(part));
    ASSERT_EQ(r.exit_code, 0) << r.err;
    parts += " " + Q(part);
  }
  auto r = RunLostplot("merge" + parts + " -o " + Q(dir.File("merged.yaml")));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  r = RunLostplot("calibrate -q" + all + " -o " + Q(dir.File("exact.yaml")));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  DetectorConfig exact, merged;
  ASSERT_TRUE(ParseDetectorConfig(ReadText(dir.File("exact.yaml")), "exact", &exact).ok());
  ASSERT_TRUE(ParseDetectorConfig(ReadText(dir.File("merged.yaml")), "merged", &merged).ok());
  ASSERT_EQ(merged.bins.size(), exact.bins.size());
  for (std::size_t b = 0; b < merged.bins.size(); ++b) {
    EXPECT_EQ(merged.bins[b].cutoff_hz, exact.bins[b].cutoff_hz) << "bin " << b;
    EXPECT_EQ(merged.bins[b].healthy_windows, exact.bins[b].healthy_windows) << "bin " << b;
  }
  EXPECT_EQ(merged.threshold_pooling, ThresholdPooling::kNextFlight);
  EXPECT_EQ(merged.pooling_flights, 3);
  const double diff = merged.threshold_m2_s2 / exact.threshold_m2_s2 - 1.0;
  EXPECT_LE(std::fabs(diff), std::pow(10.0, 0.005) - 1.0);
  std::printf("[ merge ] EuRoC V1_02 + V2_01 + MH_04: cut-off %g Hz (calibrate %g Hz), threshold "
              "%.6g vs %.6g (%+.3g)\n",
              merged.bins[0].cutoff_hz, exact.bins[0].cutoff_hz, merged.threshold_m2_s2,
              exact.threshold_m2_s2, diff);
}

}  // namespace
}  // namespace lostplot
