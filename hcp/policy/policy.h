// The method side's interface (docs/architecture.md): a Policy maps an observation history to an
// action chunk. Tasks (envs, runners) only see this.
//
// Tensor contracts:
//   obs[key]     [B, To, D] float (low-dim), [B, To, C, H, W] float in [0, 1] (images); unnormalized
//   action       [B, Ta, Da]  the executed chunk, action_pred[:, To-1 : To-1+Ta], unnormalized
//   action_pred  [B, T, Da]   the whole predicted trajectory, unnormalized
#pragma once

#include <ATen/core/Generator.h>
#include <ATen/core/Tensor.h>

#include <cstdint>
#include <map>
#include <string>

namespace hcp::policy {

using ObsBatch = std::map<std::string, at::Tensor>;

struct PolicyOutput {
  at::Tensor action;       ///< [B, Ta, Da]
  at::Tensor action_pred;  ///< [B, T, Da]
  int nfe = 0;             ///< network evaluations spent on this action sequence
};

class Policy {
 public:
  virtual ~Policy() = default;
  /// Samples one action chunk per batch element; randomness only from `generator` (a CPU
  /// generator: noise is drawn on the CPU and moved to the policy's device, so results do not
  /// depend on the device's RNG).
  virtual PolicyOutput predict_action(const ObsBatch& obs, at::Generator& generator) = 0;
};

/// A CPU generator seeded with `seed`: the noise of every sampler, identical on every device.
at::Generator make_generator(std::uint64_t seed);

}  // namespace hcp::policy
