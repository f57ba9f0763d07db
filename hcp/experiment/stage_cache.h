// The cache of `hcp run`'s stages. Each stage instance has a folder named by the digest of the
// config it depends on (its key); inside, stage.json records that the stage finished, with the
// digests of the inputs it consumed (the upstream stages' outputs) and of its own output:
//
//   started.json   written when the stage starts: key and input digests
//   stage.json     written (atomically) when it finishes: the same, plus output digest, seconds
//                  and a summary
//
// A stage is cached when stage.json exists, its input digests equal the current ones and its
// output file is there. A folder with started.json but no stage.json is an interrupted stage: it
// resumes (training continues from its newest checkpoint) when the inputs are unchanged, else it
// is cleared and starts again.
#pragma once

#include <nlohmann/json.hpp>

#include <filesystem>
#include <map>
#include <optional>
#include <string>

namespace hcp::experiment {

struct StageRecord {
  std::string stage;                          ///< dataset | teacher | student | eval
  std::string key;                            ///< digest of the config the stage depends on
  std::map<std::string, std::string> inputs;  ///< upstream name -> digest of its output
  std::string output;                         ///< the main output file, relative to the folder
  std::string output_digest;
  double seconds = 0.0;                       ///< wall time of the run that finished it
  nlohmann::json summary = nlohmann::json::object();  ///< stage-specific figures (metrics, ...)
};

/// stage.json (finished) or started.json of `folder`; nullopt when missing or unreadable.
std::optional<StageRecord> read_stage_record(const std::filesystem::path& folder,
                                             const std::string& file = "stage.json");
void write_stage_record(const std::filesystem::path& folder, const StageRecord& record,
                        const std::string& file = "stage.json");

/// Lower-case letters, digits and '-' ("HCP w/o t_s*" -> "hcp-w-o-t-s").
std::string slug(const std::string& name);

}  // namespace hcp::experiment
