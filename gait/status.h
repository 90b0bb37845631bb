// Status and Result<T>: how gaitopt reports expected failures (bad config, bad message, busy database,
// lost peer) as values. Every layer below the process boundary returns these; programs turn them into
// messages on stderr and exit codes. A Status message names the problem in the user's words; its code says
// what kind of problem it is, so that callers can act on it without matching the text.
#pragma once

#include <optional>
#include <sstream>
#include <string>
#include <string_view>
#include <utility>
#include <variant>

namespace gaitopt {

enum class StatusCode {
  kOk,
  kInvalidArgument,     // the input is wrong: a study file, a message, a parameter, a trace
  kNotFound,            // a named study, trial or file does not exist
  kAlreadyExists,       // a name that must be new is taken
  kFailedPrecondition,  // the request is well formed but not allowed in the current state
  kCorruption,          // stored data does not decode: the file or a row is damaged
  kIOError,             // the file system or the database refused (full disk, permissions)
  kUnavailable,         // a peer did not answer or the transport failed; retrying may help
  kCancelled,           // the operation was stopped on request
  kPermissionDenied,    // the caller's identity may not do this (DDS Security permissions)
  kInternal,            // a broken invariant of gaitopt itself
};

// The code's name as messages and replies show it, e.g. "not found".
std::string_view StatusCodeName(StatusCode code);
// The inverse of StatusCodeName; kInternal for a name it does not know.
StatusCode StatusCodeFromName(std::string_view name);

class [[nodiscard]] Status {
 public:
  static Status Ok() { return Status(); }
  static Status InvalidArgument(std::string message) { return {StatusCode::kInvalidArgument, std::move(message)}; }
  static Status NotFound(std::string message) { return {StatusCode::kNotFound, std::move(message)}; }
  static Status AlreadyExists(std::string message) { return {StatusCode::kAlreadyExists, std::move(message)}; }
  static Status FailedPrecondition(std::string message) {
    return {StatusCode::kFailedPrecondition, std::move(message)};
  }
  static Status Corruption(std::string message) { return {StatusCode::kCorruption, std::move(message)}; }
  static Status IOError(std::string message) { return {StatusCode::kIOError, std::move(message)}; }
  static Status Unavailable(std::string message) { return {StatusCode::kUnavailable, std::move(message)}; }
  static Status Cancelled(std::string message) { return {StatusCode::kCancelled, std::move(message)}; }
  static Status PermissionDenied(std::string message) { return {StatusCode::kPermissionDenied, std::move(message)}; }
  static Status Internal(std::string message) { return {StatusCode::kInternal, std::move(message)}; }
  // A failure with a code known only at run time (e.g. read from a reply); kOk becomes kInternal.
  static Status WithCode(StatusCode code, std::string message) {
    return {code == StatusCode::kOk ? StatusCode::kInternal : code, std::move(message)};
  }

  bool ok() const { return code_ == StatusCode::kOk; }
  StatusCode code() const { return code_; }
  // The reason for a failure; empty for success.
  const std::string& message() const { return message_; }
  // The same code with `prefix` put before the message, e.g. Prefixed("study 'a': ").
  Status Prefixed(std::string_view prefix) const {
    return ok() ? *this : Status(code_, std::string(prefix) + message_);
  }

 private:
  Status() = default;
  Status(StatusCode code, std::string message) : code_(code), message_(std::move(message)) {}
  StatusCode code_ = StatusCode::kOk;
  std::string message_;
};

inline std::string_view StatusCodeName(StatusCode code) {
  switch (code) {
    case StatusCode::kOk: return "ok";
    case StatusCode::kInvalidArgument: return "invalid argument";
    case StatusCode::kNotFound: return "not found";
    case StatusCode::kAlreadyExists: return "already exists";
    case StatusCode::kFailedPrecondition: return "failed precondition";
    case StatusCode::kCorruption: return "corruption";
    case StatusCode::kIOError: return "io error";
    case StatusCode::kUnavailable: return "unavailable";
    case StatusCode::kCancelled: return "cancelled";
    case StatusCode::kPermissionDenied: return "permission denied";
    case StatusCode::kInternal: return "internal";
  }
  return "internal";
}

inline StatusCode StatusCodeFromName(std::string_view name) {
  for (StatusCode code : {StatusCode::kOk, StatusCode::kInvalidArgument, StatusCode::kNotFound,
                          StatusCode::kAlreadyExists, StatusCode::kFailedPrecondition, StatusCode::kCorruption,
                          StatusCode::kIOError, StatusCode::kUnavailable, StatusCode::kCancelled,
                          StatusCode::kPermissionDenied}) {
    if (StatusCodeName(code) == name) return code;
  }
  return StatusCode::kInternal;
}

// A number as error messages show it: six significant digits, like `out << value`.
inline std::string FormatNumber(double value) {
  std::ostringstream out;
  out << value;
  return out.str();
}

// A value or the failed Status that explains why there is none. A Result built from an OK Status holds an
// kInternal error instead: "no value and no reason" is a bug in the caller, reported rather than hidden.
template <typename T>
class [[nodiscard]] Result {
 public:
  using value_type = T;
  Result(T value) : value_(std::move(value)) {}  // NOLINT: implicit by design
  Result(Status status)                          // NOLINT: implicit by design
      : value_(status.ok() ? Status::Internal("a Result was built from an OK Status, with no value") : std::move(status)) {}

  bool ok() const { return std::holds_alternative<T>(value_); }
  // Requires ok().
  const T& value() const& { return std::get<T>(value_); }
  T& value() & { return std::get<T>(value_); }
  T&& value() && { return std::get<T>(std::move(value_)); }
  const T& operator*() const& { return value(); }
  T& operator*() & { return value(); }
  const T* operator->() const { return &value(); }
  T* operator->() { return &value(); }
  // Status::Ok() when ok().
  Status status() const { return ok() ? Status::Ok() : std::get<Status>(value_); }
  StatusCode code() const { return ok() ? StatusCode::kOk : std::get<Status>(value_).code(); }
  const std::string& message() const {
    static const std::string kEmpty;
    return ok() ? kEmpty : std::get<Status>(value_).message();
  }

 private:
  std::variant<T, Status> value_;
};

}  // namespace gaitopt
