// The Wilson score interval of a success rate (Wilson 1927): the confidence interval the results
// tables print next to every Acc. At the sample sizes of an evaluation (100 episodes) the rate
// alone hides about +-10 points of sampling noise at 50%, and unlike the normal approximation the
// Wilson interval stays inside [0, 1] and does not collapse to a point at 0 or n successes.
//
// Torch-free: std, and hcp/core/error.h for the argument check.
#pragma once

#include <optional>

namespace hcp::eval {

/// The two-sided 95% standard-normal quantile.
constexpr double kZ95 = 1.959964;

/// A confidence interval of a proportion, both bounds in 0..1.
struct WilsonInterval {
  double low = 0;   ///< lower bound, 0..1
  double high = 0;  ///< upper bound, 0..1
};

/// The Wilson score interval of `successes` out of `trials` at quantile `z`:
///   centre = (k + z^2/2) / (n + z^2),  half-width = z sqrt(k (n - k) / n + z^2/4) / (n + z^2).
/// No interval (nullopt) for 0 trials. Throws hcp::Error unless 0 <= successes <= trials.
std::optional<WilsonInterval> wilson_interval(int successes, int trials, double z = kZ95);

}  // namespace hcp::eval
