// The service loop of `lostplot serve`: a reader thread takes lines from
// standard input (or a file descriptor) or from UDP datagrams on
// 127.0.0.1 into a bounded queue; the calling thread takes them out, hands
// them to the Service and checks staleness.
//
// The queue holds queue_capacity lines of at most max_line_bytes each, all
// allocated at start. A line that arrives while the queue is full is
// dropped and counted (on_full: drop), or the reader waits (block, stdin
// only). Longer lines are reported as malformed and dropped.
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <mutex>
#include <string>
#include <vector>

#include "lostplot/base/status.h"
#include "lostplot/service/service.h"

namespace lostplot::service {

// A bounded queue of text lines with fixed slots. One producer and one
// consumer thread; Push and Pop allocate nothing.
class LineQueue : public InputCounters {
 public:
  LineQueue(int capacity, int max_line_bytes, OverflowPolicy policy);

  // Copies a line in (without its newline). `overlong` marks a line that
  // was cut at max_line_bytes. Returns false when it was dropped.
  bool Push(const char* data, std::size_t size, bool overlong, std::int64_t line_number);
  // Waits at most `timeout_s` for a line and copies it into `out` (of
  // max_line_bytes capacity). Returns false on timeout or when closed and
  // empty (see closed()).
  bool Pop(double timeout_s, char* out, std::size_t* size, bool* overlong,
           std::int64_t* line_number);
  // No more lines will come (end of input).
  void Close();
  bool closed_and_empty() const;

  std::int64_t received() const override { return received_.load(); }
  std::int64_t dropped() const override { return dropped_.load(); }
  int max_line_bytes() const { return max_line_bytes_; }

 private:
  const int capacity_;
  const int max_line_bytes_;
  const OverflowPolicy policy_;
  std::vector<char> data_;
  std::vector<std::uint32_t> size_;
  std::vector<std::uint8_t> overlong_;
  std::vector<std::int64_t> line_number_;
  int head_ = 0, count_ = 0;
  bool closed_ = false;
  mutable std::mutex mutex_;
  std::condition_variable not_empty_, not_full_;
  std::atomic<std::int64_t> received_{0}, dropped_{0};
};

struct RunOptions {
  ServiceOptions service;
  // Read lines from this descriptor when the input is stdin.
  int input_fd = 0;
  // Set (for example by a signal handler) to end the loop.
  const std::atomic<bool>* stop = nullptr;
  // Tool version for the start line.
  std::string version;
};

// Runs the service until the input ends (stdin) or *stop becomes true,
// writing JSON lines (json_lines.h) to `sink`. Fails when the service
// cannot start (config, socket).
Status RunService(const ServiceConfig& config, const RunOptions& options,
                  const std::function<void(std::string_view)>& sink);

// Monotonic wall time, s.
double MonotonicSeconds();

}  // namespace lostplot::service
