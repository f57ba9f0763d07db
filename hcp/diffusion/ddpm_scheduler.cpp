#include "hcp/diffusion/ddpm_scheduler.h"

#include <torch/torch.h>

#include <algorithm>
#include <cmath>
#include <string>

#include "hcp/core/error.h"
#include "hcp/diffusion/apply_step.h"

namespace hcp::diffusion {
namespace {

at::Tensor to_tensor(const std::vector<double>& values) {
  return torch::tensor(values, torch::TensorOptions().dtype(torch::kFloat64));
}

}  // namespace

DdpmScheduler::DdpmScheduler(const NoiseScheduleSettings& settings)
    : settings_(settings),
      tables_(make_beta_schedule(settings)),
      betas_(to_tensor(tables_.betas)),
      alphas_cumprod_(to_tensor(tables_.alphas_cumprod)) {}

void DdpmScheduler::check_timestep(int64_t t) const {
  HCP_CHECK(t >= 0 && t < num_train_timesteps(),
            "timestep " << t << " outside [0, " << num_train_timesteps() << ")");
}

double DdpmScheduler::alpha_cumprod(int64_t t) const {
  if (t == -1) return 1.0;
  check_timestep(t);
  return tables_.alphas_cumprod[static_cast<size_t>(t)];
}

int64_t DdpmScheduler::step_ratio(int64_t num_inference_steps) const {
  if (num_inference_steps < 1 || num_inference_steps > num_train_timesteps()) {
    throw Error("number of inference steps " + std::to_string(num_inference_steps) +
                " must be between 1 and the " + std::to_string(num_train_timesteps()) +
                " training timesteps");
  }
  return num_train_timesteps() / num_inference_steps;
}

std::vector<int64_t> DdpmScheduler::inference_timesteps(int64_t num_inference_steps) const {
  const int64_t ratio = step_ratio(num_inference_steps);
  const int64_t K = num_train_timesteps();
  std::vector<int64_t> timesteps(static_cast<size_t>(num_inference_steps));
  for (int64_t i = 0; i < num_inference_steps; ++i) {
    timesteps[static_cast<size_t>(i)] =
        settings_.timestep_spacing == "leading"
            ? (num_inference_steps - 1 - i) * ratio
            // np.round(np.arange(K, 0, -K / N)) - 1, rounding half to even as numpy does.
            : static_cast<int64_t>(std::nearbyint(static_cast<double>(K) -
                                                  static_cast<double>(i) * static_cast<double>(K) /
                                                      static_cast<double>(num_inference_steps))) -
                  1;
  }
  return timesteps;
}

int64_t DdpmScheduler::prev_timestep(int64_t t, int64_t num_inference_steps) const {
  if (settings_.timestep_spacing == "leading") return t - step_ratio(num_inference_steps);
  const std::vector<int64_t> timesteps = inference_timesteps(num_inference_steps);
  const auto it = std::find(timesteps.begin(), timesteps.end(), t);
  HCP_CHECK(it != timesteps.end(), "timestep " << t << " is not on the " << num_inference_steps
                                               << "-step trailing schedule");
  return it + 1 == timesteps.end() ? -1 : *(it + 1);
}

at::Tensor DdpmScheduler::add_noise(const at::Tensor& x0, const at::Tensor& noise,
                                    const at::Tensor& timesteps) const {
  HCP_CHECK(x0.dim() >= 1 && x0.sizes() == noise.sizes(),
            "add_noise: x0 " << x0.sizes() << " and noise " << noise.sizes()
                             << " must have the same shape");
  HCP_CHECK(
      timesteps.dim() == 1 && timesteps.size(0) == x0.size(0),
      "add_noise: timesteps must be [B] with B = " << x0.size(0) << ", got " << timesteps.sizes());
  const at::Tensor t = timesteps.to(x0.device(), torch::kLong);
  if (t.device().is_cpu() && t.numel() > 0) {  // on CUDA, index_select asserts on the device
    const int64_t lo = t.min().item<int64_t>();
    const int64_t hi = t.max().item<int64_t>();
    HCP_CHECK(lo >= 0 && hi < num_train_timesteps(), "add_noise: timesteps in ["
                                                         << lo << ", " << hi << "] outside [0, "
                                                         << num_train_timesteps() << ")");
  }
  // Coefficients in float64 on the sample's device, then cast to the sample's dtype: [B, 1, ...].
  const at::Tensor ac = alphas_cumprod_.to(x0.device()).index_select(0, t);
  std::vector<int64_t> shape(static_cast<size_t>(x0.dim()), 1);
  shape[0] = x0.size(0);
  const at::Tensor sqrt_ac = ac.sqrt().to(x0.scalar_type()).view(shape);
  const at::Tensor sqrt_one_minus_ac = (1.0 - ac).sqrt().to(x0.scalar_type()).view(shape);
  return sqrt_ac * x0 + sqrt_one_minus_ac * noise;
}

at::Tensor DdpmScheduler::predict_x0(const at::Tensor& eps, int64_t t,
                                     const at::Tensor& x_t) const {
  check_timestep(t);
  const double ac_t = alpha_cumprod(t);
  return (x_t - std::sqrt(1.0 - ac_t) * eps) / std::sqrt(ac_t);
}

double DdpmScheduler::variance(int64_t t, int64_t num_inference_steps) const {
  check_timestep(t);
  const int64_t prev_t = std::max<int64_t>(prev_timestep(t, num_inference_steps), -1);
  const double ac_t = alpha_cumprod(t);
  const double ac_prev = alpha_cumprod(prev_t);
  const double beta_t = 1.0 - ac_t / ac_prev;
  return std::max((1.0 - ac_prev) / (1.0 - ac_t) * beta_t, 1e-20);
}

StepCoefficients DdpmScheduler::step_coefficients(int64_t t, int64_t num_inference_steps) const {
  check_timestep(t);
  // prev_t < 0 only after the last grid step (t < K / N): ac_prev = 1 there, as diffusers' `one`.
  const int64_t prev_t = std::max<int64_t>(prev_timestep(t, num_inference_steps), -1);
  const double ac_t = alpha_cumprod(t);
  const double ac_prev = alpha_cumprod(prev_t);
  const double beta_prod_t = 1.0 - ac_t;
  const double beta_prod_prev = 1.0 - ac_prev;
  const double alpha_t = ac_t / ac_prev;  // the effective per-step alpha over t -> prev_t
  const double beta_t = 1.0 - alpha_t;
  StepCoefficients c;
  c.timestep = t;
  c.eps_scale = std::sqrt(1.0 - ac_t);  // x0_hat as predict_x0 (Ho et al. Eq. 15)
  c.x0_divisor = std::sqrt(ac_t);
  c.clip = settings_.clip_sample;
  // Posterior mean of q(x_prev | x_t, x0) (Ho et al. Eq. 7), plus the posterior noise for t > 0.
  c.x0_weight = std::sqrt(ac_prev) * beta_t / beta_prod_t;
  c.carry_weight = std::sqrt(alpha_t) * beta_prod_prev / beta_prod_t;
  c.carry_eps = false;
  c.add_noise = prev_t >= 0;  // not after the last step (t = 0 for leading spacing)
  c.noise_scale = c.add_noise ? std::sqrt(variance(t, num_inference_steps)) : 0.0;
  return c;
}

at::Tensor DdpmScheduler::step(const at::Tensor& eps, int64_t t, const at::Tensor& x_t,
                               int64_t num_inference_steps, const at::Tensor& noise) const {
  return apply_step(step_coefficients(t, num_inference_steps), x_t, eps, noise);
}

}  // namespace hcp::diffusion
