// The digest of a whole `hcp run` (docs/reproducibility.md): the weights of every trained stage,
// every evaluation's episode records and the quality columns of results.csv, in one 16-digit hex
// value that two machines can compare. Under runtime.numerics: portable it is meant to be equal on
// every x86-64 CPU with AVX2 and FMA; experiments/numerics_pin.yaml's is pinned in the tests.
#pragma once

#include <filesystem>
#include <string>
#include <utility>
#include <vector>

namespace hcp::experiment {

struct RunDigest {
  /// One per trained stage, in plan order: "<task> teacher", "<task> student 2", ... and the
  /// digest of its checkpoint's weights (policy/checkpoint.h).
  std::vector<std::pair<std::string, std::string>> weights;
  /// One per evaluation stage: "<task> eval <method>" and the digest of its episodes (eval.json's
  /// "episodes" without their wall-clock times: seeds, steps, success, mode, final lag, ...).
  std::vector<std::pair<std::string, std::string>> episodes;
  std::string results;   ///< digest of results_quality_text(results.csv)
  std::string pipeline;  ///< digest of all of the above, in order
};

/// A results.csv without its timing columns (those whose name has "ms" or "episode_s"): what
/// must be equal between two runs of the same seeds, row by row.
std::string results_quality_text(const std::string& csv_text);

/// The digest of trained stages (name, checkpoint), evaluations (name, eval.json) and the
/// experiment's results.csv.
RunDigest digest_run(const std::vector<std::pair<std::string, std::filesystem::path>>& checkpoints,
                     const std::vector<std::pair<std::string, std::filesystem::path>>& evaluations,
                     const std::filesystem::path& results_csv);

/// digest.json: the digests, the numerics (core/numerics.h) and the CPU they were made on.
void write_run_digest(const std::filesystem::path& file, const RunDigest& digest);

}  // namespace hcp::experiment
