// The DDPM teacher's noise schedule and reverse step, with diffusers' DDPMScheduler semantics
// (docs/teacher.md, the paper's Sec. IV-A; Ho et al. 2020, Eqs. 6-7 and 15).
//
// Tensor contracts: samples x are action trajectories [B, T, Da] (any shape with the batch first
// works); eps is the model's noise prediction, same shape as x; tables are [K] float64 on the CPU.
// The steps compute their scalar coefficients in float64 from the tables and apply them in the
// dtype and on the device of the sample (float32 typically).
#pragma once

#include <ATen/core/Tensor.h>

#include <cstdint>
#include <vector>

#include "hcp/diffusion/beta_schedule.h"
#include "hcp/diffusion/noise_schedule_settings.h"
#include "hcp/diffusion/step_coefficients.h"

namespace hcp::diffusion {

class DdpmScheduler {
 public:
  /// Validates the settings (hcp::ConfigError) and builds the float64 tables.
  explicit DdpmScheduler(const NoiseScheduleSettings& settings = NoiseScheduleSettings());

  const NoiseScheduleSettings& settings() const { return settings_; }
  /// K.
  int64_t num_train_timesteps() const { return settings_.num_train_timesteps; }
  /// The same tables as plain doubles (betas, alphas_cumprod).
  const BetaSchedule& tables() const { return tables_; }
  /// [K] float64, CPU.
  const at::Tensor& betas() const { return betas_; }
  /// [K] float64, CPU: ac_t = prod_{i<=t} (1 - beta_i) (Eq. 2).
  const at::Tensor& alphas_cumprod() const { return alphas_cumprod_; }
  /// ac_t for t in [0, K); t = -1 gives 1 (the "one" diffusers uses before the first step).
  double alpha_cumprod(int64_t t) const;

  /// K / N (integer division, as diffusers). Throws hcp::Error unless 1 <= N <= K.
  int64_t step_ratio(int64_t num_inference_steps) const;
  /// diffusers' set_timesteps (steps_offset 0), in sampling (descending) order, by the settings'
  /// timestep_spacing: trailing round(K - i K / N) - 1 for i = 0..N-1 (starts at K - 1), or
  /// leading [(N-1) r, ..., r, 0] with r = K / N. Throws hcp::Error unless 1 <= N <= K.
  std::vector<int64_t> inference_timesteps(int64_t num_inference_steps) const;
  /// The timestep after t in inference_timesteps(N) (t must be one of them); -1 after the last.
  /// For leading spacing t - K / N (negative after the last step), as diffusers.
  int64_t prev_timestep(int64_t t, int64_t num_inference_steps) const;

  /// The forward process q(x_t | x0): sqrt(ac_t) x0 + sqrt(1 - ac_t) noise, per sample.
  /// x0, noise [B, ...] (same shape); timesteps [B] int64 in [0, K) (checked when on the CPU).
  at::Tensor add_noise(const at::Tensor& x0, const at::Tensor& noise,
                       const at::Tensor& timesteps) const;

  /// x0_hat = (x_t - sqrt(1 - ac_t) eps) / sqrt(ac_t) (Ho et al. Eq. 15), not clipped; t in [0, K).
  at::Tensor predict_x0(const at::Tensor& eps, int64_t t, const at::Tensor& x_t) const;

  /// The posterior variance of the step t -> prev_t (`fixed_small`, Ho et al. Eq. 7):
  /// (1 - ac_prev) / (1 - ac_t) * beta_t with beta_t = 1 - ac_t / ac_prev, clamped at 1e-20.
  double variance(int64_t t, int64_t num_inference_steps) const;

  /// One ancestral reverse step x_t -> x_{prev_t}, prev_t = t - K / N:
  ///   x0_hat from eps (clipped to [-1, 1] when clip_sample), then the posterior mean
  ///   mu = sqrt(ac_prev) beta_t / (1 - ac_t) x0_hat
  ///        + sqrt(1 - beta_t) (1 - ac_prev) / (1 - ac_t) x_t     (Ho et al. Eq. 7)
  ///   plus sqrt(variance) * noise for t > 0.
  /// eps, x_t [B, T, Da]; noise ~ N(0, I) of the same shape, supplied by the caller so that
  /// sampling is reproducible; it is ignored (and may be undefined) at t == 0. t in [0, K).
  at::Tensor step(const at::Tensor& eps, int64_t t, const at::Tensor& x_t,
                  int64_t num_inference_steps, const at::Tensor& noise) const;
  /// The scalars step() applies at t (step_coefficients.h); t in [0, K).
  StepCoefficients step_coefficients(int64_t t, int64_t num_inference_steps) const;

 private:
  void check_timestep(int64_t t) const;

  NoiseScheduleSettings settings_;
  BetaSchedule tables_;
  at::Tensor betas_;           // [K] float64
  at::Tensor alphas_cumprod_;  // [K] float64
};

}  // namespace hcp::diffusion
