#include "hcp/diffusion/noise_schedule_settings.h"

#include "hcp/core/error.h"
#include "hcp/core/text.h"

namespace hcp::diffusion {
namespace {

[[noreturn]] void invalid(const std::string& key, const std::string& message) {
  throw ConfigError("noise schedule: " + key + ": " + message);
}

void check_choice(const std::string& key, const std::string& value,
                  const std::vector<std::string>& choices) {
  for (const auto& c : choices) {
    if (c == value) return;
  }
  invalid(key, "expected one of " + join(choices, ", ") + ", got '" + value + "'" +
                   did_you_mean(value, choices));
}

}  // namespace

void validate(const NoiseScheduleSettings& s) {
  if (s.num_train_timesteps < 1) {
    invalid("num_train_timesteps",
            "expected an integer >= 1, got " + std::to_string(s.num_train_timesteps));
  }
  check_choice("beta_schedule", s.beta_schedule, {"squaredcos_cap_v2", "linear"});
  check_choice("prediction_type", s.prediction_type, {"epsilon"});
  check_choice("variance_type", s.variance_type, {"fixed_small"});
  check_choice("timestep_spacing", s.timestep_spacing, {"trailing", "leading"});
  if (s.beta_schedule == "linear") {
    // Every beta must lie in (0, 1): beta = 0 makes 1 - ac_0 = 0 (division by zero in the
    // posterior), beta = 1 makes every later alphas_cumprod 0.
    if (!(s.beta_start > 0.0 && s.beta_start <= s.beta_end && s.beta_end < 1.0)) {
      invalid("beta_start",
              "the linear schedule needs 0 < beta_start <= beta_end < 1, got beta_start = " +
                  detail::format_double(s.beta_start) +
                  ", beta_end = " + detail::format_double(s.beta_end));
    }
  }
}

}  // namespace hcp::diffusion
