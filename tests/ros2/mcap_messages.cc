#include "mcap_messages.h"

#include <gtest/gtest.h>
#include <zstd.h>

#include <cstring>
#include <fstream>
#include <map>
#include <sstream>

namespace lostplot::ros2_test {
namespace {

// Little-endian fields of MCAP records (the MCAP specification, records
// section: opcode u8, length u64, then the record's fields).
template <typename T>
bool Take(const std::string& s, std::size_t* pos, T* value) {
  if (*pos + sizeof(T) > s.size()) return false;
  std::memcpy(value, s.data() + *pos, sizeof(T));
  *pos += sizeof(T);
  return true;
}

bool TakeString(const std::string& s, std::size_t* pos, std::string* out) {
  std::uint32_t n = 0;
  if (!Take(s, pos, &n) || *pos + n > s.size()) return false;
  *out = s.substr(*pos, n);
  *pos += n;
  return true;
}

// Walks the records in `data` from `pos`, recursing into chunks.
void Walk(const std::string& data, std::size_t pos, const std::string& topic,
          std::map<std::uint16_t, std::string>* channels, std::vector<McapMessage>* out) {
  while (pos + 9 <= data.size()) {
    const auto op = static_cast<std::uint8_t>(data[pos]);
    std::uint64_t length = 0;
    std::memcpy(&length, data.data() + pos + 1, 8);
    pos += 9;
    if (length > data.size() - pos) {
      ADD_FAILURE() << "MCAP record at " << pos - 9 << " runs past the end";
      return;
    }
    const std::string record = data.substr(pos, length);
    pos += length;
    std::size_t p = 0;
    if (op == 0x04) {  // Channel: id u16, schema_id u16, topic string, ...
      std::uint16_t id = 0, schema = 0;
      std::string name;
      if (Take(record, &p, &id) && Take(record, &p, &schema) && TakeString(record, &p, &name)) {
        (*channels)[id] = name;
      }
    } else if (op == 0x05) {  // Message: channel u16, sequence u32, log_time u64, publish_time u64, data.
      std::uint16_t channel = 0;
      std::uint32_t sequence = 0;
      std::uint64_t log_time = 0, publish_time = 0;
      if (Take(record, &p, &channel) && Take(record, &p, &sequence) && Take(record, &p, &log_time) &&
          Take(record, &p, &publish_time) && (*channels)[channel] == topic) {
        out->push_back({log_time, record.substr(p)});
      }
    } else if (op == 0x06) {  // Chunk: start, end, size u64, crc u32, compression, records.
      std::uint64_t start = 0, end = 0, size = 0, records_length = 0;
      std::uint32_t crc = 0;
      std::string compression;
      if (!(Take(record, &p, &start) && Take(record, &p, &end) && Take(record, &p, &size) &&
            Take(record, &p, &crc) && TakeString(record, &p, &compression) &&
            Take(record, &p, &records_length) && records_length <= record.size() - p)) {
        ADD_FAILURE() << "malformed MCAP chunk";
        return;
      }
      std::string records = record.substr(p, records_length);
      if (compression == "zstd") {
        std::string plain(size, '\0');
        const std::size_t n = ZSTD_decompress(plain.data(), plain.size(), records.data(), records.size());
        if (ZSTD_isError(n) || n != size) {
          ADD_FAILURE() << "zstd chunk does not decompress";
          return;
        }
        records = plain;
      } else if (!compression.empty()) {
        ADD_FAILURE() << "MCAP chunk compression " << compression << " not handled here";
        return;
      }
      Walk(records, 0, topic, channels, out);
    } else if (op == 0x0f) {  // Footer.
      return;
    }
  }
}

}  // namespace

std::vector<McapMessage> ReadMcapTopic(const std::string& path, const std::string& topic) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream buffer;
  buffer << in.rdbuf();
  const std::string data = buffer.str();
  std::vector<McapMessage> out;
  if (data.size() < 8 || data.compare(0, 5, "\x89MCAP") != 0) {
    ADD_FAILURE() << path << " is not an MCAP file";
    return out;
  }
  std::map<std::uint16_t, std::string> channels;
  Walk(data, 8, topic, &channels, &out);
  return out;
}

}  // namespace lostplot::ros2_test
