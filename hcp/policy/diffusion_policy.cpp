#include "hcp/policy/diffusion_policy.h"

#include <ATen/CPUGeneratorImpl.h>
#include <torch/torch.h>

#include "hcp/core/error.h"
#include "hcp/policy/obs_preprocess.h"

namespace hcp::policy {
namespace {

torch::Tensor cpu_randn(at::IntArrayRef shape, at::Generator& generator, c10::Device device) {
  return torch::randn(shape, generator, torch::kFloat32).to(device);
}

ObsBatch to_device(const ObsBatch& obs, c10::Device device) {
  ObsBatch out;
  for (const auto& [key, x] : obs) out[key] = x.to(device);
  return out;
}

std::int64_t inference_steps(const SamplerSettings& sampler, const diffusion::NoiseScheduleSettings& s) {
  return sampler.num_inference_steps > 0 ? sampler.num_inference_steps : s.num_train_timesteps;
}

}  // namespace

at::Generator make_generator(std::uint64_t seed) { return at::detail::createCPUGenerator(seed); }

DiffusionPolicy::DiffusionPolicy(DiffusionModel model, data::Normalizer normalizer,
                                 DiffusionPolicySettings settings, SamplerSettings sampler,
                                 c10::Device device)
    : model_(std::move(model)),
      normalizer_(std::move(normalizer)),
      settings_(std::move(settings)),
      sampler_(std::move(sampler)),
      device_(device),
      ddpm_(settings_.noise_scheduler),
      ddim_(settings_.noise_scheduler) {
  const std::int64_t K = settings_.noise_scheduler.num_train_timesteps;
  if (inference_steps(sampler_, settings_.noise_scheduler) > K) {
    throw ConfigError("sampler.num_inference_steps: " +
                      std::to_string(sampler_.num_inference_steps) + " exceeds the " +
                      std::to_string(K) + " training steps of the noise scheduler");
  }
  model_->to(device_);
  model_->eval();
}

int DiffusionPolicy::nfe() const {
  return static_cast<int>(inference_steps(sampler_, settings_.noise_scheduler));
}

PolicyOutput DiffusionPolicy::predict_action(const ObsBatch& obs, at::Generator& generator) {
  torch::NoGradGuard no_grad;
  const PolicyShape& shape = model_->shape();
  check_obs(obs, shape, settings_.n_obs_steps);
  const ObsBatch normalized = normalize_obs(to_device(to_policy_obs(obs, shape), device_), normalizer_);
  const std::int64_t B = obs.begin()->second.size(0);
  const torch::Tensor cond = model_->encode(normalized);  // once per action sequence

  const std::int64_t N = inference_steps(sampler_, settings_.noise_scheduler);
  torch::Tensor x = cpu_randn({B, settings_.horizon, shape.action_dim}, generator, device_);
  for (const std::int64_t t : ddpm_.inference_timesteps(N)) {
    const torch::Tensor timestep = torch::full({B}, t, torch::TensorOptions().dtype(torch::kInt64).device(device_));
    const torch::Tensor eps = model_->predict_eps(x, timestep, cond);
    const torch::Tensor noise = cpu_randn(x.sizes(), generator, device_);
    x = sampler_.type == "ddim" ? ddim_.step(eps, t, x, N, sampler_.eta, noise)
                                : ddpm_.step(eps, t, x, N, noise);
  }
  PolicyOutput out;
  out.action_pred = normalizer_.unnormalize(data::Normalizer::kActionKey, x);
  const std::int64_t start = settings_.n_obs_steps - 1;
  out.action = out.action_pred.slice(1, start, start + settings_.n_action_steps);
  out.nfe = static_cast<int>(N);
  return out;
}

torch::Tensor diffusion_loss(DiffusionModel& model, const diffusion::DdpmScheduler& scheduler,
                             const data::Normalizer& normalizer, const ObsBatch& obs,
                             const torch::Tensor& action, at::Generator& generator,
                             c10::Device device) {
  const ObsBatch normalized = normalize_obs(to_device(obs, device), normalizer);
  const torch::Tensor x0 = normalizer.normalize(data::Normalizer::kActionKey, action.to(device));
  const std::int64_t B = x0.size(0);
  const torch::Tensor noise = cpu_randn(x0.sizes(), generator, device);
  const torch::Tensor t =
      torch::randint(scheduler.num_train_timesteps(), {B}, generator, torch::kInt64).to(device);
  const torch::Tensor x_t = scheduler.add_noise(x0, noise, t);
  const torch::Tensor cond = model->encode(normalized);
  const torch::Tensor eps = model->predict_eps(x_t, t, cond);
  return torch::mse_loss(eps, noise);
}

}  // namespace hcp::policy
