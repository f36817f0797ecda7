// Tests of the output writer (lostplot/base/file_io.h) called directly:
// all-or-nothing multi-output writes, the checks on output paths, threads
// writing one path, and outputs written as they are made (StreamedOutput). The command-line cases (devices, FIFOs, mounts)
// are in tests/apps/output_safety_test.cc.
#include "lostplot/base/file_io.h"

#include <gtest/gtest.h>
#include <sys/stat.h>
#include <sys/sysmacros.h>
#include <unistd.h>

#include <atomic>
#include <memory>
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
// The names in `dir` that look like a writer's temporary file.
int Temporaries(const testing::TempDir& dir) {
  return std::stoi(testing::RunCommand("ls -a '" + dir.path() +
                                       "' | grep -c '\\.tmp\\.' || true")
                       .out);
}

TEST(FileIoTest, StreamedOutputReplacesTheFileOnlyAtCommit) {
  testing::TempDir dir;
  const std::string path = dir.File("rows.csv");
  WriteText(path, "old\n");
  ASSERT_EQ(::chmod(path.c_str(), 0640), 0);
  std::unique_ptr<StreamedOutput> out;
  ASSERT_TRUE(StreamedOutput::Open(path, &out).ok());
  EXPECT_EQ(Temporaries(dir), 1);
  // Small pieces and pieces over the block size, 5 MB in all.
  std::string expected;
  for (int i = 0; i < 2000; ++i) {
    const std::string piece(i % 100 == 0 ? (1 << 20) + 7 : 1500 + i, 'a' + i % 26);
    ASSERT_TRUE(out->Write(piece).ok());
    expected += piece;
  }
  EXPECT_EQ(out->bytes(), expected.size());
  // Most of it is in the temporary file already; the target is untouched.
  EXPECT_EQ(ReadText(path), "old\n");
  ASSERT_TRUE(out->Commit().ok());
  EXPECT_EQ(ReadText(path), expected);
  struct stat info;
  ASSERT_EQ(::stat(path.c_str(), &info), 0);
  EXPECT_EQ(info.st_mode & 07777, 0640u);
  EXPECT_EQ(Temporaries(dir), 0);
  EXPECT_EQ(out->Write("more").code(), StatusCode::kOutputError);
  EXPECT_EQ(out->Commit().code(), StatusCode::kOutputError);
}

TEST(FileIoTest, StreamedOutputNotCommittedLeavesNothing) {
  testing::TempDir dir;
  const std::string path = dir.File("rows.csv");
  WriteText(path, "old\n");
  {
    std::unique_ptr<StreamedOutput> out;
    ASSERT_TRUE(StreamedOutput::Open(path, &out).ok());
    ASSERT_TRUE(out->Write(std::string(3 << 20, 'x')).ok());
  }
  EXPECT_EQ(ReadText(path), "old\n");
  EXPECT_EQ(Temporaries(dir), 0);
  {
    std::unique_ptr<StreamedOutput> out;
    ASSERT_TRUE(StreamedOutput::Open(dir.File("new.csv"), &out).ok());
    ASSERT_TRUE(out->Write("rows\n").ok());
  }
  EXPECT_FALSE(testing::FileExists(dir.File("new.csv")));
  EXPECT_EQ(Temporaries(dir), 0);
  // Flushed (on disk, only the rename left) but not committed: the same.
  {
    std::unique_ptr<StreamedOutput> out;
    ASSERT_TRUE(StreamedOutput::Open(path, &out).ok());
    ASSERT_TRUE(out->Write("new\n").ok());
    ASSERT_TRUE(out->Flush().ok());
    EXPECT_EQ(out->Write("late").code(), StatusCode::kOutputError);
  }
  EXPECT_EQ(ReadText(path), "old\n");
  EXPECT_EQ(Temporaries(dir), 0);
  // A missing folder or a folder is an output error naming the path, at Open.
  std::unique_ptr<StreamedOutput> out;
  const Status missing = StreamedOutput::Open(dir.File("no/x.csv"), &out);
  EXPECT_EQ(missing.code(), StatusCode::kOutputError);
  EXPECT_NE(missing.message().find(dir.File("no/x.csv")), std::string::npos);
  EXPECT_EQ(StreamedOutput::Open(dir.path(), &out).code(),
            StatusCode::kOutputError);
}

// A FIFO cannot be taken back: its reader gets the whole text at Commit.
TEST(FileIoTest, StreamedOutputToAFifoIsWrittenAtCommit) {
  testing::TempDir dir;
  const std::string fifo = dir.File("pipe");
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  std::unique_ptr<StreamedOutput> out;
  ASSERT_TRUE(StreamedOutput::Open(fifo, &out).ok());
  const std::string text((2 << 20) + 3, 'x');
  ASSERT_TRUE(out->Write(text).ok());
  std::string got;
  std::thread reader([&] { got = ReadText(fifo); });
  EXPECT_TRUE(out->Commit().ok());
  reader.join();
  EXPECT_EQ(got, text);
}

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
