// Whole-file reading and the one output writer of lostplot.
//
// Every file the tool writes goes through WriteFileAtomically,
// WriteFilesAtomically or, for an output written as it is made,
// StreamedOutput. What happens depends on what the path names:
//   - a regular file or a path that does not exist yet: the data goes to a
//     temporary file beside the target (name + ".tmp." + random), which is
//     flushed and then renamed over it. A replaced file keeps its mode (and
//     its owner where the process may set it); a new file gets 0666 less the
//     umask, as any program's output does. (A replaced file with other hard
//     links is replaced under this name only; its ACLs and extended
//     attributes are not copied.)
//   - a character device, FIFO or socket: written directly, streamed, with
//     no temporary file (a FIFO's open waits for a reader, as `>` does).
//   - a symlink: written through to its target, following the chain; the
//     link stays. A dangling link creates its target (as `>` does).
//   - "-": standard output (file descriptor 1, after flushing stdout).
//   - a folder, a block device, or a path whose folder is missing: an
//     output error naming the path; nothing is written.
// Two processes writing the same path: the last rename wins, and the file
// is always one writer's whole output, never a mix (each writer has its own
// temporary file). A write error (a full disk) removes the temporary file
// and leaves the old file as it was; a failed or partial write to a device,
// FIFO or standard output is reported with the bytes written.
#pragma once

#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "lostplot/base/status.h"

namespace lostplot {

// Reads all of `path` into `contents`. "-" is not special here.
Status ReadFile(const std::string& path, std::string* contents);

// Reads all of standard input (file descriptor 0) into `contents`, without
// /dev/stdin (a bare chroot or container may have no /dev/fd). Errors name
// "standard input".
Status ReadStandardInput(std::string* contents);

// Writes `contents` to `path` whole or not at all, as the file comment says.
// Returns an output error (StatusCode::kOutputError) naming the path and the
// OS error on failure. Thread-safe; blocks while a FIFO has no reader.
Status WriteFileAtomically(const std::string& path, std::string_view contents);

// One output of a multi-output write. `contents` must outlive the call.
struct OutputFile {
  std::string path;
  std::string_view contents;
};

// Writes several outputs all-or-nothing: every file output is written to its
// temporary file first, then the streamed outputs (devices, FIFOs, "-") are
// written in order, and only when all of that succeeded are the temporary
// files renamed into place. On a failure before the renames no file output
// changed. (A rename failing midway, which needs the folder to vanish or
// turn read-only between two renames, is reported naming the outputs
// already replaced.) Two outputs naming the same file are refused.
Status WriteFilesAtomically(const std::vector<OutputFile>& outputs);

// One output written as it is produced, whole or not at all, in memory that
// does not grow with it: to a file (or a path that does not exist yet) the
// text goes to the temporary file beside it as it comes, in blocks of about
// 1 MiB, and Commit renames it over the target, exactly as
// WriteFileAtomically does (the mode kept, the umask for new files). A
// character device, FIFO, socket or standard output cannot be taken back,
// so its text is held in memory and written at Commit (as
// WriteFileAtomically writes it). Destroyed without a successful Commit
// (an error, an input that turned out bad), the temporary file is removed
// and the target is unchanged. Not thread-safe; one object per output.
class StreamedOutput {
 public:
  // Resolves `path` ("-" is standard output) and, for a file, creates its
  // temporary file. Output errors name the path and the OS error.
  static Status Open(const std::string& path,
                     std::unique_ptr<StreamedOutput>* output);
  ~StreamedOutput();
  StreamedOutput(const StreamedOutput&) = delete;
  StreamedOutput& operator=(const StreamedOutput&) = delete;

  // Appends `text`. After an error every later call fails with the same
  // error and nothing more is written.
  Status Write(std::string_view text);
  // Writes what is left and flushes the temporary file to disk, so that
  // only the rename is left for Commit (a command with a second output
  // writes it in between). Optional; a stream has nothing to flush.
  Status Flush();
  // Flush, then renames the temporary file over the target; for a stream,
  // writes the held text. Once only.
  Status Commit();
  // Bytes given to Write so far.
  std::size_t bytes() const;

 private:
  struct State;
  explicit StreamedOutput(std::unique_ptr<State> state);
  std::unique_ptr<State> state_;
};

// One path of a command, for CheckOutputPaths: the option that gave it
// ("-o", "--json", "input") and the path.
struct NamedPath {
  std::string option;
  std::string path;
};

// Refuses (StatusCode::kInvalidArgument) an output that names one of the
// inputs or another output: the same file after following symlinks, hard
// links included, or the same new path in the same folder; two outputs to
// "-". Character devices (/dev/null for two outputs) are never refused.
// Empty paths are skipped; inputs that do not exist are left to the readers.
// Nothing is written or created.
Status CheckOutputPaths(const std::vector<NamedPath>& inputs,
                        const std::vector<NamedPath>& outputs);

}  // namespace lostplot
