#include "hcp/switching/selection_seeds.h"

#include <algorithm>
#include <string>

#include "hcp/core/error.h"
#include "hcp/core/seeding.h"

namespace hcp::switching {

std::uint64_t selection_seed(std::uint64_t seed, int index) {
  if (index < 0) throw Error("selection_seed: index " + std::to_string(index) + " < 0");
  return index == 0 ? seed : derive_seed(seed, "switch.seed." + std::to_string(index));
}

PrefixSpread prefix_spread(const std::vector<std::int64_t>& prefixes) {
  if (prefixes.empty()) throw Error("prefix_spread: no seeds");
  std::vector<std::int64_t> sorted = prefixes;
  std::sort(sorted.begin(), sorted.end());
  PrefixSpread out;
  out.median = sorted[(sorted.size() - 1) / 2];
  out.min = sorted.front();
  out.max = sorted.back();
  out.median_index = static_cast<std::size_t>(
      std::find(prefixes.begin(), prefixes.end(), out.median) - prefixes.begin());
  return out;
}

}  // namespace hcp::switching
