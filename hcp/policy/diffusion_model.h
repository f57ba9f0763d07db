// The trainable part of a diffusion policy: observation encoder + ConditionalUnet1D, one module so
// that the optimizer, the EMA copy and checkpoints all see the same parameter set.
#pragma once

#include <torch/torch.h>

#include <string>
#include <vector>

#include "hcp/models/conditional_unet1d.h"
#include "hcp/models/obs_encoder.h"
#include "hcp/policy/policy.h"
#include "hcp/policy/policy_settings.h"

namespace hcp::policy {

/// What the model consumes and produces.
struct PolicyShape {
  std::vector<models::ObsKeySpec> obs;  ///< in key-name order
  std::int64_t action_dim = 0;          ///< Da
};

class DiffusionModelImpl : public torch::nn::Module {
 public:
  DiffusionModelImpl(const PolicyShape& shape, const DiffusionPolicySettings& settings);

  /// Normalized observations [B, To, ...] -> global conditioning [B, G] (once per chunk).
  torch::Tensor encode(const ObsBatch& normalized_obs);
  /// Epsilon prediction: x [B, T, Da], timestep [B] (or 0-d), cond [B, G] -> [B, T, Da].
  torch::Tensor predict_eps(const torch::Tensor& x, const torch::Tensor& timestep,
                            const torch::Tensor& cond);

  const PolicyShape& shape() const { return shape_; }

  models::ObsEncoder encoder{nullptr};
  models::ConditionalUnet1D unet{nullptr};

 private:
  PolicyShape shape_;
};
TORCH_MODULE(DiffusionModel);

}  // namespace hcp::policy
