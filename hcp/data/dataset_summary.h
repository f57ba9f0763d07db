// What `hcp info dataset FILE.h5` reports: sizes, per-array shape/type/range, episode lengths,
// environment metadata, and (when an env fills it) how many episodes show each mode.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "hcp/data/dataset_file.h"
#include "hcp/data/episode.h"

namespace hcp::data {

/// Range of one array over every step of every episode.
struct ArrayStats {
  std::string name;  ///< "actions" or "obs/<key>"
  ElementType type = ElementType::kFloat32;
  std::vector<std::int64_t> step_shape;  ///< shape of one step, e.g. [2] or [96, 96, 3]
  /// True for float32 arrays with at most kMaxPerDimension values per step: then min/max hold
  /// one entry per value of the (flattened) step; otherwise (images, wide arrays) one overall.
  bool per_dimension = false;
  std::vector<double> min;
  std::vector<double> max;
};

/// Low-dim arrays up to this many values per step get a per-dimension range.
inline constexpr std::int64_t kMaxPerDimension = 16;

struct DatasetSummary {
  std::string file;      ///< the file (or source) summarized
  std::string env;       ///< DatasetMeta::env
  std::string env_args;  ///< DatasetMeta::env_args (JSON)
  std::int64_t num_episodes = 0;
  std::int64_t total_steps = 0;
  std::int64_t min_length = 0;  ///< episode length, steps
  double mean_length = 0.0;
  std::int64_t max_length = 0;
  ArrayStats actions;
  std::vector<ArrayStats> obs;  ///< sorted by key
  /// Episodes per behaviour mode (e.g. "left" -> 12), filled by an env-specific labeller after
  /// summarizing; printed only when non-empty.
  std::map<std::string, int> mode_counts;
};

/// Reads every episode of `file` once, one at a time (memory stays at one episode).
DatasetSummary summarize_dataset(const DatasetFile& file);

/// The same for episodes in memory; validates them first (validate_episodes, naming `source`).
DatasetSummary summarize_episodes(const std::vector<Episode>& episodes, const DatasetMeta& meta,
                                  const std::string& source);

/// Human-readable, multi-line text (ends with a newline).
std::string format_dataset_summary(const DatasetSummary& summary);

}  // namespace hcp::data
