#include "hcp/diffusion/apply_step.h"

#include <ATen/ATen.h>

#include "hcp/core/error.h"

namespace hcp::diffusion {

at::Tensor apply_step(const StepCoefficients& c, const at::Tensor& x_t, const at::Tensor& eps,
                      const at::Tensor& noise) {
  HCP_CHECK(eps.sizes() == x_t.sizes(),
            "reverse step at t = " << c.timestep << ": eps " << eps.sizes() << " and x_t "
                                   << x_t.sizes() << " differ in shape");
  at::Tensor x0_hat = (x_t - c.eps_scale * eps) / c.x0_divisor;
  if (c.clip) x0_hat = x0_hat.clamp(-1.0, 1.0);
  at::Tensor x_prev = c.x0_weight * x0_hat + c.carry_weight * (c.carry_eps ? eps : x_t);
  if (c.add_noise) {
    HCP_CHECK(noise.defined() && noise.sizes() == x_t.sizes(),
              "reverse step at t = " << c.timestep << " adds noise and needs it shaped like x_t "
                                     << x_t.sizes());
    x_prev = x_prev + c.noise_scale * noise;
  }
  return x_prev;
}

}  // namespace hcp::diffusion
