// hcp_denoise, the floor of every student sampler at the same t_s and seeds: hcp's N_s
// ancestral teacher steps down to t_s, then the teacher's x0_hat there (Ho et al. Eq. 15,
// clipped as clip_sample says): what a pure denoiser E[x0 | x_t] returns. NFE = N_s + 1.
#include "hcp/policy/sampler.h"

namespace hcp::policy {

void register_hcp_denoise(SamplerRegistry& registry) {
  registry.add<NoSamplerOptions>(
      "hcp_denoise",
      {"hcp's N_s teacher steps, then the teacher's x0_hat at t_s (the floor)   NFE = N_s + 1",
       false, SwitchPoint::after_prefix},
      [](const SamplerContext& c, const NoSamplerOptions&) {
        SamplerPlan plan;
        plan.teacher_steps = c.chain_steps(0, c.prefix());
        const std::int64_t t_s = c.hand_over(plan);  // relabelled when relabel_to says so
        if (t_s < 0) return plan;  // the prefix is the whole chain
        plan.teacher_steps.push_back(c.denoise_step(t_s));
        plan.clamp_output = true;
        return plan;
      });
}

}  // namespace hcp::policy
