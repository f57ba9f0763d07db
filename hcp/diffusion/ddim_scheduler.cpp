#include "hcp/diffusion/ddim_scheduler.h"

#include <torch/torch.h>

#include <algorithm>
#include <cmath>

#include "hcp/core/error.h"
#include "hcp/diffusion/apply_step.h"

namespace hcp::diffusion {

DdimScheduler::DdimScheduler(const NoiseScheduleSettings& settings) : schedule_(settings) {}

double DdimScheduler::final_alpha_cumprod() const {
  return settings().set_alpha_to_one ? 1.0 : schedule_.alpha_cumprod(0);
}

double DdimScheduler::alpha_cumprod(int64_t t) const {
  return t < 0 ? final_alpha_cumprod() : schedule_.alpha_cumprod(t);
}

double DdimScheduler::variance(int64_t t, int64_t num_inference_steps) const {
  HCP_CHECK(t >= 0 && t < num_train_timesteps(),
            "timestep " << t << " outside [0, " << num_train_timesteps() << ")");
  const double ac_t = alpha_cumprod(t);
  const double ac_prev = alpha_cumprod(schedule_.prev_timestep(t, num_inference_steps));
  return (1.0 - ac_prev) / (1.0 - ac_t) * (1.0 - ac_t / ac_prev);
}

StepCoefficients DdimScheduler::step_coefficients(int64_t t, int64_t num_inference_steps,
                                                  double eta) const {
  HCP_CHECK(eta >= 0.0, "DDIM step: eta = " << eta << " must be >= 0");
  const double var = variance(t, num_inference_steps);  // checks t and N
  const double ac_t = schedule_.alpha_cumprod(t);
  const double ac_prev = alpha_cumprod(schedule_.prev_timestep(t, num_inference_steps));
  const double std_dev = eta * std::sqrt(var);
  StepCoefficients c;
  c.timestep = t;
  c.eps_scale = std::sqrt(1.0 - ac_t);  // x0_hat as DdpmScheduler::predict_x0
  c.x0_divisor = std::sqrt(ac_t);
  c.clip = settings().clip_sample;
  c.x0_weight = std::sqrt(ac_prev);
  // 1 - ac_prev - std^2 >= 0 analytically; the clamp only guards rounding below 0.
  c.carry_weight = std::sqrt(std::max(1.0 - ac_prev - std_dev * std_dev, 0.0));
  c.carry_eps = true;
  c.add_noise = eta > 0.0;
  c.noise_scale = std_dev;
  return c;
}

std::vector<StepCoefficients> DdimScheduler::ode_steps_to_zero(int64_t t) const {
  std::vector<StepCoefficients> out;
  for (int64_t k = t; k >= 0; --k) out.push_back(step_coefficients(k, num_train_timesteps(), 0.0));
  return out;
}

at::Tensor DdimScheduler::step(const at::Tensor& eps, int64_t t, const at::Tensor& x_t,
                               int64_t num_inference_steps, double eta,
                               const at::Tensor& noise) const {
  return apply_step(step_coefficients(t, num_inference_steps, eta), x_t, eps, noise);
}

at::Tensor DdimScheduler::ddim_step_between(const at::Tensor& eps, int64_t t, int64_t s,
                                            const at::Tensor& x_t) const {
  HCP_CHECK(0 <= s && s <= t && t < num_train_timesteps(),
            "ddim_step_between needs 0 <= s <= t < " << num_train_timesteps() << ", got t = " << t
                                                     << ", s = " << s);
  HCP_CHECK(eps.sizes() == x_t.sizes(), "ddim_step_between: eps " << eps.sizes() << " and x_t "
                                                                  << x_t.sizes()
                                                                  << " differ in shape");
  if (s == t) return x_t;
  const double ac_s = schedule_.alpha_cumprod(s);
  const at::Tensor x0_hat = schedule_.predict_x0(eps, t, x_t);
  return std::sqrt(ac_s) * x0_hat + std::sqrt(1.0 - ac_s) * eps;
}

at::Tensor DdimScheduler::ddim_step_between(const at::Tensor& eps, const at::Tensor& t,
                                            const at::Tensor& s, const at::Tensor& x_t) const {
  HCP_CHECK(eps.sizes() == x_t.sizes(), "ddim_step_between: eps " << eps.sizes() << " and x_t "
                                                                  << x_t.sizes()
                                                                  << " differ in shape");
  HCP_CHECK(x_t.dim() >= 1 && t.dim() == 1 && s.dim() == 1 && t.size(0) == x_t.size(0) &&
                s.size(0) == x_t.size(0),
            "ddim_step_between: t and s must be [B] with B = " << (x_t.dim() >= 1 ? x_t.size(0) : 0)
                                                               << ", got " << t.sizes() << " and "
                                                               << s.sizes());
  const at::Tensor ti = t.to(x_t.device(), torch::kLong);
  const at::Tensor si = s.to(x_t.device(), torch::kLong);
  if (ti.device().is_cpu() && ti.numel() > 0) {  // on CUDA, index_select asserts on the device
    HCP_CHECK(
        (si >= 0).all().item<bool>() && (si <= ti).all().item<bool>() &&
            (ti < num_train_timesteps()).all().item<bool>(),
        "ddim_step_between needs 0 <= s <= t < " << num_train_timesteps() << " for every sample");
  }
  const at::Tensor table = schedule_.alphas_cumprod().to(x_t.device());
  std::vector<int64_t> shape(static_cast<size_t>(x_t.dim()), 1);
  shape[0] = x_t.size(0);
  // Per-sample coefficients in float64, cast to the sample's dtype: [B, 1, ...].
  const auto coeff = [&](const at::Tensor& c) { return c.to(x_t.scalar_type()).view(shape); };
  const at::Tensor ac_t = table.index_select(0, ti);
  const at::Tensor ac_s = table.index_select(0, si);
  const at::Tensor x0_hat = (x_t - coeff((1.0 - ac_t).sqrt()) * eps) / coeff(ac_t.sqrt());
  const at::Tensor x_s = coeff(ac_s.sqrt()) * x0_hat + coeff((1.0 - ac_s).sqrt()) * eps;
  return torch::where((si == ti).view(shape), x_t, x_s);  // s == t: exactly x_t, as the scalar form
}

}  // namespace hcp::diffusion
