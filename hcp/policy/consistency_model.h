// The consistency student g_phi (the paper's Sec. IV-B; docs/method.md, "The student g_phi"):
// the teacher's architecture (a DiffusionModel: observation encoder + ConditionalUnet1D),
// initialised from the teacher's EMA weights, wrapped in a boundary-condition parameterization
// in sigma:
//
//   g(x, sigma_k, c) = x - (sigma_k - sigma_min) * F(alpha_k x, k, c)            (docs/method.md)
//
// with x the variance-exploding state x_ve = x_vp / alpha_k (Eqs. 2-4), k the teacher's grid index
// (sigma_k = sigma(t_k), Eq. 4; sigma_min = sigma(t_0)), alpha_k = sqrt(ac(t_k)) (Eq. 3) and F the
// UNet. In EDM terms c_skip = 1, c_out = -(sigma - sigma_min), c_in = alpha: c_in x is exactly the
// x_vp the teacher's UNet was trained on, k is its timestep embedding, and with the teacher's
// weights F = eps_theta, so the initial student is the teacher's own Eq. 5 estimate
// x0_hat = x_ve - sigma eps_hat, shifted by sigma_min so that g(x, sigma_min) = x exactly
// (c_out(sigma_min) = 0). CP's EDM scaling (sd = 0.5) would feed the UNet inputs and times it
// never saw, discarding what the teacher initialisation gives.
//
// Tensor contracts: x [B, T, Da] (normalized actions, VE domain), t [B] int64 grid indices in
// [0, K) on any device, cond [B, G] from encode(); outputs the x0 estimate [B, T, Da].
#pragma once

#include <torch/torch.h>

#include "hcp/diffusion/sigma_schedule.h"
#include "hcp/policy/diffusion_model.h"
#include "hcp/policy/policy_settings.h"

namespace hcp::policy {

class ConsistencyModelImpl : public torch::nn::Module {
 public:
  ConsistencyModelImpl(const PolicyShape& shape, const DiffusionPolicySettings& settings);

  /// Normalized observations [B, To, ...] -> conditioning [B, G] (the student's own encoder).
  torch::Tensor encode(const ObsBatch& normalized_obs);
  /// g(x_ve, sigma(t), c): the one-jump x0 estimate (Eq. 7's f), t [B] int64 grid indices.
  torch::Tensor forward(const torch::Tensor& x_ve, const torch::Tensor& t, const torch::Tensor& cond);
  /// forward() with every element at one grid index t (the samplers): c_in and c_out are host
  /// scalars, so that no schedule table is copied to the device (a CUDA graph captures this).
  torch::Tensor forward_at(const torch::Tensor& x_ve, std::int64_t t, const torch::Tensor& cond);
  /// forward_at() from the teacher's variance-preserving state x_vp at grid index t (samplers).
  torch::Tensor jump_from_vp(const torch::Tensor& x_vp, std::int64_t t, const torch::Tensor& cond);

  /// Copies the teacher's weights (its EMA model) into the UNet and encoder F.
  void init_from_teacher(const DiffusionModel& teacher);

  const diffusion::SigmaSchedule& sigmas() const { return sigmas_; }
  const PolicyShape& shape() const { return net->shape(); }

  DiffusionModel net{nullptr};  ///< F: encoder + UNet, parameter names "net.encoder.*", "net.unet.*"

 private:
  diffusion::SigmaSchedule sigmas_;
};
TORCH_MODULE(ConsistencyModel);

}  // namespace hcp::policy
