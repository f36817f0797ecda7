// The simulate and campaign subcommands, run as a user would: the README's
// examples, exit codes and error messages.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <string>

#include "lostplot/base/file_io.h"
#include "test_util.h"
#include "lostplot/detector/stream.h"

namespace {

struct Result {
  int exit_code;
  std::string output;  // stdout and stderr
};

Result RunLostplot(const std::string& arguments, const std::string& env = "") {
  const std::string command = std::string("cd '") + LOSTPLOT_SOURCE_DIR +
                              "' && " + env + " '" + LOSTPLOT_EXE + "' " +
                              arguments +
                              " 2>&1";
  // stdout and stderr together, through the suites' shared runner.
  const lostplot::testing::CommandResult r = lostplot::testing::RunCommand(command);
  return Result{r.exit_code, r.out};
}

std::string Temp(const std::string& name) {
  return ::testing::TempDir() + "lostplot_cli_" + name;
}

TEST(SimulateCliTest, ReadmeExampleWritesALabelledStream) {
  // GIVEN the README's example
  const std::string out = Temp("figure8.csv");
  const Result r = RunLostplot(
      "simulate --scenario configs/sim/figure8.yaml --fault "
      "configs/faults/spikes.yaml --seed 3 --duration 30 --rate 200 -o " +
      out);
  // THEN it succeeds and writes a stream every reader takes
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("completed"), std::string::npos) << r.output;
  lostplot::VelocityStream stream;
  const lostplot::Status status = lostplot::ReadStreamCsv(out, &stream);
  ASSERT_TRUE(status.ok()) << status.message();
  EXPECT_NEAR(static_cast<double>(stream.size()), 30 * 200, 2);
  EXPECT_TRUE(stream.has_label() && stream.has_truth() && stream.has_fault());
  EXPECT_NE(stream.FindExtra("nis"), nullptr);
  EXPECT_NE(stream.FindExtra("var_vx"), nullptr);
  // AND the same command again gives the same bytes
  std::string first, second;
  ASSERT_TRUE(lostplot::ReadFile(out, &first).ok());
  ASSERT_EQ(
      RunLostplot(
          "-q simulate --scenario configs/sim/figure8.yaml --fault "
          "configs/faults/spikes.yaml --seed 3 --duration 30 --rate 200 -o " +
          out)
          .exit_code,
      0);
  ASSERT_TRUE(lostplot::ReadFile(out, &second).ok());
  EXPECT_EQ(first, second);
}

TEST(SimulateCliTest, BadInputGivesAClearErrorAndExitCode) {
  const std::string bad = Temp("bad.yaml");
  ASSERT_TRUE(
      lostplot::WriteFileAtomically(bad,
                                    "schema_version: 1\nname: x\ntrajectory: "
                                    "{type: hover, speeed_mps: 1}\n")
          .ok());
  Result r = RunLostplot("simulate --scenario " + bad + " -o " + Temp("x.csv"));
  EXPECT_EQ(r.exit_code, 4) << r.output;
  EXPECT_NE(r.output.find("trajectory.speeed_mps"), std::string::npos)
      << r.output;
  EXPECT_NE(r.output.find(bad), std::string::npos) << r.output;
  r = RunLostplot(
      "simulate --scenario configs/sim/hover.yaml --fault "
      "configs/faults/nope.yaml -o " +
      Temp("x.csv"));
  EXPECT_EQ(r.exit_code, 4) << r.output;
  EXPECT_NE(r.output.find("nope.yaml"), std::string::npos) << r.output;
  r = RunLostplot("simulate -o " + Temp("x.csv"));
  EXPECT_EQ(r.exit_code, 2) << r.output;
  r = RunLostplot("simulate --help");
  EXPECT_EQ(r.exit_code, 0);
  EXPECT_NE(r.output.find("--scenario"), std::string::npos);
}

TEST(CampaignCliTest, ReadmeExampleRunsTheSmokeCampaign) {
  const std::string dir = Temp("smoke");
  std::filesystem::remove_all(dir);
  const Result r = RunLostplot(
      "campaign --config configs/campaigns/smoke.yaml --jobs 2 -o " + dir);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_TRUE(std::filesystem::exists(dir + "/index.csv"));
  EXPECT_TRUE(std::filesystem::exists(dir + "/summary.json"));
  EXPECT_NE(r.output.find("digest"), std::string::npos) << r.output;
  EXPECT_EQ(
      RunLostplot(
          "campaign --config configs/campaigns/smoke.yaml --jobs 0 -o " + dir)
          .exit_code,
      2);
}

TEST(CampaignCliTest, ShowsRunsDoneOnlyWhenProgressIsOn) {
  const std::string dir = Temp("smoke_progress");
  std::filesystem::remove_all(dir);
  // Through a pipe (as here) nothing is drawn unless forced.
  Result r = RunLostplot("campaign --config configs/campaigns/smoke.yaml -o " + dir);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_EQ(r.output.find("/10 runs"), std::string::npos) << r.output;
  r = RunLostplot("campaign --config configs/campaigns/smoke.yaml -o " + dir,
                  "LOSTPLOT_PROGRESS=always");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("campaign: 1/10 runs (10 %)"), std::string::npos)
      << r.output;
}

}  // namespace
