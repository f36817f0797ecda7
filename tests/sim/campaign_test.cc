// Campaigns: deterministic whatever the number of jobs, with the index the
// issue specifies.
#include "lostplot/sim/campaign.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <map>
#include <sstream>

#include "lostplot/base/file_io.h"
#include "lostplot/sim/digest.h"
#include "sim_test_util.h"

namespace lostplot::sim {
namespace {

std::string TempDir(const std::string& name) {
  const std::string dir = ::testing::TempDir() + "lostplot_campaign_" + name;
  std::filesystem::remove_all(dir);
  return dir;
}

TEST(CampaignTest, SmokeCampaignIsIdenticalWithOneAndTwoJobs) {
  // GIVEN the bundled smoke campaign
  CampaignConfig campaign;
  const Status status = LoadCampaign(
      testing::SourcePath("configs/campaigns/smoke.yaml"), &campaign);
  ASSERT_TRUE(status.ok()) << status.message();
  ASSERT_EQ(campaign.runs.size(), 10u);
  // WHEN run with 1 and with 2 jobs
  CampaignResult one, two;
  CampaignOptions options;
  options.output_dir = TempDir("jobs1");
  options.jobs = 1;
  ASSERT_TRUE(RunCampaign(campaign, options, &one).ok());
  const std::string dir_one = options.output_dir;
  options.output_dir = TempDir("jobs2");
  options.jobs = 2;
  ASSERT_TRUE(RunCampaign(campaign, options, &two).ok());
  // THEN the folders are byte-identical (index, summary and every stream)
  EXPECT_EQ(one.campaign_digest, two.campaign_digest);
  EXPECT_EQ(one.digests, two.digests);
  std::string index_one, index_two, summary_one, summary_two;
  ASSERT_TRUE(ReadFile(dir_one + "/index.csv", &index_one).ok());
  ASSERT_TRUE(ReadFile(options.output_dir + "/index.csv", &index_two).ok());
  ASSERT_TRUE(ReadFile(dir_one + "/summary.json", &summary_one).ok());
  ASSERT_TRUE(
      ReadFile(options.output_dir + "/summary.json", &summary_two).ok());
  EXPECT_EQ(index_one, index_two);
  EXPECT_EQ(summary_one, summary_two);
  std::string recomputed;
  ASSERT_TRUE(CampaignDigest(options.output_dir, &recomputed).ok());
  EXPECT_EQ(recomputed, two.campaign_digest);
  // AND the index starts with the columns, lists every stream
  // relative to the folder, and marks the runs without faults healthy
  std::istringstream lines(index_one);
  std::string line;
  std::getline(lines, line);
  EXPECT_EQ(line.rfind("run,scenario,fault,seed,file,healthy,", 0), 0u) << line;
  int rows = 0, healthy = 0;
  while (std::getline(lines, line)) {
    std::vector<std::string> f;
    std::stringstream in(line);
    std::string field;
    while (std::getline(in, field, ',')) f.push_back(field);
    ASSERT_GE(f.size(), 6u);
    ++rows;
    EXPECT_EQ(f[0], std::to_string(rows));
    EXPECT_EQ(f[5], f[2] == "none" ? "1" : "0") << line;
    healthy += f[5] == "1";
    VelocityStream stream;
    const Status read = ReadStreamCsv(dir_one + "/" + f[4], &stream);
    ASSERT_TRUE(read.ok()) << read.message();
    EXPECT_TRUE(stream.has_label());
  }
  EXPECT_EQ(rows, 10);
  EXPECT_EQ(healthy, 2);
  EXPECT_EQ(one.crashed + one.flyaway, 0);
}

TEST(CampaignTest, PaperCampaignHasTwentyMinutesOverThreeRates) {
  CampaignConfig campaign;
  const Status status = LoadCampaign(
      testing::SourcePath("configs/campaigns/paper.yaml"), &campaign);
  ASSERT_TRUE(status.ok()) << status.message();
  EXPECT_GE(campaign.TotalDuration(), 20 * 60.0);
  std::map<double, int> rates;
  int healthy = 0;
  for (const CampaignRun& run : campaign.runs) {
    ++rates[run.rate_hz];
    healthy += run.faults.empty();
  }
  EXPECT_EQ(rates.size(), 3u);
  EXPECT_GT(rates[30.0], 0);
  EXPECT_GT(rates[100.0], 0);
  EXPECT_GT(rates[200.0], 0);
  EXPECT_GT(healthy, 10);
  EXPECT_GT(static_cast<int>(campaign.runs.size()) - healthy, 30);
}

TEST(CampaignTest, BadCampaignFilesNameFileAndKey) {
  const std::string dir = TempDir("bad");
  std::filesystem::create_directories(dir);
  const std::string path = dir + "/bad.yaml";
  ASSERT_TRUE(WriteFileAtomically(
                  path,
                  "schema_version: 1\ngroups:\n  - scenarios: [x.yaml]\n"
                  "    seed: [1]\n")
                  .ok());
  CampaignConfig campaign;
  Status status = LoadCampaign(path, &campaign);
  ASSERT_FALSE(status.ok());
  EXPECT_NE(status.message().find("bad.yaml"), std::string::npos)
      << status.message();
  EXPECT_NE(status.message().find("groups[0].seed"), std::string::npos)
      << status.message();
  ASSERT_TRUE(
      WriteFileAtomically(
          path, "schema_version: 1\ngroups:\n  - scenarios: [missing.yaml]\n")
          .ok());
  status = LoadCampaign(path, &campaign);
  ASSERT_FALSE(status.ok());
  EXPECT_NE(status.message().find("missing.yaml"), std::string::npos)
      << status.message();
}

TEST(CampaignTest, IndexAndSummaryAreWrittenTogetherOrNotAtAll) {
  // GIVEN a one-run campaign whose folder already holds an index.csv, and
  // where summary.json cannot be written (a folder of that name)
  const std::string dir = TempDir("all_or_nothing");
  std::filesystem::create_directories(dir + "/out/summary.json");
  const std::string path = dir + "/one.yaml";
  const std::string hover = testing::SourcePath("configs/sim/hover.yaml");
  ASSERT_TRUE(WriteFileAtomically(path, "schema_version: 1\nname: one\n"
                                        "groups:\n  - scenarios: [" +
                                            hover +
                                            "]\n    faults: [none]\n"
                                            "    seeds: [1]\n"
                                            "    duration_s: 10\n")
                  .ok());
  ASSERT_TRUE(WriteFileAtomically(dir + "/out/index.csv", "old index\n").ok());
  CampaignConfig campaign;
  Status status = LoadCampaign(path, &campaign);
  ASSERT_TRUE(status.ok()) << status.message();
  // WHEN it runs
  CampaignOptions options;
  options.output_dir = dir + "/out";
  options.jobs = 1;
  CampaignResult result;
  status = RunCampaign(campaign, options, &result);
  // THEN it fails naming summary.json, and the old index is unchanged
  ASSERT_FALSE(status.ok());
  EXPECT_NE(status.message().find("summary.json"), std::string::npos)
      << status.message();
  std::string index;
  ASSERT_TRUE(ReadFile(dir + "/out/index.csv", &index).ok());
  EXPECT_EQ(index, "old index\n");
  // AND once the folder is gone both files are written, with the digest
  // that the written folder gives
  std::filesystem::remove_all(dir + "/out/summary.json");
  status = RunCampaign(campaign, options, &result);
  ASSERT_TRUE(status.ok()) << status.message();
  std::string recomputed;
  ASSERT_TRUE(CampaignDigest(options.output_dir, &recomputed).ok());
  EXPECT_EQ(recomputed, result.campaign_digest);
  EXPECT_TRUE(std::filesystem::is_regular_file(dir + "/out/summary.json"));
}

}  // namespace
}  // namespace lostplot::sim
