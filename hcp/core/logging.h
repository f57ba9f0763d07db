// Logging through spdlog: one logger, console (stderr, so stdout stays for data) and optionally
// a run folder's log.txt. Use spdlog::info(...) etc. anywhere after init_logging().
#pragma once

#include <filesystem>
#include <memory>
#include <string>

namespace hcp {

/// Installs the default logger with a console sink. level: trace|debug|info|warn|error|off.
/// Throws UsageError for an unknown level.
void init_logging(const std::string& level = "info");

/// Adds a file sink (appending) so that every later message also goes to `path`.
void log_to_file(const std::filesystem::path& path);

/// Flushes and removes file sinks (at the end of a run).
void close_log_files();

/// A file sink for the lifetime of the object (a pipeline stage's own log.txt): messages go to
/// `path` as well as to every other sink; the destructor removes only this sink. With
/// `this_thread_only`, only the messages of the thread that made it go to `path` (stages that
/// run side by side, each on its own thread).
class ScopedLogFile {
 public:
  explicit ScopedLogFile(const std::filesystem::path& path, bool this_thread_only = false);
  ~ScopedLogFile();
  ScopedLogFile(const ScopedLogFile&) = delete;
  ScopedLogFile& operator=(const ScopedLogFile&) = delete;

 private:
  std::shared_ptr<void> sink_;  ///< the spdlog sink (type-erased: spdlog stays out of this header)
};

}  // namespace hcp
