#include "hcp/policy/diffusion_policy.h"

#include <ATen/CPUGeneratorImpl.h>
#include <torch/torch.h>

#include "hcp/core/error.h"
#include "hcp/policy/obs_preprocess.h"
#include "hcp/policy/sampler.h"

namespace hcp::policy {
namespace {

ObsBatch to_device(const ObsBatch& obs, c10::Device device) {
  ObsBatch out;
  for (const auto& [key, x] : obs) out[key] = x.to(device);
  return out;
}

}  // namespace

at::Generator make_generator(std::uint64_t seed) { return at::detail::createCPUGenerator(seed); }

ObsBatch prepare_obs(const ObsBatch& obs, const PolicyShape& shape,
                     const DiffusionPolicySettings& settings, const data::Normalizer& normalizer,
                     c10::Device device) {
  check_obs(obs, shape, settings.n_obs_steps);
  return normalize_obs(to_device(to_policy_obs(obs, shape), device), normalizer);
}

PolicyOutput make_policy_output(const torch::Tensor& x0, const data::Normalizer& normalizer,
                                const DiffusionPolicySettings& settings, int nfe) {
  PolicyOutput out;
  out.action_pred = normalizer.unnormalize(data::Normalizer::kActionKey, x0);
  const std::int64_t start = settings.n_obs_steps - 1;
  out.action = out.action_pred.slice(1, start, start + settings.n_action_steps);
  out.nfe = nfe;
  return out;
}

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
  if (sampler_.type != "ddpm" && sampler_.type != "ddim") {
    throw ConfigError("sampler.type: the diffusion teacher samples with ddpm or ddim, not '" +
                      sampler_.type + "' (HybridPolicy runs the HCP samplers)");
  }
  if (resolved_inference_steps(sampler_, settings_.noise_scheduler) > K) {
    throw ConfigError("sampler.num_inference_steps: " +
                      std::to_string(sampler_.num_inference_steps) + " exceeds the " +
                      std::to_string(K) + " training steps of the noise scheduler");
  }
  model_->to(device_);
  model_->eval();
}

int DiffusionPolicy::nfe() const {
  return static_cast<int>(resolved_inference_steps(sampler_, settings_.noise_scheduler));
}

PolicyOutput DiffusionPolicy::predict_action(const ObsBatch& obs, at::Generator& generator) {
  torch::NoGradGuard no_grad;
  const PolicyShape& shape = model_->shape();
  const ObsBatch normalized = prepare_obs(obs, shape, settings_, normalizer_, device_);
  const std::int64_t B = obs.begin()->second.size(0);
  const torch::Tensor cond = model_->encode(normalized);  // once per action sequence

  TeacherChain chain{model_, &ddpm_, &ddim_, nfe(), sampler_.type == "ddim", sampler_.eta};
  torch::Tensor x = cpu_randn({B, settings_.horizon, shape.action_dim}, generator, device_);
  x = chain.run(x, cond, 0, chain.num_inference_steps, generator);
  return make_policy_output(x, normalizer_, settings_, nfe());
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
