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

void HybridPolicy::set_cuda_graph(bool on) {
  if (!on || !models_.device.is_cuda()) {
    graph_.reset();
    return;
  }
  if (!graph_) graph_ = std::make_unique<CudaGraphSampler>(*sampler_);
}

PolicyOutput HybridPolicy::predict_action(const ObsBatch& obs, at::Generator& generator) {
  torch::NoGradGuard no_grad;
  const ObsBatch normalized = prepare_obs(obs, models_.teacher->shape(), models_.policy,
                                          normalizer_, models_.device, allow_nonfinite_obs_);
  const SamplerNfe nfe = sampler_->nfe();
  SamplerConditioning cond;  // once per action sequence, per network that runs
  if (nfe.teacher > 0) cond.teacher = models_.teacher->encode(normalized);
  if (nfe.student > 0) cond.student = models_.student->encode(normalized);
  const std::int64_t batch = obs.begin()->second.size(0);
  const torch::Tensor x0 =
      graph_ ? graph_->sample(cond, batch, generator) : sampler_->sample(cond, batch, generator);
  return make_policy_output(x0, normalizer_, models_.policy, nfe.total());
}

}  // namespace hcp::policy
