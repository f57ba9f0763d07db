// Errors in two tiers: exceptions at the boundaries, HCP_CHECK for internal invariants.
//
// Exceptions derived from hcp::Error are thrown at the boundaries (files, YAML, HDF5, MJCF,
// checkpoints, user input) and carry a message that is already one complete line for the user.
// The CLI catches them, prints that line, and exits with exit_code():
//   ConfigError / UsageError -> 2 (the user asked for something invalid)
//   Error (everything else)   -> 1 (a runtime failure)
// HCP_CHECK guards internal invariants; a failed check is a bug and reports file:line.
#pragma once

#include <sstream>
#include <stdexcept>
#include <string>

namespace hcp {

/// A runtime failure with a user-facing, single-line message (exit code 1).
class Error : public std::runtime_error {
 public:
  explicit Error(const std::string& message) : std::runtime_error(message) {}
  virtual int exit_code() const noexcept { return 1; }
};

/// Invalid configuration: bad YAML, unknown key, wrong type, out of range (exit code 2).
class ConfigError : public Error {
 public:
  explicit ConfigError(const std::string& message) : Error(message) {}
  int exit_code() const noexcept override { return 2; }
};

/// Invalid command-line usage (exit code 2).
class UsageError : public Error {
 public:
  explicit UsageError(const std::string& message) : Error(message) {}
  int exit_code() const noexcept override { return 2; }
};

namespace detail {
[[noreturn]] void check_failed(const char* file, int line, const char* condition,
                               const std::string& message);
}  // namespace detail

}  // namespace hcp

/// Internal invariant: throws hcp::Error("internal check failed at file:line: cond: msg").
/// The message is streamed only on failure, e.g. HCP_CHECK(n > 0, "n = " << n).
#define HCP_CHECK(condition, message)                                                      \
  do {                                                                                     \
    if (!(condition)) {                                                                    \
      std::ostringstream hcp_check_stream_;                                                \
      hcp_check_stream_ << message;                                                        \
      ::hcp::detail::check_failed(__FILE__, __LINE__, #condition, hcp_check_stream_.str()); \
    }                                                                                      \
  } while (false)
