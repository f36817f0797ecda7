// The fuzz corpus seeds (tests/readers/fuzz_corpus/) parse without crashing,
// and the valid ones give velocity: a cheap regression run of the fuzz
// inputs in every test run (scripts/fuzz runs the fuzzers themselves).
#include <filesystem>

#include "reader_test_util.h"

namespace lostplot::test {
namespace {

readers::LogFormat FormatOfFolder(const std::string& name) {
  if (name == "ulog") return readers::LogFormat::kULog;
  if (name == "dataflash") return readers::LogFormat::kDataFlash;
  if (name == "ros1_bag") return readers::LogFormat::kRos1Bag;
  if (name == "mcap") return readers::LogFormat::kMcap;
  if (name == "text") return readers::LogFormat::kEurocCsv;
  if (name == "tum") return readers::LogFormat::kTumTrajectory;
  return readers::LogFormat::kUnknown;
}

TEST(FuzzCorpus, EverySeedParsesAndValidOnesGiveVelocity) {
  namespace fs = std::filesystem;
  const fs::path root = fs::path(LOSTPLOT_SOURCE_DIR) / "tests/readers/fuzz_corpus";
  ASSERT_TRUE(fs::exists(root)) << root;
  int seeds = 0, with_velocity = 0;
  for (const auto& folder : fs::directory_iterator(root)) {
    // The text targets' seeds are fuzz_smoke_test's.
    if (folder.path().filename() == "stream_csv") continue;
    const readers::LogFormat format = FormatOfFolder(folder.path().filename().string());
    ASSERT_NE(format, readers::LogFormat::kUnknown) << folder.path();
    for (const auto& file : fs::directory_iterator(folder.path())) {
      std::string data;
      ASSERT_TRUE(ReadFile(file.path().string(), &data).ok());
      ++seeds;
      readers::ReadOptions options;
      options.from_poses = format == readers::LogFormat::kTumTrajectory;
      VelocityStream s;
      std::vector<std::string> notes;
      const Status st = ReadBuffer(data, format, options, &s, &notes);
      if (st.ok() && s.size() > 0) ++with_velocity;
    }
  }
  EXPECT_GE(seeds, 10);
  EXPECT_GE(with_velocity, 8);
}

}  // namespace
}  // namespace lostplot::test
