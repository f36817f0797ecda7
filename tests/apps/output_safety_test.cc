// End-to-end tests of where the lostplot executable writes its outputs
// (issue 14; issue 20 cases 5 and 8): the atomic rename only onto regular
// files and new paths, devices and FIFOs written directly, symlinks written
// through, folders, read-only and full file systems reported with exit 5
// and the old file unchanged, modes kept, the umask honoured, concurrent
// writers never mixing, multi-output commands all-or-nothing, and outputs
// that name an input or each other refused with exit 2.
//
// Devices are private ones made with mknod in a temporary folder (never the
// system's), and file systems are small tmpfs mounts in it; both need root
// and skip with a message otherwise. Mounts are undone even when a test
// fails.
#include <gtest/gtest.h>
#include <fcntl.h>
#include <sys/mount.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/sysmacros.h>
#include <sys/un.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <random>
#include <string>
#include <thread>

#include "lostplot/base/file_io.h"
#include "lostplot/detector/stream.h"
#include "service/synthetic_streams.h"
#include "test_util.h"

namespace lostplot {
namespace {

using testing::FileExists;
using testing::ReadText;
using testing::RunCommand;
using testing::RunLostplot;
using testing::WriteText;

std::string Q(const std::string& path) { return "'" + path + "'"; }

// A 100 Hz stream of white noise, `seconds` long.
VelocityStream Noise(double seconds, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> n01(0.0, 1.0);
  VelocityStream s;
  for (int i = 0; i < static_cast<int>(seconds * 100.0); ++i) {
    s.Append(i / 100.0, 0.3 + 0.01 * n01(rng), 0.01 * n01(rng), 0.01 * n01(rng));
  }
  return s;
}

mode_t ModeOf(const std::string& path) {
  struct stat info;
  return ::lstat(path.c_str(), &info) == 0 ? info.st_mode : 0;
}

// The names in `dir` that look like a writer's temporary file.
std::string Temporaries(const std::string& dir) {
  return RunCommand("ls -a " + Q(dir) + " | grep '\\.tmp\\.' || true").out;
}

// A tmpfs mounted on a fresh folder, unmounted (lazily) on destruction.
class TmpfsMount {
 public:
  // Mounts with `options` ("size=64k"); check ok() afterwards.
  TmpfsMount(const std::string& path, const std::string& options) : path_(path) {
    ::mkdir(path.c_str(), 0755);
    if (::geteuid() != 0) {
      why_ = "not root";
    } else if (::mount("tmpfs", path.c_str(), "tmpfs", 0, options.c_str()) != 0) {
      why_ = std::string("mount -t tmpfs failed: ") + std::strerror(errno);
    } else {
      mounted_ = true;
    }
  }
  ~TmpfsMount() {
    if (mounted_) ::umount2(path_.c_str(), MNT_DETACH);
  }
  TmpfsMount(const TmpfsMount&) = delete;
  TmpfsMount& operator=(const TmpfsMount&) = delete;

  bool ok() const { return mounted_; }
  const std::string& why() const { return why_; }

  // Makes the mount read-only; false (with why()) when the kernel refuses.
  bool RemountReadOnly() {
    if (::mount("tmpfs", path_.c_str(), "tmpfs", MS_REMOUNT | MS_RDONLY,
                nullptr) != 0) {
      why_ = std::string("remount read-only failed: ") + std::strerror(errno);
      return false;
    }
    return true;
  }

 private:
  std::string path_;
  bool mounted_ = false;
  std::string why_;
};

class OutputSafetyTest : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_TRUE(WriteStreamCsv(File("in.csv"), Noise(20, 1)).ok());
    ASSERT_TRUE(WriteStreamCsv(File("in2.csv"), Noise(20, 2)).ok());
    const auto r = RunLostplot("psd -q " + Q(File("in.csv")));
    ASSERT_EQ(r.exit_code, 0) << r.err;
    expected_ = r.out;
    ASSERT_GT(expected_.size(), 100u);
  }
  std::string File(const std::string& name) const { return dir_.File(name); }
  // `lostplot psd -q in.csv -o OUT`, with a time limit against a hang.
  testing::CommandResult Psd(const std::string& out,
                             const std::string& input = "in.csv") {
    return RunCommand(std::string("timeout 120 '") + LOSTPLOT_EXE + "' psd -q " +
                      Q(File(input)) + " -o " + Q(out) + " </dev/null");
  }
  // Makes a private character device (major 1: 3 null, 7 full) at `path`.
  bool MakeDevice(const std::string& path, unsigned minor) {
    if (::mknod(path.c_str(), S_IFCHR | 0666, makedev(1, minor)) != 0) {
      why_ = std::string("mknod failed (needs root): ") + std::strerror(errno);
      return false;
    }
    return true;
  }

  testing::TempDir dir_;
  std::string expected_;
  std::string why_;
};

TEST_F(OutputSafetyTest, PrivateCharacterDeviceIsWrittenNotReplaced) {
  if (!MakeDevice(File("null"), 3)) GTEST_SKIP() << why_;
  const auto r = Psd(File("null"));
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(S_ISCHR(ModeOf(File("null")))) << "the device was replaced";
  EXPECT_EQ(Temporaries(dir_.path()), "");
}

TEST_F(OutputSafetyTest, WriteErrorOnADeviceIsReportedWithTheOsError) {
  if (!MakeDevice(File("full"), 7)) GTEST_SKIP() << why_;
  const auto r = Psd(File("full"));
  EXPECT_EQ(r.exit_code, 5) << r.err;
  EXPECT_NE(r.err.find(File("full")), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("write failed after 0 of " + std::to_string(expected_.size()) +
                       " bytes: No space left on device"),
            std::string::npos)
      << r.err;
  EXPECT_TRUE(S_ISCHR(ModeOf(File("full"))));
}

TEST_F(OutputSafetyTest, FifoIsStreamedToItsReader) {
  ASSERT_EQ(::mkfifo(File("fifo").c_str(), 0600), 0) << std::strerror(errno);
  std::string got;
  std::thread reader([&] {
    const int fd = ::open(File("fifo").c_str(), O_RDONLY);
    if (fd < 0) return;
    char buffer[4096];
    ssize_t n;
    while ((n = ::read(fd, buffer, sizeof(buffer))) > 0) got.append(buffer, n);
    ::close(fd);
  });
  const auto r = Psd(File("fifo"));
  reader.join();
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(got, expected_);
  EXPECT_TRUE(S_ISFIFO(ModeOf(File("fifo")))) << "the FIFO was replaced";
  EXPECT_EQ(Temporaries(dir_.path()), "");
}

TEST_F(OutputSafetyTest, FifoWhoseReaderLeavesIsAPartialWriteWithExit5) {
  // More than a pipe's buffer (64 KiB), so the write must wait for the
  // reader, which leaves without reading.
  ASSERT_TRUE(WriteStreamCsv(File("long.csv"), Noise(200, 3)).ok());
  ASSERT_EQ(::mkfifo(File("fifo").c_str(), 0600), 0) << std::strerror(errno);
  std::thread reader([&] {
    const int fd = ::open(File("fifo").c_str(), O_RDONLY);
    if (fd >= 0) ::close(fd);
  });
  const auto r = RunCommand(std::string("timeout 120 '") + LOSTPLOT_EXE +
                            "' psd -q --sliding --hop-s 0.01 " + Q(File("long.csv")) +
                            " -o " + Q(File("fifo")) + " </dev/null");
  reader.join();
  EXPECT_EQ(r.exit_code, 5) << r.err;
  EXPECT_NE(r.err.find("write failed after"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("Broken pipe"), std::string::npos) << r.err;
  EXPECT_TRUE(S_ISFIFO(ModeOf(File("fifo"))));
}

TEST_F(OutputSafetyTest, UnixSocketIsConnectedToAndWritten) {
  const int server = ::socket(AF_UNIX, SOCK_STREAM, 0);
  ASSERT_GE(server, 0);
  struct sockaddr_un address {};
  address.sun_family = AF_UNIX;
  const std::string path = File("sock");
  ASSERT_LT(path.size(), sizeof(address.sun_path));
  std::memcpy(address.sun_path, path.c_str(), path.size() + 1);
  ASSERT_EQ(::bind(server, reinterpret_cast<sockaddr*>(&address), sizeof(address)), 0);
  ASSERT_EQ(::listen(server, 1), 0);
  std::string got;
  std::thread reader([&] {
    const int fd = ::accept(server, nullptr, nullptr);
    if (fd < 0) return;
    char buffer[4096];
    ssize_t n;
    while ((n = ::read(fd, buffer, sizeof(buffer))) > 0) got.append(buffer, n);
    ::close(fd);
  });
  const auto r = Psd(path);
  reader.join();
  ::close(server);
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(got, expected_);
  EXPECT_TRUE(S_ISSOCK(ModeOf(path)));
}

TEST_F(OutputSafetyTest, SymlinkToAFileIsWrittenThroughAndKept) {
  WriteText(File("real.csv"), "old\n");
  ASSERT_EQ(::chmod(File("real.csv").c_str(), 0640), 0);
  ASSERT_EQ(::symlink("real.csv", File("link.csv").c_str()), 0);
  const auto r = Psd(File("link.csv"));
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(S_ISLNK(ModeOf(File("link.csv")))) << "the link was replaced";
  EXPECT_EQ(ReadText(File("real.csv")), expected_);
  EXPECT_EQ(ModeOf(File("real.csv")) & 07777, 0640u);
  EXPECT_EQ(Temporaries(dir_.path()), "");
}

TEST_F(OutputSafetyTest, SymlinkToADeviceWritesTheDevice) {
  if (!MakeDevice(File("null"), 3)) GTEST_SKIP() << why_;
  ASSERT_EQ(::mkdir(File("links").c_str(), 0755), 0);
  // A chain of two links, the second relative to its own folder.
  ASSERT_EQ(::symlink("../null", File("links/a").c_str()), 0);
  ASSERT_EQ(::symlink(File("links/a").c_str(), File("b").c_str()), 0);
  const auto r = Psd(File("b"));
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(S_ISLNK(ModeOf(File("b"))));
  EXPECT_TRUE(S_ISLNK(ModeOf(File("links/a"))));
  EXPECT_TRUE(S_ISCHR(ModeOf(File("null"))));
  EXPECT_EQ(Temporaries(dir_.path()) + Temporaries(File("links")), "");
}

TEST_F(OutputSafetyTest, DanglingSymlinkCreatesItsTarget) {
  ASSERT_EQ(::symlink("new.csv", File("dangling").c_str()), 0);
  auto r = Psd(File("dangling"));
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(S_ISLNK(ModeOf(File("dangling"))));
  EXPECT_EQ(ReadText(File("new.csv")), expected_);
  // Into a folder that does not exist: exit 5 naming the link and its target.
  ASSERT_EQ(::symlink("nowhere/x.csv", File("lost").c_str()), 0);
  r = Psd(File("lost"));
  EXPECT_EQ(r.exit_code, 5) << r.err;
  EXPECT_NE(r.err.find(File("lost") + " (symlink to " + dir_.path() +
                       "/nowhere/x.csv): cannot write: folder"),
            std::string::npos)
      << r.err;
  // A loop of links: exit 5, no hang.
  ASSERT_EQ(::symlink("loop2", File("loop1").c_str()), 0);
  ASSERT_EQ(::symlink("loop1", File("loop2").c_str()), 0);
  r = Psd(File("loop1"));
  EXPECT_EQ(r.exit_code, 5) << r.err;
  EXPECT_NE(r.err.find("too many levels of symlinks"), std::string::npos) << r.err;
}

TEST_F(OutputSafetyTest, DashIsStandardOutputForEverySingleFileOutput) {
  auto r = RunLostplot("psd -q " + Q(File("in.csv")) + " -o -");
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(r.out, expected_);
  // Another command's single output.
  r = RunLostplot("inspect " + Q(File("in.csv")) + " -o -");
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("format: stream-csv"), std::string::npos) << r.out;
  // A failing standard output (a private full device) is reported, exit 5.
  if (!MakeDevice(File("full"), 7)) GTEST_SKIP() << why_;
  r = RunCommand(std::string("'") + LOSTPLOT_EXE + "' psd -q " + Q(File("in.csv")) +
                 " -o - >" + Q(File("full")));
  EXPECT_EQ(r.exit_code, 5) << r.err;
  EXPECT_NE(r.err.find("standard output: write failed after 0 of"), std::string::npos)
      << r.err;
}

TEST_F(OutputSafetyTest, FolderOrMissingFolderIsExit5NamingThePath) {
  ASSERT_EQ(::mkdir(File("folder").c_str(), 0755), 0);
  auto r = Psd(File("folder"));
  EXPECT_EQ(r.exit_code, 5) << r.err;
  EXPECT_NE(r.err.find(File("folder") + ": cannot write: is a folder"),
            std::string::npos)
      << r.err;
  r = Psd(File("folder") + "/");
  EXPECT_EQ(r.exit_code, 5) << r.err;
  r = Psd(File("missing/out.csv"));
  EXPECT_EQ(r.exit_code, 5) << r.err;
  EXPECT_NE(r.err.find(File("missing/out.csv") + ": cannot write: folder " +
                       File("missing") + ": No such file or directory"),
            std::string::npos)
      << r.err;
  EXPECT_FALSE(FileExists(File("missing")));
}

TEST_F(OutputSafetyTest, ReadOnlyFileSystemKeepsTheOldFile) {
  TmpfsMount mount(File("ro"), "size=256k");
  if (!mount.ok()) GTEST_SKIP() << mount.why();
  WriteText(File("ro/old.csv"), "old\n");
  if (!mount.RemountReadOnly()) GTEST_SKIP() << mount.why();
  auto r = Psd(File("ro/old.csv"));
  EXPECT_EQ(r.exit_code, 5) << r.err;
  EXPECT_NE(r.err.find(File("ro/old.csv")), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("Read-only file system"), std::string::npos) << r.err;
  EXPECT_EQ(ReadText(File("ro/old.csv")), "old\n");
  r = Psd(File("ro/new.csv"));
  EXPECT_EQ(r.exit_code, 5) << r.err;
  EXPECT_FALSE(FileExists(File("ro/new.csv")));
  EXPECT_EQ(Temporaries(File("ro")), "");
}

TEST_F(OutputSafetyTest, FullFileSystemKeepsTheOldFileAndRemovesTheTemporary) {
  TmpfsMount mount(File("small"), "size=64k");
  if (!mount.ok()) GTEST_SKIP() << mount.why();
  WriteText(File("small/out.csv"), "old\n");
  // Fill what is left.
  const int fd = ::open(File("small/filler").c_str(), O_WRONLY | O_CREAT, 0644);
  ASSERT_GE(fd, 0);
  const std::string block(4096, 'x');
  while (::write(fd, block.data(), block.size()) > 0) {
  }
  ::close(fd);
  const auto r = Psd(File("small/out.csv"));
  EXPECT_EQ(r.exit_code, 5) << r.err;
  EXPECT_NE(r.err.find(File("small/out.csv")), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("No space left on device"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("the old file is unchanged"), std::string::npos) << r.err;
  EXPECT_EQ(ReadText(File("small/out.csv")), "old\n");
  EXPECT_EQ(Temporaries(File("small")), "");
}

TEST_F(OutputSafetyTest, ReplacedFileKeepsItsModeAndNewFilesFollowTheUmask) {
  WriteText(File("private.csv"), "old\n");
  ASSERT_EQ(::chmod(File("private.csv").c_str(), 0600), 0);
  WriteText(File("script.csv"), "old\n");
  ASSERT_EQ(::chmod(File("script.csv").c_str(), 0754), 0);
  EXPECT_EQ(Psd(File("private.csv")).exit_code, 0);
  EXPECT_EQ(Psd(File("script.csv")).exit_code, 0);
  EXPECT_EQ(ModeOf(File("private.csv")) & 07777, 0600u);
  EXPECT_EQ(ModeOf(File("script.csv")) & 07777, 0754u);
  EXPECT_EQ(ReadText(File("private.csv")), expected_);
  // New files: 0666 less the umask.
  for (const auto& [umask_text, mode] :
       {std::pair<std::string, mode_t>{"027", 0640}, {"022", 0644}, {"000", 0666}}) {
    const std::string out = File("new_" + umask_text + ".csv");
    const auto r = RunCommand("umask " + umask_text + " && '" + LOSTPLOT_EXE +
                              "' psd -q " + Q(File("in.csv")) + " -o " + Q(out));
    EXPECT_EQ(r.exit_code, 0) << r.err;
    EXPECT_EQ(ModeOf(out) & 07777, mode) << "umask " << umask_text;
  }
}

// The rule for two writers of one path: the last rename wins and the file is
// always one writer's whole output, never a mix; no temporary is left.
TEST_F(OutputSafetyTest, ConcurrentWritersNeverLeaveAMixedFile) {
  const auto other = RunLostplot("psd -q " + Q(File("in2.csv")));
  ASSERT_EQ(other.exit_code, 0);
  ASSERT_NE(other.out, expected_);
  const std::string out = File("shared.csv");
  auto loop = [&](const std::string& input) {
    return "for i in $(seq 12); do '" + std::string(LOSTPLOT_EXE) + "' psd -q " +
           Q(File(input)) + " -o " + Q(out) + " || exit 1; done";
  };
  std::atomic<bool> done{false};
  int exit_code = -1;
  std::thread writers([&] {
    exit_code = RunCommand("(" + loop("in.csv") + ") & a=$!; (" + loop("in2.csv") +
                           ") & b=$!; wait $a && wait $b")
                    .exit_code;
    done = true;
  });
  int reads = 0, mixed = 0;
  while (!done) {
    const std::string seen = ReadText(out);
    if (seen.empty()) continue;  // Not written yet.
    ++reads;
    if (seen != expected_ && seen != other.out) ++mixed;
  }
  writers.join();
  EXPECT_EQ(exit_code, 0);
  EXPECT_GT(reads, 0);
  EXPECT_EQ(mixed, 0) << "of " << reads << " reads";
  const std::string last = ReadText(out);
  EXPECT_TRUE(last == expected_ || last == other.out);
  EXPECT_EQ(Temporaries(dir_.path()), "");
}

// Issue 20, case 8: an output naming an input or another output is refused
// before anything runs, and nothing changes.
TEST_F(OutputSafetyTest, OutputNamingAnInputOrAnotherOutputIsExit2) {
  const std::string input = ReadText(File("in.csv"));
  auto r = Psd(File("in.csv"));
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_NE(r.err.find("-o " + File("in.csv") + " names the input " + File("in.csv")),
            std::string::npos)
      << r.err;
  // The same file by another name: a relative path, a symlink, a hard link.
  r = RunCommand("cd " + Q(dir_.path()) + " && '" + LOSTPLOT_EXE +
                 "' psd -q in.csv -o ./in.csv");
  EXPECT_EQ(r.exit_code, 2) << r.err;
  ASSERT_EQ(::symlink("in.csv", File("alias.csv").c_str()), 0);
  EXPECT_EQ(Psd(File("alias.csv")).exit_code, 2);
  ASSERT_EQ(::link(File("in.csv").c_str(), File("hard.csv").c_str()), 0);
  EXPECT_EQ(Psd(File("hard.csv")).exit_code, 2);
  EXPECT_EQ(ReadText(File("in.csv")), input);
  // calibrate -o onto an input.
  r = RunLostplot("calibrate -q " + Q(File("in.csv")) + " -o " + Q(File("in.csv")));
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_EQ(ReadText(File("in.csv")), input);
  // detect -o onto its config; -o X --json X. (A config is needed: make one.)
  ASSERT_TRUE(WriteStreamCsv(File("long.csv"), Noise(60, 4)).ok());
  r = RunLostplot("calibrate -q " + Q(File("long.csv")) + " -o " + Q(File("c.yaml")));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::string config = ReadText(File("c.yaml"));
  r = RunLostplot("detect -q " + Q(File("long.csv")) + " --config " + Q(File("c.yaml")) +
                  " -o " + Q(File("c.yaml")));
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_NE(r.err.find("names the --config"), std::string::npos) << r.err;
  EXPECT_EQ(ReadText(File("c.yaml")), config);
  r = RunLostplot("detect -q " + Q(File("long.csv")) + " --config " + Q(File("c.yaml")) +
                  " -o " + Q(File("x.out")) + " --json " + Q(File("x.out")));
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_NE(r.err.find("name the same file"), std::string::npos) << r.err;
  EXPECT_FALSE(FileExists(File("x.out")));
  // Two outputs on standard output.
  r = RunLostplot("detect -q " + Q(File("long.csv")) + " --config " + Q(File("c.yaml")) +
                  " --json -");
  EXPECT_EQ(r.exit_code, 2) << r.err;
  // Two outputs to one character device are fine (a private null device).
  if (!MakeDevice(File("null"), 3)) GTEST_SKIP() << why_;
  r = RunLostplot("detect -q " + Q(File("long.csv")) + " --config " + Q(File("c.yaml")) +
                  " -o " + Q(File("null")) + " --json " + Q(File("null")));
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(S_ISCHR(ModeOf(File("null"))));
}

// Issue 20, case 5: a multi-output command whose last output cannot be
// written replaces none of them.
TEST_F(OutputSafetyTest, MultiOutputCommandsAreAllOrNothing) {
  TmpfsMount mount(File("ro"), "size=64k");
  if (!mount.ok()) GTEST_SKIP() << mount.why();
  if (!mount.RemountReadOnly()) GTEST_SKIP() << mount.why();
  // A config and a labelled flight for evaluate.
  ASSERT_TRUE(WriteStreamCsv(File("long.csv"), Noise(60, 4)).ok());
  auto r = RunLostplot("calibrate -q " + Q(File("long.csv")) + " -o " + Q(File("c.yaml")));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  VelocityStream labelled = Noise(60, 5);
  labelled.label.assign(labelled.size(), kLabelHealthy);
  for (std::size_t i = 3000; i < 4000; ++i) {
    labelled.label[i] = kLabelFaulty;
    labelled.vx_mps[i] += 0.2 * std::sin(0.9 * static_cast<double>(i));
  }
  ASSERT_TRUE(WriteStreamCsv(File("labelled.csv"), labelled).ok());
  WriteText(File("curve.csv"), "old curve\n");
  r = RunLostplot("evaluate -q " + Q(File("labelled.csv")) + " --config " +
                  Q(File("c.yaml")) + " --pr-curve " + Q(File("curve.csv")) +
                  " --json " + Q(File("ro/m.json")));
  EXPECT_EQ(r.exit_code, 5) << r.err;
  EXPECT_NE(r.err.find(File("ro/m.json")), std::string::npos) << r.err;
  EXPECT_EQ(ReadText(File("curve.csv")), "old curve\n");
  // The same with both writable: both written.
  r = RunLostplot("evaluate -q " + Q(File("labelled.csv")) + " --config " +
                  Q(File("c.yaml")) + " --pr-curve " + Q(File("curve.csv")) +
                  " --json " + Q(File("m.json")));
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(ReadText(File("curve.csv")).rfind("threshold,precision,recall\n", 0), 0u);
  EXPECT_NE(ReadText(File("m.json")).find("\"pr_auc\""), std::string::npos);
  // label --consensus with an unwritable third output.
  for (int k = 0; k < 3; ++k) {
    ASSERT_TRUE(WriteStreamCsv(File("e" + std::to_string(k) + ".csv"),
                               Noise(20, 10 + k)).ok());
  }
  WriteText(File("l0.csv"), "old 0\n");
  WriteText(File("l1.csv"), "old 1\n");
  r = RunLostplot("label -q --consensus " + Q(File("e0.csv")) + " " + Q(File("e1.csv")) +
                  " " + Q(File("e2.csv")) + " -o " + Q(File("l0.csv")) + " -o " +
                  Q(File("l1.csv")) + " -o " + Q(File("ro/l2.csv")));
  EXPECT_EQ(r.exit_code, 5) << r.err;
  EXPECT_EQ(ReadText(File("l0.csv")), "old 0\n");
  EXPECT_EQ(ReadText(File("l1.csv")), "old 1\n");
  EXPECT_EQ(Temporaries(dir_.path()), "");
}

// serve --learn: the commit writes the statistics and the learned config
// together; when the learned config cannot be written the old statistics
// stay (they were written first, and replaced alone, before).
TEST_F(OutputSafetyTest, ServeCommitWritesStatisticsAndLearnedConfigTogether) {
  TmpfsMount mount(File("ro"), "size=64k");
  if (!mount.ok()) GTEST_SKIP() << mount.why();
  WriteText(File("ro/learned.yaml"), "old learned config\n");
  if (!mount.RemountReadOnly()) GTEST_SKIP() << mount.why();
  testing::SyntheticSpec spec;
  spec.rate_hz = 200.0;
  spec.duration_s = 90.0;
  spec.seed = 6;
  ASSERT_TRUE(WriteStreamCsv(File("healthy.csv"), testing::MakeSyntheticStream(spec)).ok());
  auto r = RunLostplot("calibrate -q " + Q(File("healthy.csv")) + " --name a -o " +
                       Q(File("a.yaml")));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  spec.duration_s = 80.0;
  spec.seed = 41;
  const VelocityStream flight = testing::MakeSyntheticStream(spec);
  std::string input;
  for (std::size_t i = 0; i < flight.size(); ++i) input += testing::ServiceLine("a", flight, i);
  WriteText(File("in.txt"), input);
  auto serve = [&](const std::string& learned) {
    WriteText(File("service.yaml"),
              "schema_version: 1\ninput:\n  on_full: block\nestimators:\n  - name: a\n"
              "    config: a.yaml\n    learned_config: " + learned +
                  "\n    stale_timeout_s: 60\n    learn:\n      enabled: true\n"
                  "      stats: a.stats\n");
    return RunCommand(std::string("'") + LOSTPLOT_EXE + "' serve --learn --config " +
                      Q(File("service.yaml")) + " < " + Q(File("in.txt")));
  };
  WriteText(File("a.stats"), "old statistics\n");
  r = serve("ro/learned.yaml");
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.err.find("Read-only file system"), std::string::npos) << r.err;
  EXPECT_EQ(ReadText(File("a.stats")), "old statistics\n");
  EXPECT_EQ(ReadText(File("ro/learned.yaml")), "old learned config\n");
  EXPECT_EQ(Temporaries(dir_.path()), "");
  // Both writable: both written.
  r = serve("learned.yaml");
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(ReadText(File("learned.yaml")).find("schema_version"), std::string::npos);
  EXPECT_NE(ReadText(File("a.stats")), "old statistics\n");
}

}  // namespace
}  // namespace lostplot
