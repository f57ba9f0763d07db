// The teacher's N-step inference chain, step by step: what the switch-time features
// (hcp/switching/chain_features.cpp) follow one step at a time. The samplers run the same steps
// from their SamplerPlan (sampler.h); both apply diffusion::apply_step.
#pragma once

#include <torch/torch.h>

#include <cstdint>
#include <vector>

#include "hcp/diffusion/ddim_scheduler.h"
#include "hcp/diffusion/ddpm_scheduler.h"
#include "hcp/policy/diffusion_model.h"

namespace hcp::policy {

/// Runs chain steps [first, first + count) of the N-step schedule (noise_scheduler's
/// timestep_spacing) on x_t [B, T, Da], each a DDPM ancestral step (or a DDIM step with `eta`
/// when `use_ddim`), drawing one N(0, I) per step from `generator` as the samplers do. Returns x
/// at the timestep after the last step run. No autograd.
struct TeacherChain {
  DiffusionModel teacher{nullptr};
  const diffusion::DdpmScheduler* ddpm = nullptr;
  const diffusion::DdimScheduler* ddim = nullptr;  ///< needed only with use_ddim
  std::int64_t num_inference_steps = 0;            ///< N (resolved, >= 1)
  bool use_ddim = false;
  double eta = 0.0;

  torch::Tensor run(torch::Tensor x, const torch::Tensor& cond, std::int64_t first,
                    std::int64_t count, at::Generator& generator);
  /// The grid timestep x is at after `steps` chain steps; -1 once the whole chain has run.
  std::int64_t timestep_after(std::int64_t steps) const;
};

}  // namespace hcp::policy
