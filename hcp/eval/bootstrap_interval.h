// The percentile bootstrap of a mean (Efron): resample the values with replacement, take the
// 2.5% and 97.5% quantiles of the resampled means. Used for the Score of Push-T tables (the mean
// of each episode's maximum reward, docs/evaluation.md), whose values are not 0/1, so the Wilson
// interval of Acc. does not apply. Resampling uses a fixed-seed portable generator: the same
// values give the same interval on every machine.
#pragma once

#include <optional>
#include <vector>

namespace hcp::eval {

struct MeanInterval {
  double mean = 0.0;
  double low = 0.0;   ///< 2.5% quantile of the bootstrap means
  double high = 0.0;  ///< 97.5% quantile
};

/// nullopt for no values; `resamples` >= 1.
std::optional<MeanInterval> bootstrap_mean_interval(const std::vector<double>& values,
                                                    int resamples = 10000);

}  // namespace hcp::eval
