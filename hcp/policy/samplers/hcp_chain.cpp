#include "hcp/policy/samplers/hcp_chain.h"

#include <cmath>

#include "hcp/policy/samplers/jump_plan.h"

namespace hcp::policy {
namespace {

// x_tau = x0 + sqrt(1 - gamma^2) sigma_tau eps_det + gamma sigma_tau z for each tau (the
// executor, Sampler::sample, applies it): the plan carries the two scales.
SamplerPlan chain_plan(const SamplerContext& c, const HcpChainOptions& o) {
  SamplerPlan plan = jump_plan(c, c.prefix());
  const std::int64_t t_s = plan.jump_timestep;
  if (t_s < 0 && !o.chain_times.empty()) {
    throw c.error("chain_times", "no jumps after a prefix that reaches t = 0");
  }
  std::int64_t above = t_s;
  for (const std::int64_t tau : o.chain_times) {
    if (tau < 0 || tau >= above) {
      throw c.error("chain_times", "expected grid timesteps in [0, " + std::to_string(t_s) +
                                       "), strictly descending; got " + std::to_string(tau));
    }
    above = tau;
  }
  plan.chain_times = o.chain_times;
  for (const std::int64_t tau : o.chain_times) {
    const double sigma_tau = c.sigmas().sigma(tau);
    plan.chain_det_scale.push_back(std::sqrt(1.0 - o.gamma * o.gamma) * sigma_tau);
    plan.chain_noise_scale.push_back(o.gamma * sigma_tau);
  }
  return plan;
}

}  // namespace

void register_hcp_chain(SamplerRegistry& registry) {
  registry.add<HcpChainOptions>(
      "hcp_chain",
      {"hcp, then per chain_times a CTM gamma re-noising and a jump   NFE = N_s + 1 + m", true,
       SwitchPoint::after_prefix},
      chain_plan);
}

}  // namespace hcp::policy
