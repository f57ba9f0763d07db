// Beta schedules and cumulative alphas of the DDPM teacher (docs/teacher.md, the paper's Eq. 2).
//
// Index t = 0..K-1, t = 0 the least noisy step. Everything is computed in float64 with plain
// doubles, in the order of the independent reference (shared/reference/ddpm_schedules.json), which
// it matches to the last bit. diffusers differs here: it builds the cosine betas from Python floats
// but stores them, the linear betas (torch.linspace) and alphas_cumprod (torch.cumprod) as float32.
// We keep float64 because float32 tables would be off by ~1e-8 absolute everywhere, and 1 - beta
// at the capped step (beta = 0.999, so 1 - beta = 0.001) by ~1e-5 relative, which the sigma
// alignment (Eq. 4, sigma ~ 1/sqrt(ac)) carries into sigma_max. The steps cast the float64
// coefficients to the sample's dtype, so a float32 sampler differs from diffusers' only by float32
// rounding. Torch-free.
#pragma once

#include <cstdint>
#include <vector>

#include "hcp/diffusion/noise_schedule_settings.h"

namespace hcp::diffusion {

/// The tables one schedule defines, each of length K.
struct BetaSchedule {
  std::vector<double> betas;           ///< beta_t, t = 0..K-1
  std::vector<double> alphas_cumprod;  ///< ac_t = prod_{i<=t} (1 - beta_i)  (Eq. 2)
};

/// The improved-DDPM cosine schedule (Nichol & Dhariwal), diffusers' `squaredcos_cap_v2`:
/// beta_i = min(1 - f((i+1)/K) / f(i/K), max_beta), f(u) = cos((u + 0.008) / 1.008 * pi/2)^2.
std::vector<double> squaredcos_cap_v2_betas(int64_t num_train_timesteps, double max_beta = 0.999);

/// K betas evenly spaced from beta_start to beta_end inclusive (torch.linspace; K = 1: {start}).
std::vector<double> linear_betas(int64_t num_train_timesteps, double beta_start, double beta_end);

/// Eq. 2: ac_t = prod_{i=0}^{t} (1 - beta_i), a running product in index order.
std::vector<double> cumulative_alphas(const std::vector<double>& betas);

/// The schedule the settings name (validated first: throws hcp::ConfigError).
BetaSchedule make_beta_schedule(const NoiseScheduleSettings& settings);

}  // namespace hcp::diffusion
