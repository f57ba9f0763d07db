#include "hcp/eval/wilson_interval.h"

#include <algorithm>
#include <cmath>

#include "hcp/core/error.h"

namespace hcp::eval {

std::optional<WilsonInterval> wilson_interval(int successes, int trials, double z) {
  HCP_CHECK(trials >= 0 && successes >= 0 && successes <= trials,
            "successes = " << successes << ", trials = " << trials);
  if (trials == 0) return std::nullopt;
  const double k = successes;
  const double n = trials;
  const double z2 = z * z;
  const double centre = (k + z2 / 2) / (n + z2);
  const double half = z * std::sqrt(k * (n - k) / n + z2 / 4) / (n + z2);
  // Analytically low = 0 at k = 0 and high = 1 at k = n; the clamp removes the rounding residue.
  return WilsonInterval{std::clamp(centre - half, 0.0, 1.0), std::clamp(centre + half, 0.0, 1.0)};
}

}  // namespace hcp::eval
