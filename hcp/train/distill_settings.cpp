#include "hcp/train/distill_settings.h"

#include <yaml-cpp/yaml.h>

#include <algorithm>

#include "hcp/core/config.h"
#include "hcp/core/error.h"
#include "hcp/core/settings_io.h"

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

std::vector<std::int64_t> untrained_jump_times(const std::string& config_yaml,
                                               const std::string& source,
                                               const std::vector<std::int64_t>& times) {
  DistillSettings d;
  try {
    const YAML::Node stored = YAML::Load(config_yaml);
    if (!stored.IsMap() || !stored["distill"]) return {};
    d = parse_section<DistillSettings>(Config(stored, {}, source), "distill");
  } catch (const std::exception&) {
    return {};  // a config of another version: nothing to compare with
  }
  if (d.t_sampling == TimeSampling::uniform || d.jump_times.empty()) return {};
  const std::int64_t above = d.targets == DistillTargets::trajectories ? 0 : d.window_half_width;
  std::vector<std::int64_t> out;
  for (const std::int64_t t : times) {
    bool trained = false;
    for (const std::int64_t c : d.jump_times) {
      trained = trained || (t >= c - d.window_half_width && t <= c + above);
    }
    if (!trained) out.push_back(t);
  }
  return out;
}

}  // namespace hcp::train
