// The scalars of one reverse step of the teacher's chain, computed in float64 by the DDPM and
// DDIM schedulers. Their step() functions apply them, and the TorchScript export replays them,
// so that both compute exactly the same thing:
//   x0_hat = (x_t - eps_scale * eps) / x0_divisor          (Ho et al. Eq. 15)
//   x0_hat = clamp(x0_hat, -1, 1)                           when clip
//   x_prev = x0_weight * x0_hat + carry_weight * carry      carry = eps (DDIM) or x_t (DDPM)
//   x_prev = x_prev + noise_scale * noise                   when add_noise
// Torch-free.
#pragma once

#include <cstdint>

namespace hcp::diffusion {

struct StepCoefficients {
  std::int64_t timestep = 0;  ///< t of the step (x_t -> x_{t - K / N})
  double eps_scale = 0.0;     ///< sqrt(1 - ac_t)
  double x0_divisor = 1.0;    ///< sqrt(ac_t)
  bool clip = false;          ///< clip_sample
  double x0_weight = 0.0;
  double carry_weight = 0.0;
  bool carry_eps = false;     ///< DDIM: the direction term uses eps; DDPM: x_t
  double noise_scale = 0.0;
  bool add_noise = false;

  bool operator==(const StepCoefficients& o) const {
    return timestep == o.timestep && eps_scale == o.eps_scale && x0_divisor == o.x0_divisor &&
           clip == o.clip && x0_weight == o.x0_weight && carry_weight == o.carry_weight &&
           carry_eps == o.carry_eps && noise_scale == o.noise_scale && add_noise == o.add_noise;
  }
};

}  // namespace hcp::diffusion
