// The switch time over several seeds (`switch.seeds`): the selection moves with the noise of the
// teacher chains it draws (on the quickstart teacher N_s = 47 at seed 0 and 50 at seed 1), so the
// stage draws its chains under several seeds, runs the whole selection for each, and uses the
// median N_s (docs/switch_time.md). Torch-free.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

namespace hcp::switching {

/// The root of the chain noise of selection seed `index` (0-based): `seed` itself for index 0,
/// so that `switch.seeds: 1` is the single selection of before, and
/// derive_seed(seed, "switch.seed.<index>") for the others. Throws hcp::Error for index < 0.
std::uint64_t selection_seed(std::uint64_t seed, int index);

/// The median and the range of the per-seed prefixes N_s (in seed order).
struct PrefixSpread {
  std::size_t median_index = 0;  ///< the first seed whose N_s is the median
  std::int64_t median = 0;       ///< the lower median for an even count: an N_s a seed selected
  std::int64_t min = 0;
  std::int64_t max = 0;
};

/// The median is the middle of the sorted values, and for an even count the lower of the two
/// middle ones (the prefix one of the seeds selected, never a mean between two). Throws
/// hcp::Error for an empty list.
PrefixSpread prefix_spread(const std::vector<std::int64_t>& prefixes);

}  // namespace hcp::switching
