#include "hcp/policy/hybrid_policy.h"

#include "hcp/policy/obs_preprocess.h"

namespace hcp::policy {

HybridPolicy::HybridPolicy(SamplerModels models, data::Normalizer normalizer,
                           SamplerSettings sampler)
    : models_(std::move(models)),
      normalizer_(std::move(normalizer)),
      settings_(std::move(sampler)) {
  models_.teacher->to(models_.device);
  models_.teacher->eval();
  if (models_.student) {
    models_.student->to(models_.device);
    models_.student->eval();
  }
  sampler_ = sampler_registry().create(models_, settings_);
}

PolicyOutput HybridPolicy::predict_action(const ObsBatch& obs, at::Generator& generator) {
  torch::NoGradGuard no_grad;
  const ObsBatch normalized = prepare_obs(obs, models_.teacher->shape(), models_.policy,
                                          normalizer_, models_.device, allow_nonfinite_obs_);
  const SamplerNfe nfe = sampler_->nfe();
  SamplerConditioning cond;  // once per action sequence, per network that runs
  if (nfe.teacher > 0) cond.teacher = models_.teacher->encode(normalized);
  if (nfe.student > 0) cond.student = models_.student->encode(normalized);
  const torch::Tensor x0 = sampler_->sample(cond, obs.begin()->second.size(0), generator);
  return make_policy_output(x0, normalizer_, models_.policy, nfe.total());
}

}  // namespace hcp::policy
