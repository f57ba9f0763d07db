// Diffusion Policy (the teacher): observations -> encoder (once per action sequence) -> the
// DDPM or DDIM reverse chain over the action trajectory -> unnormalized action chunk.
#pragma once

#include <c10/core/Device.h>

#include <memory>

#include "hcp/data/normalizer.h"
#include "hcp/diffusion/ddim_scheduler.h"
#include "hcp/diffusion/ddpm_scheduler.h"
#include "hcp/policy/diffusion_model.h"
#include "hcp/policy/policy.h"
#include "hcp/policy/policy_settings.h"

namespace hcp::policy {

class DiffusionPolicy : public Policy {
 public:
  /// `model` is moved to `device` and put in eval mode.
  DiffusionPolicy(DiffusionModel model, data::Normalizer normalizer,
                  DiffusionPolicySettings settings, SamplerSettings sampler, c10::Device device);

  /// obs: the Policy contract (unnormalized, images float [0,1] CHW). Runs under no-grad.
  PolicyOutput predict_action(const ObsBatch& obs, at::Generator& generator) override;

  DiffusionModel& model() { return model_; }
  const DiffusionPolicySettings& settings() const { return settings_; }
  const diffusion::DdpmScheduler& scheduler() const { return ddpm_; }
  /// NFE of one predict_action call.
  int nfe() const;

 private:
  DiffusionModel model_;
  data::Normalizer normalizer_;
  DiffusionPolicySettings settings_;
  SamplerSettings sampler_;
  c10::Device device_;
  diffusion::DdpmScheduler ddpm_;
  diffusion::DdimScheduler ddim_;
};

/// DP's training loss: normalize, draw noise and timesteps t ~ U{0..K-1} from `generator`,
/// x_t = add_noise(x0, noise, t), loss = mean((eps_theta(x_t, t, c) - noise)^2).
/// obs: the Policy contract; action [B, T, Da] unnormalized. Returns a scalar on model's device.
torch::Tensor diffusion_loss(DiffusionModel& model, const diffusion::DdpmScheduler& scheduler,
                             const data::Normalizer& normalizer, const ObsBatch& obs,
                             const torch::Tensor& action, at::Generator& generator,
                             c10::Device device);

/// A CPU generator seeded with `seed` (for noise that is identical on every device).
at::Generator make_generator(std::uint64_t seed);

/// A Policy-contract batch checked against `shape`, moved to `device` and normalized (what the
/// encoders consume). Throws hcp::Error naming a missing or misshapen key.
ObsBatch prepare_obs(const ObsBatch& obs, const PolicyShape& shape,
                     const DiffusionPolicySettings& settings, const data::Normalizer& normalizer,
                     c10::Device device);

/// A clean normalized trajectory x0 [B, T, Da] as the Policy's output: unnormalized, with the
/// executed chunk action_pred[:, To-1 : To-1+Ta].
PolicyOutput make_policy_output(const torch::Tensor& x0, const data::Normalizer& normalizer,
                                const DiffusionPolicySettings& settings, int nfe);

}  // namespace hcp::policy
