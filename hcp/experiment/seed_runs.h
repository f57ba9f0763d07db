// `run.seeds: [0, 1, 2]` (docs/experiments.md, "Seed-to-seed spread"): the whole pipeline once per
// training seed (runtime.seed), and a table of each row's success over the seeds (mean and range)
// next to the pooled 95% interval, so that a reader sees which differences between rows are
// larger than a retraining moves them.
//
// Seed s runs as experiment <name>_seed<s> (its results, report and digest in root/<name>_seed<s>/)
// on the stage folders of run.stages_of, or of <name>: stages that do not depend on the seed (the
// collected dataset) are shared, and a seed already run by that experiment is reused from its
// cache. The spread table goes to root/<name>/seeds.md and seeds.csv.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "hcp/experiment/pipeline.h"

namespace hcp::experiment {

/// One row of the spread table: a method on a task over the seeds.
struct SeedSpreadRow {
  std::string task, method;
  std::vector<int> nfe;          ///< per seed (t_s* auto's N_s may differ per seed)
  int nfe_min = 0, nfe_max = 0;  ///< over the seeds
  std::vector<double> success;   ///< per seed, in run.seeds order, 0..1
  std::vector<int> seed_successes, seed_episodes;  ///< per seed
  double mean = 0, min = 0, max = 0;
  int successes = 0, episodes = 0;         ///< pooled over the seeds
  double pooled_low = 0, pooled_high = 0;  ///< 95% Wilson interval of the pooled rate
  std::vector<double> entropy;             ///< per seed, bits
};

struct SeedRunsResult {
  std::filesystem::path folder;  ///< where seeds.md and seeds.csv are
  std::vector<std::int64_t> seeds;
  std::vector<PipelineResult> runs;  ///< one per seed
  std::vector<SeedSpreadRow> rows;
  std::string markdown;  ///< seeds.md (the table `hcp run` prints)
  double wall_s = 0;     ///< all seeds' pipelines
};

/// The spread of `runs` (one PipelineResult per seed, same methods and tasks) as rows.
std::vector<SeedSpreadRow> seed_spread(const std::vector<PipelineResult>& runs);

/// seeds.md's text for `rows`.
std::string seed_spread_markdown(const std::vector<std::int64_t>& seeds,
                                 const std::vector<SeedSpreadRow>& rows, const std::string& name);

/// Runs the pipeline of `input` once per seed of its run.seeds (which must not be empty) and
/// writes seeds.md and seeds.csv. --only and --emit are refused with seeds (give runtime.seed).
SeedRunsResult run_seeds(const PipelineInput& input, const PipelineOptions& options);

}  // namespace hcp::experiment
