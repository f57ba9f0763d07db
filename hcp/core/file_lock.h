// An advisory lock on a file (flock), held for the lifetime of a FileLock: `hcp run` locks its
// experiment folder, and each stage it runs. The kernel drops the lock when the process ends in
// any way (kill -9 included), so a lock left by a dead process never blocks: the file stays, but
// holds no lock. The holder writes its pid into the file so that the one refused can name it.
#pragma once

#include <filesystem>
#include <optional>
#include <string>

#include "hcp/core/error.h"

namespace hcp {

/// Another process holds the lock (exit code 2: the request cannot be served now).
class LockedError : public Error {
 public:
  explicit LockedError(const std::string& message) : Error(message) {}
  int exit_code() const noexcept override { return 2; }
};

class FileLock {
 public:
  /// Locks `path` (created with its folder when missing) without waiting. nullopt when another
  /// process holds it; `holder` then gets the pid it wrote ("" when unknown). Throws hcp::Error
  /// when the file cannot be opened.
  static std::optional<FileLock> try_acquire(const std::filesystem::path& path,
                                             std::string* holder = nullptr);
  /// Locks `path`, waiting for the holder to release it.
  static FileLock acquire(const std::filesystem::path& path);

  FileLock(FileLock&& other) noexcept;
  FileLock& operator=(FileLock&& other) noexcept;
  FileLock(const FileLock&) = delete;
  FileLock& operator=(const FileLock&) = delete;
  ~FileLock();

  const std::filesystem::path& path() const { return path_; }

 private:
  FileLock(int fd, std::filesystem::path path);
  void write_pid();
  int fd_ = -1;
  std::filesystem::path path_;
};

}  // namespace hcp
