// The one formula of a reverse step of the teacher's chain (step_coefficients.h), applied by the
// DDPM and DDIM schedulers' step() and by the samplers' plan executor (hcp/policy/sampler.h), so
// that eager sampling and the TorchScript export compute exactly the same thing.
#pragma once

#include <ATen/core/Tensor.h>

#include "hcp/diffusion/step_coefficients.h"

namespace hcp::diffusion {

/// x_prev from x_t and the network's eps (Ho et al. Eq. 15 for x0_hat, then DDPM's posterior mean
/// or DDIM's update, as `c` says). `noise` [like x_t] is needed only when c.add_noise; hcp::Error
/// names the step's timestep for a missing or misshapen one, and for eps shaped unlike x_t.
at::Tensor apply_step(const StepCoefficients& c, const at::Tensor& x_t, const at::Tensor& eps,
                      const at::Tensor& noise);

}  // namespace hcp::diffusion
