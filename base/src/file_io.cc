#include "lostplot/base/file_io.h"

#include <fcntl.h>
#include <pthread.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <time.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstdint>
#include <cstdio>
#include <cstring>

namespace lostplot {

namespace {

// Appends the rest of `file` to `contents`; false on a read error.
bool ReadRest(std::FILE* file, std::string* contents) {
  char buffer[1 << 16];
  std::size_t got;
  while ((got = std::fread(buffer, 1, sizeof(buffer), file)) > 0) {
    contents->append(buffer, got);
  }
  return std::ferror(file) == 0;
}

}  // namespace

Status ReadFile(const std::string& path, std::string* contents) {
  std::FILE* file = std::fopen(path.c_str(), "rb");
  if (file == nullptr) {
    return Status::Input(path + ": cannot open: " + std::strerror(errno));
  }
  contents->clear();
  if (std::fseek(file, 0, SEEK_END) == 0) {
    const long size = std::ftell(file);
    if (size > 0) contents->reserve(static_cast<std::size_t>(size));
    std::fseek(file, 0, SEEK_SET);
  }
  const bool ok = ReadRest(file, contents);
  std::fclose(file);
  if (!ok) return Status::Input(path + ": read error");
  return Status::Ok();
}

Status ReadStandardInput(std::string* contents) {
  contents->clear();
  if (!ReadRest(stdin, contents)) {
    return Status::Input(std::string("standard input: read error: ") + std::strerror(errno));
  }
  return Status::Ok();
}


namespace {

// What an output path names, after following symlinks.
enum class TargetKind {
  kStdout,   // "-".
  kMissing,  // Nothing yet; the folder exists.
  kRegular,  // A regular file, replaced by rename.
  kStream,   // A character device or FIFO, written directly.
  kSocket,   // A Unix socket, connected to and written directly.
};

struct Target {
  std::string shown;  // The path as given, for messages.
  std::string path;   // The path written (symlinks followed).
  TargetKind kind = TargetKind::kMissing;
  struct stat info {};  // Of `path` when it exists.
};

bool IsFileKind(TargetKind kind) {
  return kind == TargetKind::kMissing || kind == TargetKind::kRegular;
}

std::string Errno() { return std::strerror(errno); }

// The folder part of `path` ("." for a bare name).
std::string Folder(const std::string& path) {
  const std::size_t slash = path.find_last_of('/');
  if (slash == std::string::npos) return ".";
  if (slash == 0) return "/";
  return path.substr(0, slash);
}

std::string BaseName(const std::string& path) {
  const std::size_t slash = path.find_last_of('/');
  return slash == std::string::npos ? path : path.substr(slash + 1);
}

// The path as given, plus where its symlinks led when that differs.
std::string Shown(const std::string& given, const std::string& resolved) {
  if (given == resolved) return given;
  return given + " (symlink to " + resolved + ")";
}

// Classifies `given`, following symlinks (at most 40, as the kernel does).
Status ResolveTarget(const std::string& given, Target* target) {
  target->shown = given;
  if (given == "-") {
    target->kind = TargetKind::kStdout;
    return Status::Ok();
  }
  if (given.empty()) return Status::Output("an output path is empty");
  if (given.back() == '/') {
    return Status::Output(given + ": cannot write: names a folder");
  }
  std::string path = given;
  for (int hops = 0; hops < 40; ++hops) {
    struct stat info;
    if (::lstat(path.c_str(), &info) != 0) {
      if (errno != ENOENT) {
        return Status::Output(Shown(given, path) + ": cannot write: " + Errno());
      }
      // A new file: its folder must exist.
      const std::string folder = Folder(path);
      struct stat folder_info;
      if (::stat(folder.c_str(), &folder_info) != 0) {
        return Status::Output(Shown(given, path) + ": cannot write: folder " +
                              folder + ": " + Errno());
      }
      if (!S_ISDIR(folder_info.st_mode)) {
        return Status::Output(Shown(given, path) + ": cannot write: " + folder +
                              " is not a folder");
      }
      target->path = path;
      target->kind = TargetKind::kMissing;
      return Status::Ok();
    }
    if (S_ISLNK(info.st_mode)) {
      // Written through: the link's target, relative to the link's folder.
      std::string link(static_cast<std::size_t>(info.st_size) + 256, '\0');
      const ssize_t n = ::readlink(path.c_str(), link.data(), link.size());
      if (n < 0) {
        return Status::Output(Shown(given, path) + ": cannot read the symlink: " +
                              Errno());
      }
      link.resize(static_cast<std::size_t>(n));
      path = (!link.empty() && link[0] == '/') ? link : Folder(path) + "/" + link;
      continue;
    }
    target->path = path;
    target->info = info;
    if (S_ISREG(info.st_mode)) {
      target->kind = TargetKind::kRegular;
    } else if (S_ISCHR(info.st_mode) || S_ISFIFO(info.st_mode)) {
      target->kind = TargetKind::kStream;
    } else if (S_ISSOCK(info.st_mode)) {
      target->kind = TargetKind::kSocket;
    } else if (S_ISDIR(info.st_mode)) {
      return Status::Output(Shown(given, path) + ": cannot write: is a folder");
    } else if (S_ISBLK(info.st_mode)) {
      return Status::Output(Shown(given, path) +
                            ": cannot write: is a block device (refused)");
    } else {
      return Status::Output(Shown(given, path) +
                            ": cannot write: not a file, device, FIFO or socket");
    }
    return Status::Ok();
  }
  return Status::Output(given + ": cannot write: too many levels of symlinks");
}

// Where a target lands on disk: device and inode of the file, or of its
// folder plus its name when the file does not exist yet.
struct Identity {
  dev_t dev = 0;
  ino_t ino = 0;
  std::string name;  // Only for a missing file.
  bool operator==(const Identity& o) const {
    return dev == o.dev && ino == o.ino && name == o.name;
  }
};

// False when the target has no identity worth comparing (a character
// device, or standard output that is not a regular file).
bool Identify(const Target& target, Identity* id) {
  struct stat info;
  switch (target.kind) {
    case TargetKind::kStdout:
      if (::fstat(STDOUT_FILENO, &info) != 0 || !S_ISREG(info.st_mode)) {
        return false;
      }
      break;
    case TargetKind::kMissing:
      if (::stat(Folder(target.path).c_str(), &info) != 0) return false;
      id->name = BaseName(target.path);
      break;
    default:
      if (S_ISCHR(target.info.st_mode)) return false;
      info = target.info;
  }
  id->dev = info.st_dev;
  id->ino = info.st_ino;
  return true;
}

// A name no other writer (thread or process) picks at the same moment.
std::string RandomSuffix() {
  static std::atomic<std::uint64_t> counter{0};
  struct timespec now;
  ::clock_gettime(CLOCK_REALTIME, &now);
  // splitmix64 of pid, time and a per-process counter.
  std::uint64_t x = (static_cast<std::uint64_t>(::getpid()) << 40) ^
                    static_cast<std::uint64_t>(now.tv_nsec) ^
                    (static_cast<std::uint64_t>(now.tv_sec) << 20) ^
                    (counter.fetch_add(1) * 0x9E3779B97F4A7C15ull);
  x ^= x >> 30;
  x *= 0xBF58476D1CE4E5B9ull;
  x ^= x >> 27;
  x *= 0x94D049BB133111EBull;
  x ^= x >> 31;
  static const char kDigits[] =
      "0123456789abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ";
  std::string suffix(10, '0');
  for (char& c : suffix) {
    c = kDigits[x % 62];
    x /= 62;
  }
  return suffix;
}

// Blocks SIGPIPE in this thread while alive, so that writing to a FIFO or
// socket whose reader left fails with EPIPE instead of killing the process;
// a SIGPIPE raised meanwhile is consumed.
class SigpipeBlock {
 public:
  SigpipeBlock() {
    sigemptyset(&pipe_);
    sigaddset(&pipe_, SIGPIPE);
    sigset_t pending;
    sigemptyset(&pending);
    sigpending(&pending);
    was_pending_ = sigismember(&pending, SIGPIPE) == 1;
    pthread_sigmask(SIG_BLOCK, &pipe_, &old_);
  }
  ~SigpipeBlock() {
    if (!was_pending_) {
      const struct timespec zero {};
      while (sigtimedwait(&pipe_, nullptr, &zero) > 0) {
      }
    }
    pthread_sigmask(SIG_SETMASK, &old_, nullptr);
  }
  SigpipeBlock(const SigpipeBlock&) = delete;
  SigpipeBlock& operator=(const SigpipeBlock&) = delete;

 private:
  sigset_t pipe_, old_;
  bool was_pending_ = false;
};

// Writes all of `data` to `fd` (retrying short writes and EINTR); on failure
// returns false with errno set and `*written` the bytes that went out.
bool WriteAll(int fd, std::string_view data, std::size_t* written) {
  *written = 0;
  while (*written < data.size()) {
    const ssize_t n = ::write(fd, data.data() + *written, data.size() - *written);
    if (n < 0) {
      if (errno == EINTR) continue;
      return false;
    }
    if (n == 0) {
      errno = EIO;
      return false;
    }
    *written += static_cast<std::size_t>(n);
  }
  return true;
}

std::string PartialWrite(const std::string& shown, std::size_t written,
                         std::size_t size) {
  return shown + ": write failed after " + std::to_string(written) + " of " +
         std::to_string(size) + " bytes: " + Errno();
}

// Creates a new temporary file beside the target, with the replaced file's
// mode (and owner, where allowed) or the umask's. On success `*fd` is open
// for writing and `*temp` names it; on failure nothing is left.
Status CreateTemporary(const Target& target, int* fd_out, std::string* temp) {
  const std::string shown = Shown(target.shown, target.path);
  int fd = -1;
  for (int attempt = 0; attempt < 100 && fd < 0; ++attempt) {
    *temp = target.path + ".tmp." + RandomSuffix();
    // 0666 and O_CREAT: the kernel applies the umask (and default ACLs).
    fd = ::open(temp->c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0666);
    if (fd < 0 && errno != EEXIST) break;
  }
  if (fd < 0) {
    const std::string why = Errno();
    temp->clear();
    return Status::Output(shown + ": cannot create a temporary file in " +
                          Folder(target.path) + ": " + why);
  }
  if (target.kind == TargetKind::kRegular) {
    // Keep what the replaced file was: its mode, and its owner if we may.
    if (::fchmod(fd, target.info.st_mode & 07777) != 0) {
      const std::string why = Errno();
      ::close(fd);
      ::unlink(temp->c_str());
      temp->clear();
      return Status::Output(shown + ": cannot keep the mode of the replaced file: " +
                            why);
    }
    struct stat mine;
    if (::fstat(fd, &mine) == 0 && (mine.st_uid != target.info.st_uid ||
                                    mine.st_gid != target.info.st_gid)) {
      if (::fchown(fd, target.info.st_uid, target.info.st_gid) == 0) {
        ::fchmod(fd, target.info.st_mode & 07777);  // chown clears setuid.
      }
    }
  }
  *fd_out = fd;
  return Status::Ok();
}

// Flushes the temporary file `fd` to disk and closes it; on failure removes
// it (and clears `*temp`).
Status FinishTemporary(const std::string& shown, int fd, std::string* temp) {
  if (::fsync(fd) != 0) {
    const std::string why = Errno();
    ::close(fd);
    ::unlink(temp->c_str());
    temp->clear();
    return Status::Output(shown + ": flush failed: " + why +
                          " (the old file is unchanged)");
  }
  if (::close(fd) != 0) {
    const std::string why = Errno();
    ::unlink(temp->c_str());
    temp->clear();
    return Status::Output(shown + ": flush failed: " + why +
                          " (the old file is unchanged)");
  }
  return Status::Ok();
}

// Writes `contents` to a new temporary file beside the target (see
// CreateTemporary), flushed to disk. On success `*temp` names it; on
// failure nothing is left.
Status WriteTemporary(const Target& target, std::string_view contents,
                      std::string* temp) {
  const std::string shown = Shown(target.shown, target.path);
  int fd = -1;
  LOSTPLOT_RETURN_IF_ERROR(CreateTemporary(target, &fd, temp));
  std::size_t written = 0;
  if (!WriteAll(fd, contents, &written)) {
    const Status status = Status::Output(
        PartialWrite(shown, written, contents.size()) +
        " (the old file is unchanged)");
    ::close(fd);
    ::unlink(temp->c_str());
    temp->clear();
    return status;
  }
  return FinishTemporary(shown, fd, temp);
}

// Opens a character device, FIFO or socket for writing.
Status OpenStream(const Target& target, int* fd) {
  const std::string shown = Shown(target.shown, target.path);
  if (target.kind == TargetKind::kSocket) {
    struct sockaddr_un address {};
    address.sun_family = AF_UNIX;
    if (target.path.size() >= sizeof(address.sun_path)) {
      return Status::Output(shown + ": cannot connect: socket path too long");
    }
    std::memcpy(address.sun_path, target.path.c_str(), target.path.size() + 1);
    *fd = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
    if (*fd < 0) return Status::Output(shown + ": cannot connect: " + Errno());
    if (::connect(*fd, reinterpret_cast<const struct sockaddr*>(&address),
                  sizeof(address)) != 0) {
      const std::string why = Errno();
      ::close(*fd);
      return Status::Output(shown + ": cannot connect: " + why);
    }
    return Status::Ok();
  }
  // No O_CREAT and no O_TRUNC: the device or FIFO is written as it is.
  *fd = ::open(target.path.c_str(), O_WRONLY | O_CLOEXEC | O_NOCTTY | O_NOFOLLOW);
  if (*fd < 0) return Status::Output(shown + ": cannot open: " + Errno());
  struct stat info;
  if (::fstat(*fd, &info) != 0 ||
      !(S_ISCHR(info.st_mode) || S_ISFIFO(info.st_mode))) {
    ::close(*fd);
    return Status::Output(shown + ": changed while being opened; not written");
  }
  return Status::Ok();
}

// Writes `contents` straight to a device, FIFO, socket or standard output.
Status WriteStream(const Target& target, std::string_view contents) {
  const std::string shown = target.kind == TargetKind::kStdout
                                ? std::string("standard output")
                                : Shown(target.shown, target.path);
  std::size_t written = 0;
  if (target.kind == TargetKind::kStdout) {
    // After what the program already printed; SIGPIPE keeps its usual
    // meaning here (`lostplot ... | head` ends quietly).
    std::fflush(stdout);
    if (!WriteAll(STDOUT_FILENO, contents, &written)) {
      return Status::Output(PartialWrite(shown, written, contents.size()));
    }
    return Status::Ok();
  }
  int fd = -1;
  Status status = OpenStream(target, &fd);
  if (!status.ok()) return status;
  bool ok;
  int error = 0;
  {
    const SigpipeBlock block;
    ok = WriteAll(fd, contents, &written);
    error = errno;  // Before the block's clean-up sets its own.
  }
  if (!ok) {
    errno = error;
    status = Status::Output(PartialWrite(shown, written, contents.size()));
    ::close(fd);
    return status;
  }
  if (::close(fd) != 0) {
    return Status::Output(shown + ": close failed after writing: " + Errno());
  }
  return Status::Ok();
}

}  // namespace

Status WriteFileAtomically(const std::string& path, std::string_view contents) {
  return WriteFilesAtomically({OutputFile{path, contents}});
}

Status WriteFilesAtomically(const std::vector<OutputFile>& outputs) {
  // What each path names; nothing is touched yet.
  std::vector<Target> targets(outputs.size());
  for (std::size_t i = 0; i < outputs.size(); ++i) {
    Status status = ResolveTarget(outputs[i].path, &targets[i]);
    if (!status.ok()) return status;
  }
  for (std::size_t i = 0; i < targets.size(); ++i) {
    Identity a;
    if (!Identify(targets[i], &a)) continue;
    for (std::size_t j = i + 1; j < targets.size(); ++j) {
      Identity b;
      if (Identify(targets[j], &b) && a == b) {
        return Status::Invalid("outputs " + outputs[i].path + " and " +
                               outputs[j].path + " name the same file");
      }
    }
  }
  // Every file output to its temporary file first.
  std::vector<std::string> temps(outputs.size());
  auto discard = [&temps](std::size_t from) {
    for (std::size_t i = from; i < temps.size(); ++i) {
      if (!temps[i].empty()) ::unlink(temps[i].c_str());
    }
  };
  for (std::size_t i = 0; i < outputs.size(); ++i) {
    if (!IsFileKind(targets[i].kind)) continue;
    const Status status =
        WriteTemporary(targets[i], outputs[i].contents, &temps[i]);
    if (!status.ok()) {
      discard(0);
      return status;
    }
  }
  // Then the streamed outputs, which cannot be taken back.
  for (std::size_t i = 0; i < outputs.size(); ++i) {
    if (IsFileKind(targets[i].kind)) continue;
    const Status status = WriteStream(targets[i], outputs[i].contents);
    if (!status.ok()) {
      discard(0);
      return status;
    }
  }
  // Only now the renames, each atomic.
  std::string replaced;
  for (std::size_t i = 0; i < outputs.size(); ++i) {
    if (temps[i].empty()) continue;
    if (std::rename(temps[i].c_str(), targets[i].path.c_str()) != 0) {
      const std::string why = Errno();
      discard(i);
      return Status::Output(
          Shown(targets[i].shown, targets[i].path) +
          ": cannot rename the temporary file: " + why +
          (replaced.empty() ? std::string(" (no output was replaced)")
                            : " (already replaced: " + replaced + ")"));
    }
    replaced += (replaced.empty() ? "" : ", ") + outputs[i].path;
  }
  return Status::Ok();
}

struct StreamedOutput::State {
  Target target;
  std::string shown;       // For messages.
  int fd = -1;             // The temporary file (file targets only).
  std::string temp;        // Its name; empty once renamed or removed.
  std::string pending;     // Not yet written (all of it for a stream).
  std::size_t bytes = 0;   // Given to Write.
  std::size_t written = 0; // Written to the temporary file.
  Status error;            // The first error; every later call returns it.
  bool committed = false;

  bool to_file() const { return IsFileKind(target.kind); }

  // Fails the output: the temporary file is removed.
  Status Fail(Status status) {
    if (fd >= 0) ::close(fd);
    fd = -1;
    if (!temp.empty()) ::unlink(temp.c_str());
    temp.clear();
    pending.clear();
    pending.shrink_to_fit();
    error = status;
    return error;
  }

  // Writes `pending` to the temporary file.
  Status Drain() {
    std::size_t done = 0;
    if (!WriteAll(fd, pending, &done)) {
      return Fail(Status::Output(shown + ": write failed after " +
                                 std::to_string(written + done) +
                                 " bytes: " + Errno() +
                                 " (the old file is unchanged)"));
    }
    written += done;
    pending.clear();
    return Status::Ok();
  }
};

StreamedOutput::StreamedOutput(std::unique_ptr<State> state)
    : state_(std::move(state)) {}

StreamedOutput::~StreamedOutput() {
  if (!state_->committed && state_->error.ok()) {
    state_->Fail(Status::Output("not committed"));
  }
}

Status StreamedOutput::Open(const std::string& path,
                            std::unique_ptr<StreamedOutput>* output) {
  auto state = std::make_unique<State>();
  LOSTPLOT_RETURN_IF_ERROR(ResolveTarget(path, &state->target));
  state->shown = Shown(state->target.shown, state->target.path);
  if (state->to_file()) {
    LOSTPLOT_RETURN_IF_ERROR(
        CreateTemporary(state->target, &state->fd, &state->temp));
  }
  output->reset(new StreamedOutput(std::move(state)));
  return Status::Ok();
}

std::size_t StreamedOutput::bytes() const { return state_->bytes; }

Status StreamedOutput::Write(std::string_view text) {
  State& s = *state_;
  if (!s.error.ok()) return s.error;
  if (s.committed || (s.to_file() && s.fd < 0)) {
    return Status::Output(s.shown + ": written after its flush");
  }
  s.bytes += text.size();
  constexpr std::size_t kBlockBytes = 1 << 20;
  if (s.to_file() && s.pending.empty() && text.size() >= kBlockBytes) {
    s.pending.assign(text);  // One copy, then straight out.
    return s.Drain();
  }
  s.pending.append(text);
  if (s.to_file() && s.pending.size() >= kBlockBytes) return s.Drain();
  return Status::Ok();
}

Status StreamedOutput::Flush() {
  State& s = *state_;
  if (!s.error.ok()) return s.error;
  if (s.committed) return Status::Output(s.shown + ": flushed after its commit");
  if (!s.to_file() || s.fd < 0) return Status::Ok();
  if (!s.pending.empty()) LOSTPLOT_RETURN_IF_ERROR(s.Drain());
  const int fd = s.fd;
  s.fd = -1;
  const Status status = FinishTemporary(s.shown, fd, &s.temp);
  if (!status.ok()) return s.Fail(status);
  return Status::Ok();
}

Status StreamedOutput::Commit() {
  State& s = *state_;
  if (!s.error.ok()) return s.error;
  if (s.committed) return Status::Output(s.shown + ": committed twice");
  if (!s.to_file()) {
    const Status status = WriteStream(s.target, s.pending);
    if (!status.ok()) return s.Fail(status);
    s.pending.clear();
    s.committed = true;
    return Status::Ok();
  }
  LOSTPLOT_RETURN_IF_ERROR(Flush());
  if (std::rename(s.temp.c_str(), s.target.path.c_str()) != 0) {
    return s.Fail(Status::Output(s.shown + ": cannot rename the temporary file: " +
                                 Errno() + " (the old file is unchanged)"));
  }
  s.temp.clear();
  s.committed = true;
  return Status::Ok();
}

Status CheckOutputPaths(const std::vector<NamedPath>& inputs,
                        const std::vector<NamedPath>& outputs) {
  std::vector<Identity> ids;
  std::vector<const NamedPath*> named;
  const NamedPath* to_stdout = nullptr;
  for (const NamedPath& output : outputs) {
    if (output.path.empty()) continue;
    Target target;
    Status status = ResolveTarget(output.path, &target);
    if (!status.ok()) return status;
    if (target.kind == TargetKind::kStdout) {
      if (to_stdout != nullptr) {
        return Status::Invalid(to_stdout->option + " - and " + output.option +
                               " - both go to standard output; give one a file");
      }
      to_stdout = &output;
    }
    Identity id;
    if (!Identify(target, &id)) continue;
    for (std::size_t k = 0; k < ids.size(); ++k) {
      if (ids[k] == id) {
        return Status::Invalid(named[k]->option + " " + named[k]->path + " and " +
                               output.option + " " + output.path +
                               " name the same file; give each output its own");
      }
    }
    ids.push_back(id);
    named.push_back(&output);
  }
  for (const NamedPath& input : inputs) {
    if (input.path.empty() || input.path == "-") continue;
    struct stat info;
    if (::stat(input.path.c_str(), &info) != 0 || S_ISCHR(info.st_mode)) continue;
    Identity id;
    id.dev = info.st_dev;
    id.ino = info.st_ino;
    for (std::size_t k = 0; k < ids.size(); ++k) {
      if (ids[k] == id) {
        return Status::Invalid(named[k]->option + " " + named[k]->path +
                               " names the " + input.option + " " + input.path +
                               "; refusing to overwrite an input");
      }
    }
  }
  return Status::Ok();
}

}  // namespace lostplot
