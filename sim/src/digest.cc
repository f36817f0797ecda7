#include "lostplot/sim/digest.h"

#include <cstdio>
#include <sstream>

#include "lostplot/base/file_io.h"

namespace lostplot::sim {

std::uint64_t Fnv1a64(std::string_view bytes, std::uint64_t state) {
  for (char c : bytes) {
    state ^= static_cast<unsigned char>(c);
    state *= 1099511628211ULL;
  }
  return state;
}

std::string HexDigest(std::uint64_t digest) {
  char text[17];
  std::snprintf(text, sizeof(text), "%016llx",
                static_cast<unsigned long long>(digest));
  return text;
}

std::string StreamDigest(const VelocityStream& stream) {
  return HexDigest(Fnv1a64(FormatStreamCsv(stream)));
}

Status FileDigest(const std::string& path, std::string* digest) {
  std::string contents;
  Status status = ReadFile(path, &contents);
  if (!status.ok()) return status;
  *digest = HexDigest(Fnv1a64(contents));
  return Status::Ok();
}

Status CampaignDigest(const std::string& dir, std::string* digest) {
  std::string index;
  Status status = ReadFile(dir + "/index.csv", &index);
  if (!status.ok()) return status;
  return CampaignDigestOfIndex(dir, index, digest);
}

Status CampaignDigestOfIndex(const std::string& dir, const std::string& index,
                             std::string* digest) {
  const std::string index_path = dir + "/index.csv";
  Status status;
  std::uint64_t state = Fnv1a64(index);
  // Find the `file` column, then hash each listed stream in order.
  std::istringstream lines(index);
  std::string line;
  int file_column = -1;
  std::size_t line_number = 0;
  while (std::getline(lines, line)) {
    ++line_number;
    std::vector<std::string> fields;
    std::stringstream fields_in(line);
    std::string field;
    while (std::getline(fields_in, field, ',')) fields.push_back(field);
    if (file_column < 0) {
      for (std::size_t i = 0; i < fields.size(); ++i) {
        if (fields[i] == "file") file_column = static_cast<int>(i);
      }
      if (file_column < 0) {
        return Status::Input(index_path + ": line 1: no 'file' column");
      }
      continue;
    }
    if (line.empty()) continue;
    if (file_column >= static_cast<int>(fields.size())) {
      return Status::Input(index_path + ": line " +
                           std::to_string(line_number) +
                           ": missing the 'file' field");
    }
    std::string contents;
    status = ReadFile(dir + "/" + fields[file_column], &contents);
    if (!status.ok()) return status;
    state = Fnv1a64(contents, state);
  }
  *digest = HexDigest(state);
  return Status::Ok();
}

}  // namespace lostplot::sim
