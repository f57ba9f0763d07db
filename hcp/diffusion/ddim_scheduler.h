// DDIM sampling (Song et al. 2021, Eq. 12) on the DDPM teacher's schedule, with diffusers'
// DDIMScheduler semantics (docs/method.md, "Timestep spacing"), and the deterministic DDIM update
// between any two grid timesteps that the distillation uses as the teacher's probability-flow ODE
// solver.
//
// Tensor contracts as in ddpm_scheduler.h: x, eps [B, T, Da] (batch first), tables [K] float64;
// coefficients are computed in float64 and applied in the sample's dtype and device.
#pragma once

#include <ATen/core/Tensor.h>

#include <cstdint>
#include <vector>

#include "hcp/diffusion/ddpm_scheduler.h"
#include "hcp/diffusion/noise_schedule_settings.h"

namespace hcp::diffusion {

class DdimScheduler {
 public:
  /// Validates the settings (hcp::ConfigError) and builds the same tables as DdpmScheduler.
  explicit DdimScheduler(const NoiseScheduleSettings& settings = NoiseScheduleSettings());

  const NoiseScheduleSettings& settings() const { return schedule_.settings(); }
  int64_t num_train_timesteps() const { return schedule_.num_train_timesteps(); }
  /// The training schedule (tables, add_noise), shared with the DDPM sampler.
  const DdpmScheduler& schedule() const { return schedule_; }

  /// ac used "before t = 0", i.e. when prev_t < 0: 1 with set_alpha_to_one, else ac_0.
  double final_alpha_cumprod() const;
  /// ac_t for t in [0, K); final_alpha_cumprod() for t < 0.
  double alpha_cumprod(int64_t t) const;

  /// As DdpmScheduler: [(N-1) r, ..., 0], r = K / N; throws hcp::Error unless 1 <= N <= K.
  std::vector<int64_t> inference_timesteps(int64_t num_inference_steps) const {
    return schedule_.inference_timesteps(num_inference_steps);
  }

  /// DDIM's sigma_t^2 for t -> prev_t (Song et al. Eq. 16 with eta = 1):
  /// (1 - ac_prev) / (1 - ac_t) * (1 - ac_t / ac_prev).
  double variance(int64_t t, int64_t num_inference_steps) const;

  /// One DDIM step x_t -> x_{prev_t}, prev_t = t - K / N (Song et al. Eq. 12):
  ///   x0_hat = (x_t - sqrt(1 - ac_t) eps) / sqrt(ac_t), clipped to [-1, 1] when clip_sample;
  ///   std = eta * sqrt(variance);
  ///   x_prev = sqrt(ac_prev) x0_hat + sqrt(1 - ac_prev - std^2) eps  [+ std * noise if eta > 0].
  /// As diffusers (use_clipped_model_output = false), the direction uses the model's eps even
  /// when x0_hat was clipped. eps, x_t [B, T, Da]; noise ~ N(0, I) shaped like x_t, needed only
  /// when eta > 0 (diffusers adds it then at every step, the last included). t in [0, K).
  at::Tensor step(const at::Tensor& eps, int64_t t, const at::Tensor& x_t,
                  int64_t num_inference_steps, double eta = 0.0,
                  const at::Tensor& noise = at::Tensor()) const;
  /// The scalars step() applies at t with `eta` (step_coefficients.h).
  StepCoefficients step_coefficients(int64_t t, int64_t num_inference_steps, double eta) const;
  /// The probability-flow ODE from grid index t down to 0 as chain steps: DDIM with eta = 0 over
  /// every grid step (N = K), x0_hat clipped as clip_sample says.
  std::vector<StepCoefficients> ode_steps_to_zero(int64_t t) const;

  /// The deterministic (eta = 0) DDIM update from timestep t to any s <= t on the training grid,
  /// 0 <= s <= t < K: the exact solution of the probability-flow ODE when eps is constant along
  /// the path (docs/method.md: distillation targets never use an ancestral step):
  ///   x_s = sqrt(ac_s) x0_hat + sqrt(1 - ac_s) eps,
  ///   x0_hat = (x_t - sqrt(1 - ac_t) eps) / sqrt(ac_t).
  /// x0_hat is not clipped (clipping would leave the ODE trajectory). s == t returns x_t.
  /// eps, x_t [B, T, Da].
  at::Tensor ddim_step_between(const at::Tensor& eps, int64_t t, int64_t s,
                               const at::Tensor& x_t) const;

  /// The same per sample: t, s [B] int64 with 0 <= s <= t < K elementwise (checked on the CPU).
  at::Tensor ddim_step_between(const at::Tensor& eps, const at::Tensor& t, const at::Tensor& s,
                               const at::Tensor& x_t) const;

 private:
  DdpmScheduler schedule_;
};

}  // namespace hcp::diffusion
