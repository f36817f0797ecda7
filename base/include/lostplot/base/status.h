// Status: the error-reporting type of every lostplot library call.
//
// Library code never prints and never exits; a function that can fail returns
// a Status whose message names the file, the line or offset and the offending
// value. Executables turn a failed Status into one message and an exit code.
#pragma once

#include <string>
#include <utility>

namespace lostplot {

// The kind of failure, so that executables can map it to an exit code.
enum class StatusCode {
  kOk = 0,
  kInvalidArgument,  // A parameter or option is out of range.
  kInputError,       // An input file or stream is malformed or unreadable.
  kConfigError,      // A configuration file is malformed or inconsistent.
  kOutputError,      // An output could not be written.
  kUnavailable,      // A feature was built without its optional dependency.
};

// The result of an operation: ok, or a code and a human-readable message.
// Copyable and cheap when ok (no allocation).
class Status {
 public:
  Status() = default;
  static Status Ok() { return Status(); }
  static Status Invalid(std::string message) {
    return Status(StatusCode::kInvalidArgument, std::move(message));
  }
  static Status Input(std::string message) {
    return Status(StatusCode::kInputError, std::move(message));
  }
  static Status Config(std::string message) {
    return Status(StatusCode::kConfigError, std::move(message));
  }
  static Status Output(std::string message) {
    return Status(StatusCode::kOutputError, std::move(message));
  }
  static Status Unavailable(std::string message) {
    return Status(StatusCode::kUnavailable, std::move(message));
  }

  bool ok() const { return code_ == StatusCode::kOk; }
  StatusCode code() const { return code_; }
  const std::string& message() const { return message_; }

 private:
  Status(StatusCode code, std::string message)
      : code_(code), message_(std::move(message)) {}

  StatusCode code_ = StatusCode::kOk;
  std::string message_;
};

}  // namespace lostplot

// Evaluates `expr` (a Status) and returns it from the enclosing function when
// it is not ok.
#define LOSTPLOT_RETURN_IF_ERROR(expr)                  \
  do {                                                  \
    const ::lostplot::Status lostplot_status_ = (expr); \
    if (!lostplot_status_.ok()) return lostplot_status_; \
  } while (false)
