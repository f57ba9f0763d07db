// Settings of the exponential moving average of the weights (DP's EMAModel; docs/teacher.md).
// Torch-free. DP's config uses power 0.75 (its class default is 2/3).
#pragma once

#include <cstdint>

#include "hcp/core/settings_io.h"

namespace hcp::models {

struct EmaSettings {
  int64_t update_after_step = 0;  ///< optimization steps before the warm-up starts
  double inv_gamma = 1.0;         ///< inverse multiplicative factor of the warm-up
  double power = 0.75;            ///< exponent of the warm-up: 1 - (1 + step / inv_gamma)^-power
  double min_value = 0.0;         ///< lower clamp of the decay
  double max_value = 0.9999;      ///< upper clamp of the decay
};

template <class V>
void visit_fields(V& v, EmaSettings& s) {
  v.field("update_after_step", s.update_after_step, Rule().min(0));
  v.field("inv_gamma", s.inv_gamma, Rule().min(1e-12));
  v.field("power", s.power, Rule().min(0));
  v.field("min_value", s.min_value, Rule().min(0).max(1));
  v.field("max_value", s.max_value, Rule().min(0).max(1));
}

/// DP's EMAModel.get_decay (`diffusion_policy/model/diffusion/ema_model.py`):
///   step  = max(0, optimization_step - update_after_step - 1)
///   decay = 0 if step <= 0 else clamp(1 - (1 + step / inv_gamma)^-power, min_value, max_value)
/// `optimization_step` is the number of EMA updates made before this one (DP's counter starts at 0
/// and is incremented after each update; the trainer updates once per optimizer step), so the
/// first two updates copy the weights (decay 0) and the third uses 1 - 2^-power.
double ema_decay(const EmaSettings& settings, int64_t optimization_step);

}  // namespace hcp::models
