// Scripted-expert demonstrations of an env (`hcp collect` and the dataset stage of `hcp run`):
// only successful episodes are kept, each labelled with its mode, and written atomically in the
// dataset layout of hcp/data/dataset_file.h (robomimic).
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "envs/env_settings.h"
#include "hcp/eval/diversity.h"
#include "hcp/experiment/pipeline_settings.h"

namespace hcp::experiment {

struct CollectRequest {
  envs::EnvSettings env;
  CollectSettings collect;           ///< episodes, seed, mode policy
  std::filesystem::path out;         ///< the HDF5 file
  std::filesystem::path figure;      ///< optional PNG of every demonstration, coloured by mode
};

struct CollectSummary {
  int kept = 0;          ///< demonstrations written
  int attempts = 0;      ///< expert episodes run
  int successes = 0;     ///< successful ones (kept + mode mismatches)
  int collisions = 0;
  int timeouts = 0;
  int mismatches = 0;    ///< succeeded in another mode than asked
  int given_up = 0;      ///< demos for which every attempt failed
  std::int64_t min_steps = 0, max_steps = 0;
  double mean_steps = 0.0;
  double lag_mean = -1.0, lag_p95 = -1.0;  ///< controller lag (m) where the env reports it; -1 = none
  int num_modes = 0;
  eval::ModeDiversity diversity;           ///< of the kept demonstrations
  double seconds = 0.0;
};

/// Collects request.collect.episodes demonstrations (up to 10 fresh seeds each). Throws
/// UsageError for a bad mode, Error when the expert succeeded in no episode (nothing written).
CollectSummary collect_demonstrations(const CollectRequest& request);

/// The summary as the lines `hcp collect` prints (success rate, steps, lag, modes, histogram).
std::string format_collect_summary(const CollectSummary& summary);

}  // namespace hcp::experiment
