// Run folders: runs/<YYYY-MM-DD>/<HH-MM-SS>_<name>/ holding config.yaml (the resolved config),
// log.txt and metrics.csv, plus whatever a command writes there.
#pragma once

#include <chrono>
#include <filesystem>
#include <string>

#include "hcp/core/settings_io.h"

namespace hcp {

struct RunDirSettings {
  std::string root = "runs";  ///< parent folder of all run folders (relative to the current folder)
};

template <class V>
void visit_fields(V& v, RunDirSettings& s) {
  v.field("root", s.root);
}

/// The folder of one run and its standard files.
struct RunDir {
  std::filesystem::path path;
  std::filesystem::path config() const { return path / "config.yaml"; }
  std::filesystem::path log() const { return path / "log.txt"; }
  std::filesystem::path metrics() const { return path / "metrics.csv"; }
};

/// Creates root/<date>/<time>_<name> (local time of `when`); a second run in the same second gets
/// a "_2", "_3", ... suffix. `name` is reduced to [A-Za-z0-9._-].
RunDir create_run_dir(const RunDirSettings& settings, const std::string& name,
                      std::chrono::system_clock::time_point when = std::chrono::system_clock::now());

}  // namespace hcp
