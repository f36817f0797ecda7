#include "lostplot/service/service_runner.h"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstring>
#include <thread>

#include "lostplot/service/json_lines.h"

namespace lostplot::service {

double MonotonicSeconds() {
  return std::chrono::duration<double>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

LineQueue::LineQueue(int capacity, int max_line_bytes, OverflowPolicy policy)
    : capacity_(capacity),
      max_line_bytes_(max_line_bytes),
      policy_(policy),
      data_(static_cast<std::size_t>(capacity) * max_line_bytes),
      size_(capacity),
      overlong_(capacity),
      line_number_(capacity) {}

bool LineQueue::Push(const char* data, std::size_t size, bool overlong,
                     std::int64_t line_number) {
  ++received_;
  std::unique_lock<std::mutex> lock(mutex_);
  if (count_ == capacity_) {
    if (policy_ == OverflowPolicy::kDrop) {
      ++dropped_;
      return false;
    }
    not_full_.wait(lock, [this] { return count_ < capacity_ || closed_; });
    if (closed_) return false;
  }
  const int slot = (head_ + count_) % capacity_;
  size = std::min(size, static_cast<std::size_t>(max_line_bytes_));
  std::memcpy(data_.data() + static_cast<std::size_t>(slot) * max_line_bytes_, data, size);
  size_[slot] = static_cast<std::uint32_t>(size);
  overlong_[slot] = overlong ? 1 : 0;
  line_number_[slot] = line_number;
  ++count_;
  lock.unlock();
  not_empty_.notify_one();
  return true;
}

bool LineQueue::Pop(double timeout_s, char* out, std::size_t* size, bool* overlong,
                    std::int64_t* line_number) {
  std::unique_lock<std::mutex> lock(mutex_);
  if (count_ == 0) {
    not_empty_.wait_for(lock, std::chrono::duration<double>(timeout_s),
                        [this] { return count_ > 0 || closed_; });
    if (count_ == 0) return false;
  }
  const int slot = head_;
  *size = size_[slot];
  std::memcpy(out, data_.data() + static_cast<std::size_t>(slot) * max_line_bytes_, *size);
  *overlong = overlong_[slot] != 0;
  *line_number = line_number_[slot];
  head_ = (head_ + 1) % capacity_;
  --count_;
  lock.unlock();
  not_full_.notify_one();
  return true;
}

void LineQueue::Close() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    closed_ = true;
  }
  not_empty_.notify_all();
  not_full_.notify_all();
}

bool LineQueue::closed_and_empty() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return closed_ && count_ == 0;
}

namespace {

// Splits text into lines and pushes them; keeps an unfinished last line in
// `pending` (up to max_line_bytes; beyond that the line is marked overlong).
class LineSplitter {
 public:
  explicit LineSplitter(LineQueue* queue)
      : queue_(queue), pending_(queue->max_line_bytes()) {}

  void Feed(const char* data, std::size_t size) {
    for (std::size_t i = 0; i < size; ++i) {
      const char c = data[i];
      if (c == '\n') {
        Flush();
        continue;
      }
      if (used_ < pending_.size()) {
        pending_[used_++] = c;
      } else {
        overlong_ = true;
      }
    }
  }
  // Ends the current line (at a newline, the end of a datagram or input).
  void Flush() {
    ++line_number_;
    if (used_ > 0 || overlong_) queue_->Push(pending_.data(), used_, overlong_, line_number_);
    used_ = 0;
    overlong_ = false;
  }
  bool HasPending() const { return used_ > 0 || overlong_; }

 private:
  LineQueue* queue_;
  std::vector<char> pending_;
  std::size_t used_ = 0;
  bool overlong_ = false;
  std::int64_t line_number_ = 0;
};

void ReadFd(int fd, LineQueue* queue, const std::atomic<bool>* stop,
            std::atomic<bool>* failed) {
  LineSplitter splitter(queue);
  std::vector<char> buffer(65536);
  while (!(stop && stop->load())) {
    pollfd p{fd, POLLIN, 0};
    const int ready = poll(&p, 1, 100);
    if (ready < 0 && errno == EINTR) continue;
    if (ready == 0) continue;
    const ssize_t n = read(fd, buffer.data(), buffer.size());
    if (n < 0 && (errno == EINTR || errno == EAGAIN)) continue;
    if (n < 0) failed->store(true);
    if (n <= 0) break;
    splitter.Feed(buffer.data(), static_cast<std::size_t>(n));
  }
  if (splitter.HasPending()) splitter.Flush();
  queue->Close();
}

void ReadUdp(int socket_fd, LineQueue* queue, const std::atomic<bool>* stop) {
  LineSplitter splitter(queue);
  std::vector<char> buffer(65536);
  while (!(stop && stop->load())) {
    pollfd p{socket_fd, POLLIN, 0};
    const int ready = poll(&p, 1, 100);
    if (ready <= 0) continue;
    const ssize_t n = recv(socket_fd, buffer.data(), buffer.size(), 0);
    if (n <= 0) continue;
    splitter.Feed(buffer.data(), static_cast<std::size_t>(n));
    if (splitter.HasPending()) splitter.Flush();
  }
  queue->Close();
}

// Binds a UDP socket to 127.0.0.1:port (0 = any free port).
Status BindLoopback(int port, int* socket_fd, int* bound_port) {
  const int fd = socket(AF_INET, SOCK_DGRAM, 0);
  if (fd < 0) return Status::Input(std::string("udp: socket: ") + std::strerror(errno));
  int buffer_bytes = 4 << 20;
  setsockopt(fd, SOL_SOCKET, SO_RCVBUF, &buffer_bytes, sizeof(buffer_bytes));
  sockaddr_in address{};
  address.sin_family = AF_INET;
  address.sin_port = htons(static_cast<uint16_t>(port));
  address.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  if (bind(fd, reinterpret_cast<sockaddr*>(&address), sizeof(address)) != 0) {
    const std::string message = std::strerror(errno);
    close(fd);
    return Status::Input("udp: cannot bind 127.0.0.1:" + std::to_string(port) + ": " + message);
  }
  socklen_t length = sizeof(address);
  getsockname(fd, reinterpret_cast<sockaddr*>(&address), &length);
  *socket_fd = fd;
  *bound_port = ntohs(address.sin_port);
  return Status::Ok();
}

}  // namespace

Status RunService(const ServiceConfig& config, const RunOptions& options,
                  const std::function<void(std::string_view)>& sink) {
  JsonLinesListener listener(sink);
  std::unique_ptr<Service> service;
  Status status = Service::Create(config, options.service, &listener, MonotonicSeconds(), &service);
  if (!status.ok()) return status;
  listener.set_service(service.get());

  LineQueue queue(config.input.queue_capacity, config.input.max_line_bytes,
                  config.input.on_full);
  service->set_input_counters(&queue);
  std::atomic<bool> reader_stop{false};
  std::atomic<bool> read_failed{false};
  int socket_fd = -1, port = 0;
  if (config.input.source == InputSource::kUdp) {
    status = BindLoopback(config.input.udp_port, &socket_fd, &port);
    if (!status.ok()) return status;
  }
  listener.WriteStart(options.version, InputSourceName(config.input.source), port);
  service->Start();
  std::thread reader;
  if (socket_fd >= 0) {
    reader = std::thread(ReadUdp, socket_fd, &queue, &reader_stop);
  } else {
    reader = std::thread(ReadFd, options.input_fd, &queue, &reader_stop, &read_failed);
  }

  std::vector<char> line(config.input.max_line_bytes);
  while (!(options.stop && options.stop->load())) {
    std::size_t size = 0;
    bool overlong = false;
    std::int64_t number = 0;
    if (queue.Pop(0.05, line.data(), &size, &overlong, &number)) {
      const double now = MonotonicSeconds();
      if (overlong) {
        service->HandleOverlongLine(number);
      } else {
        service->HandleLine(std::string_view(line.data(), size), number, now);
      }
      service->Tick(now);
      continue;
    }
    service->Tick(MonotonicSeconds());
    if (queue.closed_and_empty()) break;
  }
  reader_stop.store(true);
  queue.Close();
  reader.join();
  if (socket_fd >= 0) close(socket_fd);
  if (read_failed.load()) {
    ServiceError error;
    error.kind = ErrorKind::kInput;
    error.message = "reading the input failed";
    listener.OnError(error);
  }
  return service->Finish(MonotonicSeconds());
}

}  // namespace lostplot::service
