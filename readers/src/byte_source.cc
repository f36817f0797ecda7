// ByteSource: a log's bytes from memory or from a file read in blocks.
#include "byte_source.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>

namespace lostplot::readers::internal {

ByteSource::ByteSource(std::string_view data) : memory_(data), size_(data.size()) {}

ByteSource::ByteSource(std::string path, int fd, std::uint64_t size,
                       std::size_t block_bytes)
    : in_memory_(false),
      path_(std::move(path)),
      fd_(fd),
      size_(size),
      block_bytes_(std::max<std::size_t>(1, block_bytes)) {}

ByteSource::~ByteSource() {
  if (fd_ >= 0) ::close(fd_);
}

Status ByteSource::Open(const std::string& path, std::size_t block_bytes,
                        std::unique_ptr<ByteSource>* source) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) {
    return Status::Input(path + ": cannot open: " + std::strerror(errno));
  }
  struct stat info;
  if (::fstat(fd, &info) != 0 || !S_ISREG(info.st_mode)) {
    ::close(fd);
    return Status::Input(path + ": not a regular file");
  }
  source->reset(new ByteSource(path, fd, static_cast<std::uint64_t>(info.st_size),
                               block_bytes));
  return Status::Ok();
}

bool ByteSource::Fill(std::size_t n) {
  const std::uint64_t end = buffer_offset_ + buffer_bytes_;
  if (pos_ >= buffer_offset_ && pos_ + n <= end) return true;
  if (pos_ + n > size_) return false;
  // Keep the bytes from pos_ on that are already here, then read after them.
  if (pos_ >= buffer_offset_ && pos_ < end) {
    const std::size_t keep = static_cast<std::size_t>(end - pos_);
    std::memmove(&buffer_[0], buffer_.data() + (pos_ - buffer_offset_), keep);
    buffer_bytes_ = keep;
  } else {
    buffer_bytes_ = 0;
  }
  buffer_offset_ = pos_;
  const std::size_t want = std::max(n, buffer_bytes_ + block_bytes_);
  if (buffer_.size() < want) buffer_.resize(want);
  while (buffer_bytes_ < n) {
    const std::size_t ask = static_cast<std::size_t>(std::min<std::uint64_t>(
        buffer_.size() - buffer_bytes_, size_ - (buffer_offset_ + buffer_bytes_)));
    if (ask == 0) return false;
    const ssize_t got = ::pread(fd_, &buffer_[buffer_bytes_], ask,
                                static_cast<off_t>(buffer_offset_ + buffer_bytes_));
    if (got < 0 && errno == EINTR) continue;
    if (got <= 0) {
      // The file shrank or cannot be read: its content ends here.
      if (got < 0 && status_.ok()) {
        status_ = Status::Input(path_ + ": read error at offset " +
                                std::to_string(buffer_offset_ + buffer_bytes_) + ": " +
                                std::strerror(errno));
      }
      size_ = buffer_offset_ + buffer_bytes_;
      return false;
    }
    buffer_bytes_ += static_cast<std::size_t>(got);
  }
  return true;
}

bool ByteSource::Read(std::size_t n, std::string_view* bytes) {
  if (n > remaining()) return false;
  if (in_memory_) {
    *bytes = memory_.substr(static_cast<std::size_t>(pos_), n);
  } else {
    if (!Fill(n)) return false;
    *bytes = std::string_view(buffer_.data() + (pos_ - buffer_offset_), n);
  }
  pos_ += n;
  return true;
}

std::uint64_t ByteSource::Find(std::string_view pattern, std::uint64_t from) {
  if (in_memory_) {
    const std::size_t found = memory_.find(pattern, static_cast<std::size_t>(from));
    return found == std::string_view::npos ? kNotFound : found;
  }
  const std::uint64_t saved = pos_;
  std::uint64_t at = from;
  std::uint64_t found = kNotFound;
  const std::size_t step = std::max(block_bytes_, pattern.size());
  while (at + pattern.size() <= size_) {
    pos_ = at;
    const std::size_t n = static_cast<std::size_t>(
        std::min<std::uint64_t>(step + pattern.size() - 1, size_ - at));
    std::string_view window;
    if (!Read(n, &window)) break;
    const std::size_t hit = window.find(pattern);
    if (hit != std::string_view::npos) {
      found = at + hit;
      break;
    }
    at += n - (pattern.size() - 1);
  }
  pos_ = saved;
  return found;
}

}  // namespace lostplot::readers::internal
