#include "hcp/train/distill_settings.h"

#include <algorithm>

#include "hcp/core/error.h"

namespace hcp::train {

void validate_distill_settings(const DistillSettings& s, std::int64_t K) {
  if (s.optim.betas.size() != 2) throw ConfigError("distill.betas: expected two values [beta1, beta2]");
  if (s.alpha == 0 && s.beta == 0) throw ConfigError("distill.alpha, distill.beta: both are 0 (no loss)");
  if (K < 2) throw ConfigError("policy.noise_scheduler.num_train_timesteps: distillation needs K >= 2");
  const auto check_grid = [&](const char* key, const std::vector<std::int64_t>& times, std::int64_t lo) {
    for (const std::int64_t t : times) {
      if (t < lo || t >= K) {
        throw ConfigError(std::string("distill.") + key + ": " + std::to_string(t) +
                          " is outside the teacher's grid [" + std::to_string(lo) + ", " +
                          std::to_string(K) + ")");
      }
    }
  };
  if (s.targets == DistillTargets::trajectories && s.alpha == 0) {
    throw ConfigError(
        "distill.alpha: 0 with distill.targets: trajectories leaves no loss (L_DSM "
        "needs ground truth: use distill.targets: forward)");
  }
  check_grid("val_times", s.val_times, 0);
  check_grid("jump_times", s.jump_times, 1);
}

std::vector<std::int64_t> resolved_val_times(const DistillSettings& s,
                                             const std::vector<std::int64_t>& jump_times,
                                             std::int64_t K) {
  std::vector<std::int64_t> out = s.val_times;
  if (out.empty()) out = jump_times;
  if (out.empty()) out = {K / 4, K / 2, (3 * K) / 4, K - 1};
  std::sort(out.begin(), out.end());
  out.erase(std::unique(out.begin(), out.end()), out.end());
  return out;
}

}  // namespace hcp::train
