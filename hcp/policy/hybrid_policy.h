// The HCP policy (docs/method.md, "Samplers"; the paper's Eq. 1): any sampler of the family
// (sampler.h) behind the Policy interface, so that rollouts, evaluation and benchmarks run every
// method the same way. Observations are checked and normalized once, each network's encoder runs
// once per action sequence (the teacher's only when the sampler takes teacher steps, the
// student's only when it jumps), the loop runs under no-grad on the models' device, and all noise
// comes from the caller's CPU generator.
#pragma once

#include <memory>

#include "hcp/data/normalizer.h"
#include "hcp/policy/cuda_graph_sampler.h"
#include "hcp/policy/policy.h"
#include "hcp/policy/sampler.h"

namespace hcp::policy {

class HybridPolicy : public Policy {
 public:
  /// The models are moved to models.device and put in eval mode. Throws ConfigError for an
  /// unknown sampler type or settings the sampler cannot honour (e.g. hcp without a student).
  HybridPolicy(SamplerModels models, data::Normalizer normalizer, SamplerSettings sampler);

  /// Refuses observations with a NaN or Inf value (hcp::Error naming the key and the index)
  /// unless set_allow_nonfinite_obs(true) (runtime.allow_nonfinite_obs).
  PolicyOutput predict_action(const ObsBatch& obs, at::Generator& generator) override;

  void set_allow_nonfinite_obs(bool allow) { allow_nonfinite_obs_ = allow; }
  bool allow_nonfinite_obs() const { return allow_nonfinite_obs_; }

  /// runtime.cuda_graph: on a CUDA device, replay the sampler loop as one CUDA graph per batch
  /// size (cuda_graph_sampler.h; the same actions for a seed). On the CPU it changes nothing.
  void set_cuda_graph(bool on);
  /// Whether predict_action replays CUDA graphs.
  bool uses_cuda_graph() const { return graph_ != nullptr; }

  /// NFE of one predict_action call, split by network.
  SamplerNfe nfe() const { return sampler_->nfe(); }
  /// The sampler's steps and scalars (what the TorchScript export replays).
  SamplerPlan plan() const { return sampler_->plan(); }
  const SamplerSettings& sampler_settings() const { return settings_; }
  const SamplerModels& models() const { return models_; }
  const data::Normalizer& normalizer() const { return normalizer_; }

 private:
  SamplerModels models_;
  data::Normalizer normalizer_;
  SamplerSettings settings_;
  std::unique_ptr<Sampler> sampler_;
  std::unique_ptr<CudaGraphSampler> graph_;  ///< set by set_cuda_graph(true) on CUDA
  bool allow_nonfinite_obs_ = false;
};

}  // namespace hcp::policy
