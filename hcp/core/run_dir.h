// Run folders: runs/<YYYY-MM-DD>/<HH-MM-SS>_<name>/ holding config.yaml (the resolved config),
// log.txt and metrics.csv, plus whatever a command writes there.
#pragma once

#include <chrono>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "hcp/core/settings_io.h"

namespace hcp {

struct RunDirSettings {
  std::string root = "runs";  ///< parent folder of all run folders (relative to the current folder)
  /// `hcp run`: the experiment whose stage folders this one uses (root/<stages_of>/); empty = its
  /// own. An ablation that sets it to "quickstart" reuses the quickstart's teacher and student.
  std::string stages_of;
  /// `hcp run`: training seeds; non-empty runs the whole pipeline once per seed (runtime.seed)
  /// and adds the table of each row's spread over them (experiment/seed_runs.h).
  std::vector<std::int64_t> seeds;
};

template <class V>
void visit_fields(V& v, RunDirSettings& s) {
  v.field("root", s.root);
  v.field("stages_of", s.stages_of);
  v.field("seeds", s.seeds);
}

/// The folder of one run and its standard files.
struct RunDir {
  std::filesystem::path path;
  std::filesystem::path config() const { return path / "config.yaml"; }
  std::filesystem::path log() const { return path / "log.txt"; }
  std::filesystem::path metrics() const { return path / "metrics.csv"; }
};

/// root/<name> (name reduced to [A-Za-z0-9._-]): the folder of an experiment run by `hcp run`,
/// which is the same on every run so that its stages can be reused.
std::filesystem::path experiment_dir(const RunDirSettings& settings, const std::string& name);

/// Creates root/<date>/<time>_<name> (local time of `when`); a second run in the same second gets
/// a "_2", "_3", ... suffix. `name` is reduced to [A-Za-z0-9._-].
RunDir create_run_dir(const RunDirSettings& settings, const std::string& name,
                      std::chrono::system_clock::time_point when = std::chrono::system_clock::now());

}  // namespace hcp
