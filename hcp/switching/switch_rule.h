// The switch-time rule t_s* (docs/switch_time.md, the paper's Sec. IV-C): per step of the
// teacher's reverse DDPM chain, the mode gap of a BIC-selected 1-D Gaussian mixture (smoothed),
// the noise share 1 - alphas_cumprod(t) and the KDE density change c(t); t_s* is the earliest
// step, in sampling order, where all three criteria hold:
//   gap_smoothed >= tau  AND  1 - alphas_cumprod(t) <= eta  AND  c >= (1 - gamma) * max c.
// Everything is in sampling order: index 0 is the first step of the reverse chain (t = K - 1),
// the last index t = 0. Torch-free; the caller draws the samples and computes the features
// (principal_component.h).
#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include "hcp/switching/gaussian_mixture.h"

namespace hcp::switching {

/// Trailing moving average in sampling order: out[i] = mean of v[max(0, i - w + 1) .. i], the
/// current step and the w - 1 steps before it in sampling order (the noisier ones); the first
/// w - 1 entries average over the steps available. w = 1 is the identity. Throws hcp::Error for
/// w < 1.
std::vector<double> moving_average(const std::vector<double>& v, int w);

/// The per-step curves, all of one length, in sampling order.
struct SwitchCurves {
  std::vector<int> t;                ///< the timestep of each entry (descending)
  std::vector<int> k;                ///< BIC-selected mixture components K(t)
  std::vector<double> gap;           ///< smallest gap between neighbouring sorted means (0: K = 1)
  std::vector<double> gap_smoothed;  ///< moving_average(gap, window)
  std::vector<double> noise_share;   ///< 1 - alphas_cumprod(t)
  std::vector<double> change;        ///< c(t); 0 at the first entry
};

/// The thresholds. The defaults are placeholders, not tuned values (the integrator sets them).
struct SwitchRule {
  double tau = 0.1;    ///< gap_smoothed >= tau
  double eta = 0.5;    ///< 1 - alphas_cumprod(t) <= eta
  double gamma = 0.5;  ///< c >= (1 - gamma) * max c, gamma in [0, 1]
  int window = 5;      ///< the w passed to switch_curves (apply_switch_rule reads gap_smoothed)
};

/// The outcome. found = false: no step meets all three, `reason` says which criterion (or pair)
/// was never met, and the caller falls back to its configured prefix.
struct SwitchDecision {
  bool found = false;
  std::size_t index = 0;  ///< the entry in the curves (valid when found)
  int t = -1;             ///< curves.t[index] (-1 when not found)
  std::string reason;     ///< when found: the values at t; otherwise why nothing was found
};

/// Scans in sampling order and returns the earliest entry meeting all three criteria. max c is
/// over all entries; when it is 0 the change criterion holds everywhere. Throws hcp::Error for
/// curves of different lengths or gamma outside [0, 1]. Empty curves: not found.
SwitchDecision apply_switch_rule(const SwitchCurves& curves, const SwitchRule& rule);

/// The curves for the features of every step (features_per_step[s] = the N features of x_t at
/// step s, t[s] strictly descending, alphas_cumprod_at_t[s] = alphas_cumprod(t[s])):
/// select_mixture(k_max) -> k and gap; moving_average(gap, window); 1 - alphas_cumprod; one
/// evaluation_grid(grid_points) for all steps; kde_on_grid with each step's Scott bandwidth,
/// raised to the grid spacing where it is smaller (only for nearly degenerate steps, whose KDE the
/// grid could not resolve anyway); change[s] = density_change(p[s-1], p[s]), change[0] = 0.
/// Throws hcp::Error on mismatched lengths, an empty step, t not strictly descending,
/// alphas_cumprod outside [0, 1], NaN/Inf features, k_max < 1, window < 1 or grid_points < 2.
SwitchCurves switch_curves(const std::vector<std::vector<double>>& features_per_step,
                           const std::vector<int>& t,
                           const std::vector<double>& alphas_cumprod_at_t, int k_max, int window,
                           int grid_points = 512, const GmmSettings& settings = GmmSettings{});

}  // namespace hcp::switching
