// The raw messages of one topic of an MCAP file (uncompressed or zstd
// chunks), in file order, for tests that decode the payloads themselves.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace lostplot::ros2_test {

struct McapMessage {
  std::uint64_t log_time_ns = 0;
  std::string data;  // The serialised message (CDR with its 4-byte header).
};

// Reads `path` and returns the messages of `topic`; fails the calling
// test (ADD_FAILURE) and returns what it has when the file is malformed.
std::vector<McapMessage> ReadMcapTopic(const std::string& path, const std::string& topic);

}  // namespace lostplot::ros2_test
