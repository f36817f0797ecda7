// Helpers for the reader tests: temporary files and reading a buffer.
#pragma once

#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include "lostplot/base/file_io.h"
#include "lostplot/readers/log_reader.h"

namespace lostplot::test {

// A folder under the system's temporary folder, removed when destroyed.
class TempDir {
 public:
  TempDir() {
    std::string pattern = (std::filesystem::temp_directory_path() / "lostplot_readers_XXXXXX").string();
    path_ = mkdtemp(pattern.data());
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  std::string File(const std::string& name, const std::string& contents) const {
    const std::string p = path_ + "/" + name;
    EXPECT_TRUE(WriteFileAtomically(p, contents).ok());
    return p;
  }
  const std::string& path() const { return path_; }

 private:
  std::string path_;
};

// Reads velocity from the in-memory log `data` of `format`.
inline Status ReadBuffer(const std::string& data, readers::LogFormat format,
                         const readers::ReadOptions& options, VelocityStream* stream,
                         std::vector<std::string>* notes,
                         readers::LogContents* contents_out = nullptr) {
  readers::LogContents contents;
  Status status = readers::ParseLogBuffer(data, format, "test.log", options, &contents);
  if (!status.ok()) return status;
  notes->insert(notes->end(), contents.notes.begin(), contents.notes.end());
  status = readers::SelectVelocity(contents, options, stream, notes);
  if (contents_out != nullptr) *contents_out = std::move(contents);
  return status;
}

inline bool AnyContains(const std::vector<std::string>& notes, const std::string& text) {
  for (const std::string& n : notes) {
    if (n.find(text) != std::string::npos) return true;
  }
  return false;
}

}  // namespace lostplot::test
