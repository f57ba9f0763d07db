// The affine relabel of the top of the probability-flow ODE (docs/method.md, "The jump from high
// noise"). In the VE variable the PF-ODE is dx/dsigma = (x - D(x, sigma)) / sigma (Karras et al.
// Eq. 3 with s = 1). While the denoiser D stays at one point m -- true at the top of the grid,
// where the signal-to-noise ratio is ~1e-7 and E[x0 | x_t] is the conditional data mean -- its
// solution is the ray
//   x_ve(sigma_c) = m + (sigma_c / sigma_t) (x_ve(sigma_t) - m),
// so a jump from t > t_c can start from t_c instead, where the student's error gain
// (sigma - sigma_min) is 1.9 at t_c = 54 instead of 1623 at t = K - 1. With x_vp = alpha x_ve the
// map is x_vp(t_c) = x_scale x_vp(t) + mean_scale m. m is the teacher's clipped x0_hat of the last
// step it ran before the jump, so the relabel folds into that step's scalars (no extra NFE), or,
// with no step before the jump, into one denoising step at t (1 NFE).
//
// Torch-free scalars, computed in float64 from the DDPM scheduler's alphas_cumprod.
#pragma once

#include <cstdint>

#include "hcp/diffusion/step_coefficients.h"

namespace hcp::diffusion {

class DdpmScheduler;

/// x_vp(to) = x_scale x_vp(from) + mean_scale m, the ODE's ray from grid index `from` to `to`.
struct AffineRelabel {
  std::int64_t from = 0;    ///< the grid index the state is at
  std::int64_t to = 0;      ///< the grid index it is relabelled to (< from)
  double x_scale = 1.0;     ///< alpha_to sigma_to / (sigma_from alpha_from)
  double mean_scale = 0.0;  ///< alpha_to (1 - sigma_to / sigma_from)
};

/// The ray from `from` down to `to` (0 <= to < from <= K - 1; hcp::Error otherwise), with
/// sigma = sqrt((1 - ac) / ac) and alpha = sqrt(ac) as SigmaSchedule has them.
AffineRelabel affine_relabel(const DdpmScheduler& schedule, std::int64_t from, std::int64_t to);

/// `step` followed by `relabel`, with m = the step's own clipped x0_hat: one step whose eps is
/// still evaluated at step.timestep. The step must land on relabel.from.
StepCoefficients then_relabel(const StepCoefficients& step, const AffineRelabel& relabel);

/// The relabel as a step of its own at relabel.from: the teacher's clipped x0_hat there is m
/// (one teacher evaluation), no noise.
StepCoefficients relabel_step(const DdpmScheduler& schedule, const AffineRelabel& relabel);

}  // namespace hcp::diffusion
