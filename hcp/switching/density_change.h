// The density-change curve c(t) of the switch-time rule (docs/switch_time.md, the paper's
// Sec. IV-C): a Gaussian KDE of the scalar feature of x_t at every step, evaluated on one grid
// shared by all steps and normalised by its maximum, and c(t) = integral |p_t - p_{t-1}| dx by the
// trapezoid rule.
//
// The bandwidth is Scott's rule for d = 1 as scipy.stats.gaussian_kde computes it:
// h = n^(-1/5) * std, std the sample standard deviation (n - 1). The KDE's constant factors
// cancel in the max-normalisation, so kde_on_grid sums plain exp(-((g - x_i) / h)^2 / 2).
// Torch-free.
#pragma once

#include <vector>

namespace hcp::switching {

/// Scott's bandwidth n^(-1/5) * std (std with n - 1). When std is 0 (all samples equal, or a single
/// sample) it returns the floor 1e-12 * max(1, max_i |x_i|), a positive bandwidth far below any
/// grid spacing (switch_curves raises it to the grid spacing; see switch_rule.h).
/// Throws hcp::Error for no samples or NaN/Inf samples.
double scott_bandwidth(const std::vector<double>& x);

/// The evaluation grid shared by all steps: `points` equally spaced values from
/// min - 3 h_max to max + 3 h_max, min/max over every step's samples and h_max the largest Scott
/// bandwidth of any (non-empty) step; first and last points exact. Throws hcp::Error for
/// points < 2, no samples at all, or NaN/Inf samples.
std::vector<double> evaluation_grid(const std::vector<std::vector<double>>& steps, int points);

/// The Gaussian KDE of x with the given bandwidth at each grid point, divided by its maximum over
/// the grid (so the peak is 1). If every value underflows to 0 (the samples are farther than
/// ~38 bandwidths from every grid point) it returns zeros. Throws hcp::Error for no samples,
/// NaN/Inf samples or a bandwidth that is not positive and finite.
std::vector<double> kde_on_grid(const std::vector<double>& x, const std::vector<double>& grid,
                                double bandwidth);

/// c = integral |p - p_prev| dx over the grid, trapezoid rule (0 for fewer than 2 grid points).
/// Throws hcp::Error when the three lengths differ.
double density_change(const std::vector<double>& p_prev, const std::vector<double>& p,
                      const std::vector<double>& grid);

}  // namespace hcp::switching
