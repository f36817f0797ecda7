// Tests of the output writer (lostplot/base/file_io.h) called directly:
// all-or-nothing multi-output writes, the checks on output paths, and
// threads writing one path. The command-line cases (devices, FIFOs, mounts)
// are in tests/apps/output_safety_test.cc.
#include "lostplot/base/file_io.h"

#include <gtest/gtest.h>
#include <sys/stat.h>
#include <sys/sysmacros.h>
#include <unistd.h>

#include <atomic>
#include <string>
#include <thread>
#include <vector>

#include "test_util.h"

namespace lostplot {
namespace {

using testing::ReadText;
using testing::WriteText;

TEST(FileIoTest, WritesAndReplacesAWholeFile) {
  testing::TempDir dir;
  ASSERT_TRUE(WriteFileAtomically(dir.File("a.txt"), "first").ok());
  ASSERT_TRUE(WriteFileAtomically(dir.File("a.txt"), "second").ok());
  EXPECT_EQ(ReadText(dir.File("a.txt")), "second");
  std::string back;
  ASSERT_TRUE(ReadFile(dir.File("a.txt"), &back).ok());
  EXPECT_EQ(back, "second");
}

TEST(FileIoTest, MultiOutputFailureBeforeTheRenamesChangesNothing) {
  testing::TempDir dir;
  WriteText(dir.File("a.txt"), "old a");
  const Status s = WriteFilesAtomically(
      {{dir.File("a.txt"), "new a"}, {dir.File("no/b.txt"), "new b"}});
  EXPECT_EQ(s.code(), StatusCode::kOutputError);
  EXPECT_NE(s.message().find(dir.File("no/b.txt")), std::string::npos) << s.message();
  EXPECT_EQ(ReadText(dir.File("a.txt")), "old a");
  ASSERT_TRUE(WriteFilesAtomically(
                  {{dir.File("a.txt"), "new a"}, {dir.File("b.txt"), "new b"}})
                  .ok());
  EXPECT_EQ(ReadText(dir.File("a.txt")), "new a");
  EXPECT_EQ(ReadText(dir.File("b.txt")), "new b");
}

TEST(FileIoTest, TwoOutputsOfOneFileAreRefused) {
  testing::TempDir dir;
  const Status s = WriteFilesAtomically(
      {{dir.File("a.txt"), "1"}, {dir.path() + "/./a.txt", "2"}});
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_FALSE(testing::FileExists(dir.File("a.txt")));
}

TEST(FileIoTest, CheckOutputPathsNamesTheClash) {
  testing::TempDir dir;
  WriteText(dir.File("in.csv"), "t,vx,vy,vz\n");
  ASSERT_EQ(::symlink("in.csv", dir.File("link.csv").c_str()), 0);
  // Onto an input, through a symlink.
  Status s = CheckOutputPaths({{"input", dir.File("in.csv")}},
                              {{"-o", dir.File("link.csv")}});
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(s.message(), "-o " + dir.File("link.csv") + " names the input " +
                             dir.File("in.csv") + "; refusing to overwrite an input");
  // Two new outputs of one path.
  s = CheckOutputPaths({}, {{"-o", dir.File("x")}, {"--json", dir.File("x")}});
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("name the same file"), std::string::npos);
  // Two outputs on standard output.
  s = CheckOutputPaths({}, {{"-o", "-"}, {"--json", "-"}});
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  // A folder as an output: the output error it would be, before any work.
  s = CheckOutputPaths({}, {{"-o", dir.path()}});
  EXPECT_EQ(s.code(), StatusCode::kOutputError);
  // Distinct paths, stdin and stdout, empty (not asked for).
  EXPECT_TRUE(CheckOutputPaths({{"input", "-"}, {"input", dir.File("in.csv")}},
                               {{"-o", "-"}, {"--json", dir.File("s.json")}, {"--c", ""}})
                  .ok());
  EXPECT_FALSE(testing::FileExists(dir.File("s.json")));
  // One character device twice (a private null device; mknod needs root).
  if (::mknod(dir.File("null").c_str(), S_IFCHR | 0666, makedev(1, 3)) != 0) {
    GTEST_SKIP() << "mknod failed (needs root); the device case is not checked";
  }
  EXPECT_TRUE(CheckOutputPaths({}, {{"--a", dir.File("null")}, {"--b", dir.File("null")}})
                  .ok());
}

// Threads writing one path, each many times, while another reads it: every
// read is one writer's whole text; the last rename wins.
TEST(FileIoTest, ConcurrentWritersLeaveOneWholeFile) {
  testing::TempDir dir;
  const std::string path = dir.File("shared.txt");
  std::vector<std::string> texts;
  for (int k = 0; k < 4; ++k) texts.push_back(std::string(50000 + k, 'a' + k));
  std::atomic<int> running{static_cast<int>(texts.size())};
  std::atomic<int> failures{0};
  std::vector<std::thread> writers;
  for (const std::string& text : texts) {
    writers.emplace_back([&, text] {
      for (int i = 0; i < 25; ++i) {
        if (!WriteFileAtomically(path, text).ok()) ++failures;
      }
      --running;
    });
  }
  int reads = 0, mixed = 0;
  while (running > 0) {
    const std::string seen = ReadText(path);
    if (seen.empty()) continue;
    ++reads;
    bool whole = false;
    for (const std::string& text : texts) whole = whole || seen == text;
    if (!whole) ++mixed;
  }
  for (std::thread& t : writers) t.join();
  EXPECT_EQ(failures, 0);
  EXPECT_EQ(mixed, 0) << "of " << reads << " reads";
  const auto ls = testing::RunCommand("ls -a '" + dir.path() + "'");
  EXPECT_EQ(ls.out.find(".tmp."), std::string::npos) << ls.out;
}

}  // namespace
}  // namespace lostplot
