#include "hcp/core/run_dir.h"

#include <ctime>
#include <system_error>

#include "hcp/core/error.h"

namespace fs = std::filesystem;

namespace hcp {
namespace {

std::string safe_name(const std::string& name) {
  std::string out;
  for (char c : name) {
    const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
                    c == '.' || c == '_' || c == '-';
    out += ok ? c : '_';
  }
  return out.empty() ? "run" : out;
}

std::string format_time(std::time_t t, const char* format) {
  std::tm local{};
  localtime_r(&t, &local);
  char buffer[32];
  std::strftime(buffer, sizeof buffer, format, &local);
  return buffer;
}

}  // namespace

fs::path experiment_dir(const RunDirSettings& settings, const std::string& name) {
  return fs::path(settings.root) / safe_name(name);
}

RunDir create_run_dir(const RunDirSettings& settings, const std::string& name,
                      std::chrono::system_clock::time_point when) {
  const std::time_t t = std::chrono::system_clock::to_time_t(when);
  const fs::path day = fs::path(settings.root) / format_time(t, "%Y-%m-%d");
  const std::string base = format_time(t, "%H-%M-%S") + "_" + safe_name(name);
  std::error_code ec;
  fs::create_directories(day, ec);
  if (ec) throw Error("cannot create run folder under '" + day.string() + "': " + ec.message());
  for (int attempt = 1; attempt < 1000; ++attempt) {
    const fs::path candidate = day / (attempt == 1 ? base : base + "_" + std::to_string(attempt));
    // create_directory is atomic: it returns false when the folder already exists, so two runs
    // started in the same second never share a folder.
    if (fs::create_directory(candidate, ec)) return RunDir{candidate};
    if (ec) throw Error("cannot create run folder '" + candidate.string() + "': " + ec.message());
  }
  throw Error("cannot create a run folder for '" + base + "' in '" + day.string() + "'");
}

}  // namespace hcp
