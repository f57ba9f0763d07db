#include "hcp/models/ema_settings.h"

#include <algorithm>
#include <cmath>

namespace hcp::models {

// DP `diffusion_policy/model/diffusion/ema_model.py`, EMAModel.get_decay:
//   step = max(0, optimization_step - self.update_after_step - 1)
//   value = 1 - (1 + step / self.inv_gamma) ** -self.power
//   if step <= 0: return 0.0
//   return max(self.min_value, min(value, self.max_value))
// Note the "- 1" (DP's code has it, docs/teacher.md): with update_after_step = 0 the first two
// updates copy the model; without it only the first would.
double ema_decay(const EmaSettings& settings, int64_t optimization_step) {
  const int64_t step = std::max<int64_t>(0, optimization_step - settings.update_after_step - 1);
  if (step <= 0) return 0.0;
  const double value =
      1.0 - std::pow(1.0 + static_cast<double>(step) / settings.inv_gamma, -settings.power);
  return std::max(settings.min_value, std::min(value, settings.max_value));
}

}  // namespace hcp::models
