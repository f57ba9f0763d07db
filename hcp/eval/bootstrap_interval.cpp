#include "hcp/eval/bootstrap_interval.h"

#include <algorithm>
#include <random>

#include "hcp/core/quantile.h"
#include "hcp/core/seeding.h"

namespace hcp::eval {

std::optional<MeanInterval> bootstrap_mean_interval(const std::vector<double>& values,
                                                    int resamples) {
  if (values.empty()) return std::nullopt;
  MeanInterval out;
  for (double v : values) out.mean += v;
  out.mean /= static_cast<double>(values.size());
  std::mt19937_64 rng = make_rng(0, "eval/bootstrap");
  const std::size_t n = values.size();
  std::vector<double> means(static_cast<std::size_t>(std::max(resamples, 1)));
  for (double& mean : means) {
    double sum = 0.0;
    for (std::size_t i = 0; i < n; ++i) {
      // unit_uniform is in [0, 1): a portable index draw (no <random> distribution).
      const auto k = std::min(n - 1, static_cast<std::size_t>(unit_uniform(rng) * n));
      sum += values[k];
    }
    mean = sum / static_cast<double>(n);
  }
  out.low = quantile(means, 0.025);
  out.high = quantile(means, 0.975);
  return out;
}

}  // namespace hcp::eval
