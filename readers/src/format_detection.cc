// Format detection: which reader a file, folder or byte stream goes to, by
// its content (magic bytes, CSV header, a folder), with the extension as a
// hint only; and opening an input once (a pipe or standard input is read
// whole here so that detection does not consume it).
#include <sys/stat.h>

#include <cctype>
#include <cstdio>
#include <filesystem>

#include "lostplot/base/file_io.h"
#include "lostplot/base/number_format.h"
#include "lostplot/readers/log_reader.h"

namespace lostplot::readers {

const char* FormatName(LogFormat format) {
  switch (format) {
    case LogFormat::kUnknown: return "unknown";
    case LogFormat::kStreamCsv: return "stream-csv";
    case LogFormat::kULog: return "ulog";
    case LogFormat::kDataFlash: return "dataflash";
    case LogFormat::kRos1Bag: return "ros1-bag";
    case LogFormat::kMcap: return "mcap";
    case LogFormat::kRos2Db3: return "ros2-db3";
    case LogFormat::kRos2BagDir: return "ros2-bag-folder";
    case LogFormat::kEurocCsv: return "euroc-csv";
    case LogFormat::kOpenVinsCsv: return "openvins-csv";
    case LogFormat::kVinsMonoCsv: return "vins-mono-csv";
    case LogFormat::kTumTrajectory: return "tum";
  }
  return "unknown";
}

namespace {

bool EndsWith(std::string_view s, std::string_view suffix) {
  if (s.size() < suffix.size()) return false;
  for (std::size_t i = 0; i < suffix.size(); ++i) {
    const char a = s[s.size() - suffix.size() + i];
    const char b = suffix[i];
    if (std::tolower(static_cast<unsigned char>(a)) != b) return false;
  }
  return true;
}

bool AllNumbers(const std::vector<std::string_view>& fields) {
  for (std::string_view f : fields) {
    double v;
    if (!ParseNumber(f, &v)) return false;
  }
  return !fields.empty();
}

std::vector<std::string_view> SplitOn(std::string_view line, bool blanks) {
  std::vector<std::string_view> out;
  std::size_t i = 0;
  if (blanks) {
    while (i < line.size()) {
      while (i < line.size() && (line[i] == ' ' || line[i] == '\t')) ++i;
      std::size_t j = i;
      while (j < line.size() && line[j] != ' ' && line[j] != '\t') ++j;
      if (j > i) out.push_back(line.substr(i, j - i));
      i = j;
    }
    return out;
  }
  while (true) {
    const auto comma = line.find(',', i);
    std::string_view f = line.substr(i, comma == std::string_view::npos ? std::string_view::npos : comma - i);
    while (!f.empty() && (f.front() == ' ')) f.remove_prefix(1);
    while (!f.empty() && (f.back() == ' ' || f.back() == '\r')) f.remove_suffix(1);
    out.push_back(f);
    if (comma == std::string_view::npos) break;
    i = comma + 1;
  }
  return out;
}

LogFormat DetectText(std::string_view head) {
  // The first line, and the first line that is not a comment.
  std::size_t start = 0;
  std::string_view first, data;
  while (start < head.size()) {
    auto end = head.find('\n', start);
    if (end == std::string_view::npos) end = head.size();
    std::string_view line = head.substr(start, end - start);
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    start = end + 1;
    if (line.empty()) continue;
    if (first.empty()) first = line;
    if (line.front() != '#') {
      data = line;
      break;
    }
  }
  if (first.find("p_RS_R_x") != std::string_view::npos) return LogFormat::kEurocCsv;
  if (first.rfind("#time(ns),px,py,pz,qw,qx,qy,qz,vx,vy,vz", 0) == 0)
    return LogFormat::kOpenVinsCsv;
  if (data.empty()) return LogFormat::kUnknown;
  std::vector<std::string_view> comma = SplitOn(data, false);
  for (std::string_view f : comma) {
    if (f == "vx") {
      for (std::string_view g : comma) {
        if (g == "t") return LogFormat::kStreamCsv;
      }
    }
  }
  if (!comma.empty() && comma.back().empty()) comma.pop_back();
  if (comma.size() >= 11 && AllNumbers(comma)) return LogFormat::kVinsMonoCsv;
  const auto blanks = SplitOn(data, true);
  if (blanks.size() == 8 && AllNumbers(blanks)) return LogFormat::kTumTrajectory;
  return LogFormat::kUnknown;
}

}  // namespace

LogFormat DetectFormatFromBytes(std::string_view head, std::string_view name) {
  if (head.size() >= 7 && head.substr(0, 7) == std::string_view("ULog\x01\x12\x35", 7))
    return LogFormat::kULog;
  if (head.rfind("#ROSBAG V", 0) == 0) return LogFormat::kRos1Bag;
  if (head.size() >= 8 && head.substr(0, 8) == std::string_view("\x89MCAP0\r\n", 8))
    return LogFormat::kMcap;
  if (head.rfind(std::string_view("SQLite format 3\0", 16), 0) == 0)
    return LogFormat::kRos2Db3;
  if (head.size() >= 3 && static_cast<unsigned char>(head[0]) == 0xA3 &&
      static_cast<unsigned char>(head[1]) == 0x95)
    return LogFormat::kDataFlash;
  const LogFormat text = DetectText(head);
  if (text != LogFormat::kUnknown) return text;
  // Content did not match: the extension picks the reader, whose error then
  // says what it expected.
  if (EndsWith(name, ".ulg")) return LogFormat::kULog;
  if (EndsWith(name, ".bin")) return LogFormat::kDataFlash;
  if (EndsWith(name, ".bag")) return LogFormat::kRos1Bag;
  if (EndsWith(name, ".mcap")) return LogFormat::kMcap;
  if (EndsWith(name, ".db3")) return LogFormat::kRos2Db3;
  // Any other .csv goes to the stream CSV parser, whose errors name the
  // line and column (a header after a long comment block, a missing column).
  if (EndsWith(name, ".csv")) return LogFormat::kStreamCsv;
  return LogFormat::kUnknown;
}

namespace {

Status UnknownFormat(const std::string& path) {
  return Status::Input(path + ": unknown log format; expected a ULog, "
                       "DataFlash .bin, ROS bag, MCAP, .db3, ROS 2 bag folder, "
                       "EuRoC/OpenVINS/VINS-Mono CSV, TUM trajectory or a "
                       "velocity-stream CSV with columns t,vx,vy,vz");
}

}  // namespace

Status OpenLogInput(const std::string& path, LogInput* input) {
  input->path = path;
  input->buffered = false;
  input->data.clear();
  // "-" is standard input (issue 14), read once like a pipe.
  const bool stdin_input = path == "-";
  struct stat info;
  if (stdin_input || (::stat(path.c_str(), &info) == 0 &&
                      !S_ISREG(info.st_mode) && !S_ISDIR(info.st_mode))) {
    // A pipe or device: read once, detect and parse from memory.
    Status read = stdin_input ? ReadStandardInput(&input->data)
                              : ReadFile(path, &input->data);
    if (!read.ok()) {
      return stdin_input ? Status::Input("-: " + read.message()) : read;
    }
    input->buffered = true;
    input->format = DetectFormatFromBytes(
        std::string_view(input->data).substr(0, 8192), path);
    if (input->format == LogFormat::kUnknown) return UnknownFormat(path);
    if (input->format == LogFormat::kRos2Db3) {
      return Status::Input(path + ": a ROS 2 .db3 (sqlite3) bag needs seeking "
                           "and cannot be read from a pipe; save it to a file");
    }
    return Status::Ok();
  }
  return DetectFormat(path, &input->format);
}

Status DetectFormat(const std::string& path, LogFormat* format) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) {
    *format = LogFormat::kRos2BagDir;
    return Status::Ok();
  }
  std::FILE* file = std::fopen(path.c_str(), "rb");
  if (file == nullptr) return Status::Input(path + ": cannot open");
  std::string head(8192, '\0');
  head.resize(std::fread(head.data(), 1, head.size(), file));
  std::fclose(file);
  *format = DetectFormatFromBytes(head, path);
  if (*format == LogFormat::kUnknown) return UnknownFormat(path);
  return Status::Ok();
}

}  // namespace lostplot::readers
