#include "hcp/train/distill_settings.h"

#include <algorithm>

#include "hcp/core/error.h"

namespace hcp::train {

void validate_distill_settings(const DistillSettings& s, std::int64_t K) {
  if (s.optim.betas.size() != 2) throw ConfigError("distill.betas: expected two values [beta1, beta2]");
  if (s.alpha == 0 && s.beta == 0) throw ConfigError("distill.alpha, distill.beta: both are 0 (no loss)");
  for (const std::int64_t t : s.val_times) {
    if (t < 0 || t >= K) {
      throw ConfigError("distill.val_times: " + std::to_string(t) + " is outside the teacher's grid [0, " +
                        std::to_string(K) + ")");
    }
  }
  if (s.switch_t >= K) {
    throw ConfigError("distill.switch_t: " + std::to_string(s.switch_t) +
                      " is outside the teacher's grid [0, " + std::to_string(K) + ")");
  }
  if (K < 2) throw ConfigError("policy.noise_scheduler.num_train_timesteps: distillation needs K >= 2");
}

std::vector<std::int64_t> resolved_val_times(const DistillSettings& s, std::int64_t K) {
  std::vector<std::int64_t> out = s.val_times;
  if (out.empty()) out = {K / 4, K / 2, (3 * K) / 4, K - 1};
  std::sort(out.begin(), out.end());
  out.erase(std::unique(out.begin(), out.end()), out.end());
  return out;
}

}  // namespace hcp::train
