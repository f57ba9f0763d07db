// The `noise_schedule:` settings of a DDPM / DDIM teacher (docs/teacher.md, the paper's Sec. IV-A).
//
// Defaults follow Diffusion Policy's DDPMScheduler config (K = 100, squaredcos_cap_v2, epsilon
// prediction, clip_sample); the paper's teacher uses K = 80. Torch-free.
#pragma once

#include <cstdint>
#include <string>

#include "hcp/core/settings_io.h"

namespace hcp::diffusion {

struct NoiseScheduleSettings {
  int64_t num_train_timesteps = 100;                ///< K: training timesteps t = 0..K-1
  std::string beta_schedule = "squaredcos_cap_v2";  ///< squaredcos_cap_v2 | linear
  double beta_start = 1e-4;                         ///< linear schedule: beta_0
  double beta_end = 0.02;                           ///< linear schedule: beta_{K-1}
  bool clip_sample = true;                          ///< clip the predicted x0 to [-1, 1]
  std::string prediction_type = "epsilon";          ///< the model predicts the noise eps
  std::string variance_type = "fixed_small";        ///< DDPM posterior variance (beta tilde)
  bool set_alpha_to_one = true;  ///< DDIM: alphas_cumprod "before t = 0" is 1 (else ac[0])
  /// Where N < K inference steps sit on the grid: trailing (diffusers' `trailing`: round(K - i K/N)
  /// - 1, starts at K - 1) | leading (diffusers' default: (N - 1 - i) floor(K/N), which for
  /// K = 80, N = 50 starts at t = 49). Identical when N = K. docs/method.md, "Timestep spacing".
  std::string timestep_spacing = "trailing";
};

template <class V>
void visit_fields(V& v, NoiseScheduleSettings& s) {
  v.field("num_train_timesteps", s.num_train_timesteps, Rule().min(1));
  v.field("beta_schedule", s.beta_schedule, Rule().one_of({"squaredcos_cap_v2", "linear"}));
  v.field("beta_start", s.beta_start, Rule().min(0).max(1));
  v.field("beta_end", s.beta_end, Rule().min(0).max(1));
  v.field("clip_sample", s.clip_sample);
  v.field("prediction_type", s.prediction_type, Rule().one_of({"epsilon"}));
  v.field("variance_type", s.variance_type, Rule().one_of({"fixed_small"}));
  v.field("set_alpha_to_one", s.set_alpha_to_one);
  v.field("timestep_spacing", s.timestep_spacing, Rule().one_of({"trailing", "leading"}));
}

/// Checks what the YAML rules check, for settings built in code, plus the linear range
/// 0 < beta_start <= beta_end < 1. Throws hcp::ConfigError naming the field.
void validate(const NoiseScheduleSettings& settings);

}  // namespace hcp::diffusion
