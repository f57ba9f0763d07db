#include "hcp/diffusion/affine_relabel.h"

#include <cmath>

#include "hcp/core/error.h"
#include "hcp/diffusion/ddpm_scheduler.h"

namespace hcp::diffusion {

AffineRelabel affine_relabel(const DdpmScheduler& schedule, std::int64_t from, std::int64_t to) {
  const std::int64_t K = schedule.num_train_timesteps();
  HCP_CHECK(
      0 <= to && to < from && from < K,
      "affine relabel from t = " << from << " to " << to << ": expected 0 <= to < from < " << K);
  const double ac_from = schedule.alpha_cumprod(from);
  const double ac_to = schedule.alpha_cumprod(to);
  const double sigma_from = std::sqrt((1.0 - ac_from) / ac_from);
  const double sigma_to = std::sqrt((1.0 - ac_to) / ac_to);
  const double ratio = sigma_to / sigma_from;
  AffineRelabel r;
  r.from = from;
  r.to = to;
  // x_ve(to) = m + ratio (x_ve(from) - m), x_ve = x_vp / alpha.
  r.x_scale = std::sqrt(ac_to) * ratio / std::sqrt(ac_from);
  r.mean_scale = std::sqrt(ac_to) * (1.0 - ratio);
  return r;
}

StepCoefficients then_relabel(const StepCoefficients& step, const AffineRelabel& relabel) {
  // x_from = x0_weight x0_hat + carry_weight carry + noise_scale z, then
  // x_to = x_scale x_from + mean_scale x0_hat: still linear in x0_hat, carry and z.
  StepCoefficients c = step;
  c.x0_weight = relabel.x_scale * step.x0_weight + relabel.mean_scale;
  c.carry_weight = relabel.x_scale * step.carry_weight;
  c.noise_scale = relabel.x_scale * step.noise_scale;
  return c;
}

StepCoefficients relabel_step(const DdpmScheduler& schedule, const AffineRelabel& relabel) {
  const double ac = schedule.alpha_cumprod(relabel.from);
  StepCoefficients c;
  c.timestep = relabel.from;
  c.eps_scale = std::sqrt(1.0 - ac);
  c.x0_divisor = std::sqrt(ac);
  c.clip = schedule.settings().clip_sample;
  c.x0_weight = relabel.mean_scale;
  c.carry_weight = relabel.x_scale;
  c.carry_eps = false;  // carry = x_t
  c.add_noise = false;
  return c;
}

}  // namespace hcp::diffusion
