// Small helpers shared by the test suites: numeric CSV tables, temporary
// folders and running the lostplot executable.
#pragma once

#include <string>
#include <vector>

namespace lostplot::testing {

// A CSV file of numbers with a header row ('#' lines skipped).
struct CsvTable {
  std::vector<std::string> columns;
  std::vector<std::vector<double>> rows;
  // Index of `name` in columns, or -1.
  int Column(const std::string& name) const;
};

// Reads `path`; fails the calling test (ADD_FAILURE) on any error.
CsvTable ReadCsvTable(const std::string& path);

// Parses CSV text the same way.
CsvTable ParseCsvTable(const std::string& text);

// A fresh empty folder, removed with its contents on destruction.
class TempDir {
 public:
  TempDir();
  ~TempDir();
  const std::string& path() const { return path_; }
  std::string File(const std::string& name) const { return path_ + "/" + name; }

 private:
  std::string path_;
};

// The result of running a command through /bin/sh.
struct CommandResult {
  int exit_code = -1;
  std::string out;  // standard output
  std::string err;  // standard error
};

// Runs `command` with /bin/sh -c, capturing stdout and stderr.
CommandResult RunCommand(const std::string& command);

// Runs the lostplot executable with `arguments` (a shell-quoted string).
CommandResult RunLostplot(const std::string& arguments);

// Reads a whole file ("" if it cannot be read).
std::string ReadText(const std::string& path);
void WriteText(const std::string& path, const std::string& text);
bool FileExists(const std::string& path);

// The path of a file in tests/data, and of a folder in ../shared/data.
std::string TestDataPath(const std::string& name);
std::string SharedDataPath(const std::string& name);

}  // namespace lostplot::testing
