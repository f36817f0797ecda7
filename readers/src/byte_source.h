// The bytes of a binary log, read front to back from memory or from a file
// in blocks (issue 17): a reader that frames messages asks for one message at
// a time and never holds more of the file than a block and the longest
// message. Seeking and searching forward are supported, so a reader can make
// two passes over a regular file.
#pragma once

#include <cstdint>
#include <cstring>
#include <memory>
#include <string>
#include <string_view>

#include "lostplot/base/status.h"

namespace lostplot::readers::internal {

class ByteSource {
 public:
  // Bytes asked of the operating system per read.
  static constexpr std::size_t kBlockBytes = 1 << 20;
  static constexpr std::uint64_t kNotFound = ~std::uint64_t{0};

  // A source over `data`, which must outlive it.
  explicit ByteSource(std::string_view data);
  // Opens the regular file `path`; `block_bytes` (>= 1) is the read size
  // (tests make it small to cut messages at every place). Fails, naming
  // the file, when it cannot be opened.
  static Status Open(const std::string& path, std::size_t block_bytes,
                     std::unique_ptr<ByteSource>* source);
  ~ByteSource();
  ByteSource(const ByteSource&) = delete;
  ByteSource& operator=(const ByteSource&) = delete;

  // Size of the content in bytes (of the file when it was opened).
  std::uint64_t size() const { return size_; }
  // Offset of the next byte to read.
  std::uint64_t offset() const { return pos_; }
  std::uint64_t remaining() const { return size_ - pos_; }
  bool at_end() const { return pos_ >= size_; }

  // Sets `*bytes` to the next `n` bytes and moves past them; returns false,
  // moving nothing, when fewer than `n` are left. The view is valid until
  // the next call of any method.
  bool Read(std::size_t n, std::string_view* bytes);
  // Reads a little-endian value (as ByteCursor::Read).
  template <typename T>
  bool Read(T* value) {
    std::string_view bytes;
    if (!Read(sizeof(T), &bytes)) return false;
    std::memcpy(value, bytes.data(), sizeof(T));
    return true;
  }
  // Read() under ByteCursor's name and with its 64-bit count, so that a
  // parser can walk either.
  bool ReadBytes(std::uint64_t n, std::string_view* bytes) {
    return n <= remaining() && Read(static_cast<std::size_t>(n), bytes);
  }
  // Moves to `offset` (at most size()).
  void Seek(std::uint64_t offset) { pos_ = offset < size_ ? offset : size_; }
  // The offset of the first `pattern` at or after `from`, or kNotFound. The
  // position is unchanged.
  std::uint64_t Find(std::string_view pattern, std::uint64_t from);
  // Ok, or the error of a failed read (the content then ends there).
  const Status& status() const { return status_; }

 private:
  ByteSource(std::string path, int fd, std::uint64_t size, std::size_t block_bytes);
  // Makes [pos_, pos_ + n) present in the buffer; false if the file ends
  // (or a read fails) before.
  bool Fill(std::size_t n);

  std::string_view memory_;
  bool in_memory_ = true;
  std::string path_;
  int fd_ = -1;
  std::uint64_t size_ = 0;
  std::uint64_t pos_ = 0;
  std::size_t block_bytes_ = kBlockBytes;
  std::string buffer_;
  std::uint64_t buffer_offset_ = 0;  // File offset of buffer_[0].
  std::size_t buffer_bytes_ = 0;     // Valid bytes in buffer_.
  Status status_;
};

}  // namespace lostplot::readers::internal
