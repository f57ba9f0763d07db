// Import of Diffusion Policy's ReplayBuffer zarr (its Push-T demonstrations,
// pusht_cchi_v7_replay.zarr) into an HDF5 dataset (docs/data.md, "Diffusion Policy's zarr"). The
// group holds data/<array> [N, ...] and meta/episode_ends [E]; episodes are split at the ends.
//
// Arrays become the keys of our Push-T env (docs/envs_pusht.md, "Specs"), so a policy trained on
// the file runs in it:
//   data/action [N, 2]           -> actions
//   data/state [N, 5]            -> obs state [N, 6]: agent x, y, block x, y, cos, sin of DP's
//                                   angle (envs/pusht/pusht_state_obs.h says why)
//   data/keypoint [N, 9, 2]      -> obs keypoints [N, 20]: the 9 points, then agent x, y (DP's
//                                   low-dim observation)
//   data/img [N, 96, 96, 3]      -> obs image, uint8 [N, 96, 96, 3] (DP stores 0..255 as float32),
//                                   and obs agent_pos [N, 2] (DP's image policy's companion)
//   any other data/<name>        -> obs <name>, float32 [N, prod(rest)] (n_contacts among them)
// Each episode keeps its index in the source as the attribute "source_episode".
//
// Refused, with one line naming the path (and no output file written): a missing or unknown
// .zgroup or .zarray, what zarr_array.h refuses, episode_ends that are not increasing or do not
// end at N, arrays whose lengths disagree, a missing action or state, image values outside
// 0..255, NaN or Inf.
#pragma once

#include <cstdint>
#include <filesystem>

namespace hcp::data {

struct DpZarrImportOptions {
  bool images = true;  ///< false: skip data/img (and agent_pos): a low-dim file, ~20x faster
};

struct DpZarrImportResult {
  int episodes = 0;
  std::int64_t steps = 0;
  bool images = false;  ///< the file has obs image
};

/// Reads the whole group at `dir`, checks it, and only then writes `out` atomically.
DpZarrImportResult import_dp_zarr(const std::filesystem::path& dir,
                                  const std::filesystem::path& out,
                                  const DpZarrImportOptions& options = {});

}  // namespace hcp::data
