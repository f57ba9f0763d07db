// Import of D3IL's Avoiding human demonstrations into an HDF5 dataset (docs/data.md): the demos
// decoded by d3il_demo.h become float32 episodes. Files are read in sorted file-name order; each
// episode keeps its file name as the attribute "source_file".
#pragma once

#include <cstdint>
#include <filesystem>

#include "hcp/data/d3il_demo.h"
#include "hcp/data/episode.h"

namespace hcp::data {

/// float32 episode (obs key kD3ilObsKey, attr source_file) from a demo.
Episode to_episode(const D3ilDemo& demo);

struct D3ilImportResult {
  int episodes = 0;
  std::int64_t steps = 0;
};

/// Reads every demo of `dir` (all must decode) and only then writes `out` atomically.
D3ilImportResult import_d3il_avoiding(const std::filesystem::path& dir,
                                      const std::filesystem::path& out);

}  // namespace hcp::data
