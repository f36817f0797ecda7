// Whole-file reading and the one output writer of lostplot.
//
// Every file the tool writes goes through WriteFileAtomically or
// WriteFilesAtomically. What happens depends on what the path names:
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
