// The teacher's reverse DDPM chain, kept at every step, reduced to the scalar feature that the
// switch-time curves are computed on (docs/switch_time.md, the paper's Sec. IV-C).
#pragma once

#include <cstdint>
#include <vector>

#include "hcp/data/normalizer.h"
#include "hcp/policy/policy.h"
#include "hcp/policy/sampler.h"
#include "hcp/switching/switch_settings.h"

namespace hcp::switching {

/// Features of the states of the chain, in sampling order: state i is x at timesteps[i], the input
/// of chain step i (after i ancestral steps; i = 0 is x_T ~ N(0, I)).
struct ChainFeatures {
  std::vector<std::int64_t> timesteps;        ///< t of state i (descending)
  std::vector<double> alphas_cumprod;         ///< alphas_cumprod(t) of state i
  /// [observation][state][sample]: the feature of every sample of every state.
  std::vector<std::vector<std::vector<double>>> features;
};

/// For each of the B observations of `obs` (Policy contract, [B, To, ...]) draws
/// settings.samples chains of the teacher's N-step DDPM chain (N = num_inference_steps, 1..K)
/// with one shared conditioning, keeping x_t before every step. The feature of a state is
/// (settings.feature) the projection of its flattened [T x Da] chunk on the first principal
/// component of the final samples x_0 of the same observation (centred on their mean), or one
/// element of the chunk. All noise comes from a CPU generator seeded with settings.seed, so the
/// result is the same on every device. No autograd.
ChainFeatures teacher_chain_features(const policy::SamplerModels& models,
                                     const data::Normalizer& normalizer,
                                     const policy::ObsBatch& obs, std::int64_t num_inference_steps,
                                     const SwitchTimeSettings& settings);

}  // namespace hcp::switching
