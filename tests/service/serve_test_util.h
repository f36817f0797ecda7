// Helpers of the serve and ROS end-to-end tests: JSON-line fields, a
// background process, a UDP sender to 127.0.0.1 and calibration through the
// lostplot executable.
#pragma once

#include <arpa/inet.h>
#include <netinet/in.h>
#include <signal.h>
#include <sys/resource.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "test_util.h"

namespace lostplot::testing {

// The raw value of "key" in a flat JSON line ("" when absent); strings lose
// their quotes.
inline std::string JsonField(const std::string& line, const std::string& key) {
  const std::string pattern = "\"" + key + "\":";
  const auto at = line.find(pattern);
  if (at == std::string::npos) return "";
  std::size_t begin = at + pattern.size();
  if (line[begin] == '"') {
    const auto end = line.find('"', begin + 1);
    return line.substr(begin + 1, end - begin - 1);
  }
  std::size_t end = begin;
  while (end < line.size() && line[end] != ',' && line[end] != '}' && line[end] != ']') ++end;
  return line.substr(begin, end - begin);
}

inline std::vector<std::string> Lines(const std::string& text) {
  std::vector<std::string> out;
  std::istringstream in(text);
  std::string line;
  while (std::getline(in, line)) out.push_back(line);
  return out;
}

// Lines of `type` (and of `estimator` unless empty).
inline std::vector<std::string> LinesOf(const std::string& text, const std::string& type,
                                        const std::string& estimator = "") {
  std::vector<std::string> out;
  for (const std::string& line : Lines(text)) {
    if (JsonField(line, "type") != type) continue;
    if (!estimator.empty() && JsonField(line, "estimator") != estimator) continue;
    out.push_back(line);
  }
  return out;
}

// A process started with /bin/sh -c in the background, its output in files.
class Background {
 public:
  explicit Background(const std::string& command) {
    pid_ = fork();
    if (pid_ == 0) {
      setpgid(0, 0);
      execl("/bin/sh", "sh", "-c", ("exec " + command).c_str(), static_cast<char*>(nullptr));
      _exit(127);
    }
  }
  ~Background() {
    if (pid_ > 0 && !exited_) {
      kill(-pid_, SIGKILL);
      Wait(5.0);
    }
  }
  pid_t pid() const { return pid_; }
  void Signal(int signal) { kill(pid_, signal); }
  // Waits up to timeout_s for the exit; returns the exit status or -1.
  // `max_rss_kb`, when given, receives the process's peak resident memory.
  int Wait(double timeout_s, long* max_rss_kb = nullptr) {
    const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    while (std::chrono::steady_clock::now() < end) {
      int status = 0;
      rusage usage{};
      if (wait4(pid_, &status, WNOHANG, &usage) == pid_) {
        if (max_rss_kb) *max_rss_kb = usage.ru_maxrss;
        exited_ = true;
        return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    return -1;
  }

 private:
  pid_t pid_ = -1;
  bool exited_ = false;
};

// Waits up to timeout_s until `path` holds `needle`; returns the text.
inline std::string WaitForText(const std::string& path, const std::string& needle,
                               double timeout_s) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  std::string text;
  while (std::chrono::steady_clock::now() < end) {
    text = ReadText(path);
    if (text.find(needle) != std::string::npos) return text;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return text;
}

// Sends datagrams to 127.0.0.1:port.
class UdpSender {
 public:
  explicit UdpSender(int port) {
    fd_ = socket(AF_INET, SOCK_DGRAM, 0);
    address_.sin_family = AF_INET;
    address_.sin_port = htons(static_cast<uint16_t>(port));
    address_.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  }
  ~UdpSender() { close(fd_); }
  void Send(const std::string& datagram) {
    sendto(fd_, datagram.data(), datagram.size(), 0,
           reinterpret_cast<const sockaddr*>(&address_), sizeof(address_));
  }

 private:
  int fd_ = -1;
  sockaddr_in address_{};
};

}  // namespace lostplot::testing
