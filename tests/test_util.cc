#include "test_util.h"

#include <gtest/gtest.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

namespace lostplot::testing {

int CsvTable::Column(const std::string& name) const {
  for (std::size_t i = 0; i < columns.size(); ++i) {
    if (columns[i] == name) return static_cast<int>(i);
  }
  return -1;
}

CsvTable ParseCsvTable(const std::string& text) {
  CsvTable table;
  std::istringstream in(text);
  std::string line;
  bool header = false;
  while (std::getline(in, line)) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty() || line[0] == '#') continue;
    std::vector<std::string> fields;
    std::stringstream fs(line);
    std::string field;
    while (std::getline(fs, field, ',')) fields.push_back(field);
    if (!line.empty() && line.back() == ',') fields.emplace_back();
    if (!header) {
      table.columns = fields;
      header = true;
      continue;
    }
    std::vector<double> row;
    for (const std::string& f : fields) {
      row.push_back(f.empty() ? std::nan("") : std::strtod(f.c_str(), nullptr));
    }
    table.rows.push_back(std::move(row));
  }
  return table;
}

CsvTable ReadCsvTable(const std::string& path) {
  std::ifstream in(path);
  if (!in) {
    ADD_FAILURE() << "cannot read " << path;
    return {};
  }
  std::stringstream buffer;
  buffer << in.rdbuf();
  return ParseCsvTable(buffer.str());
}

TempDir::TempDir() {
  std::string pattern =
      (std::filesystem::temp_directory_path() / "lostplot_test_XXXXXX").string();
  char* made = mkdtemp(pattern.data());
  path_ = made ? made : "";
}

TempDir::~TempDir() {
  std::error_code ignored;
  if (!path_.empty()) std::filesystem::remove_all(path_, ignored);
}

CommandResult RunCommand(const std::string& command) {
  TempDir dir;
  const std::string out_path = dir.File("out"), err_path = dir.File("err");
  const std::string full = "(" + command + ") >" + out_path + " 2>" + err_path;
  const int status = std::system(full.c_str());
  CommandResult result;
  result.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  result.out = ReadText(out_path);
  result.err = ReadText(err_path);
  return result;
}

CommandResult RunLostplot(const std::string& arguments) {
  return RunCommand(std::string("'") + LOSTPLOT_EXE + "' " + arguments +
                    " </dev/null");
}

std::string ReadText(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return "";
  std::stringstream buffer;
  buffer << in.rdbuf();
  return buffer.str();
}

void WriteText(const std::string& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary);
  out << text;
}

bool FileExists(const std::string& path) {
  struct stat info;
  return ::stat(path.c_str(), &info) == 0;
}

std::string TestDataPath(const std::string& name) {
  return std::string(LOSTPLOT_TEST_DATA_DIR) + "/" + name;
}

std::string SharedDataPath(const std::string& name) {
  return std::string(LOSTPLOT_SHARED_DATA_DIR) + "/" + name;
}

}  // namespace lostplot::testing
