// Order statistics of measurements (latencies, lags): one definition for benchmarks, rollout
// metrics and the data commands.
#pragma once

#include <algorithm>
#include <cmath>
#include <vector>

namespace hcp {

/// The q-quantile (q in 0..1) of `values`, interpolating linearly between order statistics
/// (numpy's default); 0 for no values.
inline double quantile(std::vector<double> values, double q) {
  if (values.empty()) return 0.0;
  std::sort(values.begin(), values.end());
  const double position = std::clamp(q, 0.0, 1.0) * static_cast<double>(values.size() - 1);
  const auto lower = static_cast<std::size_t>(std::floor(position));
  const std::size_t upper = std::min(lower + 1, values.size() - 1);
  return values[lower] + (position - static_cast<double>(lower)) * (values[upper] - values[lower]);
}

}  // namespace hcp
