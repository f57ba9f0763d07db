#include "hcp/train/train_settings.h"

#include <algorithm>
#include <cmath>

namespace hcp::train {

double lr_factor(const TrainSettings& settings, std::int64_t step) {
  if (settings.lr_schedule == "constant") return 1.0;
  const std::int64_t warmup = settings.warmup_steps;
  if (step < warmup) return static_cast<double>(step) / static_cast<double>(std::max<std::int64_t>(1, warmup));
  const double progress = static_cast<double>(step - warmup) /
                          static_cast<double>(std::max<std::int64_t>(1, settings.steps - warmup));
  return std::max(0.0, 0.5 * (1.0 + std::cos(M_PI * progress)));
}

}  // namespace hcp::train
