// One-dimensional Gaussian mixtures fitted by EM, and the choice of the number of components by
// BIC: the mode count K(t) and the mode gap(t) of the switch-time rule (docs/switch_time.md, the
// paper's Sec. IV-C).
//
// Everything is deterministic (no random initialisation): the same samples give bit-identical
// mixtures. Initialisation: the k means at the (i + 0.5)/k quantiles of the sorted samples
// (linear interpolation between order statistics), refined by a few 1-D k-means (Lloyd)
// iterations; equal weights; every variance = (sample variance) / k. EM then runs to a relative
// tolerance on the log-likelihood. Variances are floored at
// variance_floor_ratio * var(x) + variance_floor_absolute (var(x) the maximum-likelihood variance,
// /n) so that a component cannot collapse onto one sample. Responsibilities use log-sum-exp.
// Components are returned sorted by mean, ascending. Torch-free.
#pragma once

#include <vector>

namespace hcp::switching {

/// EM settings (plain defaults; the integrator maps them from YAML).
struct GmmSettings {
  int max_iterations = 500;                ///< EM iterations at most (0: the initialisation only)
  double tolerance = 1e-10;                ///< stop when |dlogL| <= tolerance * (1 + |logL|)
  int kmeans_iterations = 10;              ///< Lloyd refinements of the quantile means (0: none)
  double variance_floor_ratio = 1e-6;      ///< variance floor, relative to the data variance ...
  double variance_floor_absolute = 1e-12;  ///< ... plus this absolute term
};

/// A fitted 1-D mixture, components sorted by mean ascending.
struct GaussianMixture {
  std::vector<double> weights;    ///< mixing weights, sum 1
  std::vector<double> means;      ///< ascending
  std::vector<double> variances;  ///< each >= the variance floor
  double log_likelihood = 0.0;    ///< sum_i log sum_k w_k N(x_i | mu_k, var_k) at these parameters
  double bic = 0.0;               ///< -2 logL + (3K - 1) ln n   (0 for n = 0)
  int iterations = 0;             ///< EM iterations run
  bool converged = false;         ///< the tolerance was met (true for the degenerate cases)

  int components() const { return static_cast<int>(means.size()); }
};

/// Fits a k-component mixture to x by EM (see the file comment for initialisation and floor).
/// Degenerate samples (fewer than 2, or all equal) give one component at their mean (0 for no
/// samples) with the floor variance, whatever k is; converged = true, iterations = 0.
/// k = 1 is the closed-form maximum-likelihood fit (mean, variance /n; iterations = 0).
/// k larger than the number of distinct values still runs (select_mixture skips such k).
/// Throws hcp::Error on NaN/Inf samples, k < 1 or invalid settings.
GaussianMixture fit_gaussian_mixture(const std::vector<double>& x, int k,
                                     const GmmSettings& settings = GmmSettings{});

/// The BIC choice among 1..k_max components.
struct MixtureSelection {
  int k = 1;                ///< argmin BIC (the smallest k on ties)
  GaussianMixture mixture;  ///< the chosen fit, means ascending
  std::vector<double> bic;  ///< bic[k - 1] for k = 1..k_max; +infinity where k was skipped
};

/// Fits 1..k_max components and picks the smallest BIC. k larger than the number of distinct
/// values of x is skipped (its bic entry stays +infinity). Fewer than 2 samples or zero variance:
/// K = 1 (no exception). Throws hcp::Error on NaN/Inf samples or k_max < 1.
MixtureSelection select_mixture(const std::vector<double>& x, int k_max,
                                const GmmSettings& settings = GmmSettings{});

/// gap: the smallest distance between neighbouring sorted means; 0 for one component.
double smallest_mean_gap(const GaussianMixture& mixture);

}  // namespace hcp::switching
