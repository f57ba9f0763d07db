#include "hcp/policy/diffusion_model.h"

#include "hcp/core/error.h"

namespace hcp::policy {

DiffusionModelImpl::DiffusionModelImpl(const PolicyShape& shape,
                                       const DiffusionPolicySettings& settings)
    : shape_(shape) {
  if (shape.action_dim < 1) throw ConfigError("policy: the action dimension must be >= 1");
  encoder = register_module(
      "encoder", models::ObsEncoder(shape.obs, settings.n_obs_steps, settings.encoder));
  unet = register_module("unet", models::ConditionalUnet1D(shape.action_dim, encoder->output_dim(),
                                                           settings.unet));
}

torch::Tensor DiffusionModelImpl::encode(const ObsBatch& normalized_obs) {
  return encoder->forward(normalized_obs);
}

torch::Tensor DiffusionModelImpl::predict_eps(const torch::Tensor& x, const torch::Tensor& timestep,
                                              const torch::Tensor& cond) {
  return unet->forward(x, timestep, cond);
}

}  // namespace hcp::policy
