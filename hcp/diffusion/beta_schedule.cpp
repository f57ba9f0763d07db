#include "hcp/diffusion/beta_schedule.h"

#include <algorithm>
#include <cmath>

#include "hcp/core/error.h"

namespace hcp::diffusion {
namespace {

constexpr double kPi = 3.14159265358979323846;  // == Python's math.pi as a double

// The cosine alpha-bar f(u), u in [0, 1] (improved DDPM, Eq. 17).
double cosine_alpha_bar(double u) {
  const double c = std::cos((u + 0.008) / 1.008 * kPi / 2.0);
  return c * c;
}

}  // namespace

std::vector<double> squaredcos_cap_v2_betas(int64_t num_train_timesteps, double max_beta) {
  HCP_CHECK(num_train_timesteps >= 1, "num_train_timesteps = " << num_train_timesteps);
  const auto k = static_cast<double>(num_train_timesteps);
  std::vector<double> betas(static_cast<size_t>(num_train_timesteps));
  for (int64_t i = 0; i < num_train_timesteps; ++i) {
    const double t1 = static_cast<double>(i) / k;
    const double t2 = static_cast<double>(i + 1) / k;
    betas[static_cast<size_t>(i)] =
        std::min(1.0 - cosine_alpha_bar(t2) / cosine_alpha_bar(t1), max_beta);
  }
  return betas;
}

std::vector<double> linear_betas(int64_t num_train_timesteps, double beta_start, double beta_end) {
  HCP_CHECK(num_train_timesteps >= 1, "num_train_timesteps = " << num_train_timesteps);
  std::vector<double> betas(static_cast<size_t>(num_train_timesteps), beta_start);
  if (num_train_timesteps == 1) return betas;
  const auto last = static_cast<double>(num_train_timesteps - 1);
  for (int64_t i = 0; i < num_train_timesteps; ++i) {
    betas[static_cast<size_t>(i)] =
        beta_start + (beta_end - beta_start) * static_cast<double>(i) / last;
  }
  return betas;
}

std::vector<double> cumulative_alphas(const std::vector<double>& betas) {
  std::vector<double> ac(betas.size());
  double product = 1.0;
  for (size_t i = 0; i < betas.size(); ++i) {
    product *= 1.0 - betas[i];
    ac[i] = product;
  }
  return ac;
}

BetaSchedule make_beta_schedule(const NoiseScheduleSettings& settings) {
  validate(settings);
  BetaSchedule schedule;
  if (settings.beta_schedule == "squaredcos_cap_v2") {
    schedule.betas = squaredcos_cap_v2_betas(settings.num_train_timesteps);
  } else {
    schedule.betas =
        linear_betas(settings.num_train_timesteps, settings.beta_start, settings.beta_end);
  }
  schedule.alphas_cumprod = cumulative_alphas(schedule.betas);
  return schedule;
}

}  // namespace hcp::diffusion
