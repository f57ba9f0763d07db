#include "hcp/policy/consistency_model.h"

#include "hcp/diffusion/ddpm_scheduler.h"
#include "hcp/models/ema.h"

namespace hcp::policy {

ConsistencyModelImpl::ConsistencyModelImpl(const PolicyShape& shape,
                                           const DiffusionPolicySettings& settings)
    : sigmas_(diffusion::DdpmScheduler(settings.noise_scheduler)) {
  net = register_module("net", DiffusionModel(shape, settings));
}

torch::Tensor ConsistencyModelImpl::encode(const ObsBatch& normalized_obs) {
  return net->encode(normalized_obs);
}

torch::Tensor ConsistencyModelImpl::forward(const torch::Tensor& x_ve, const torch::Tensor& t,
                                            const torch::Tensor& cond) {
  // c_in = alpha(t) (Eq. 3): the UNet sees x_vp, as the teacher did; c_out = -(sigma - sigma_min)
  // in float64, so that it is exactly 0 at t = 0 and g(x, sigma_min) = x holds bit for bit.
  const torch::Tensor wide = x_ve.to(torch::kFloat64);
  const torch::Tensor c_in = sigmas_.alpha_at(t, wide).to(x_ve.scalar_type());
  const torch::Tensor c_out =
      (sigmas_.sigma_at(t, wide) - sigmas_.sigma_min()).to(x_ve.scalar_type());
  const torch::Tensor F = net->predict_eps(c_in * x_ve, t.to(x_ve.device()), cond);
  return x_ve - c_out * F;
}

torch::Tensor ConsistencyModelImpl::forward_at(const torch::Tensor& x_ve, std::int64_t t,
                                               const torch::Tensor& cond) {
  // forward()'s c_in and c_out, in float64 on the host; the products round them to x's type as
  // forward()'s casts do, and sigma(0) - sigma_min is 0 exactly here too.
  const double c_in = sigmas_.alpha(t);
  const double c_out = sigmas_.sigma(t) - sigmas_.sigma_min();
  const torch::Tensor index = torch::full(
      {x_ve.size(0)}, t, torch::TensorOptions().dtype(torch::kInt64).device(x_ve.device()));
  const torch::Tensor F = net->predict_eps(x_ve * c_in, index, cond);
  return x_ve - c_out * F;
}

torch::Tensor ConsistencyModelImpl::jump_from_vp(const torch::Tensor& x_vp, std::int64_t t,
                                                 const torch::Tensor& cond) {
  return forward_at(sigmas_.to_ve(x_vp, t), t, cond);
}

void ConsistencyModelImpl::init_from_teacher(const DiffusionModel& teacher) {
  models::copy_module_state(*net, *teacher);
}

}  // namespace hcp::policy
