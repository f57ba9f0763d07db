// hcp_ode, the ceiling of every student sampler at the same t_s and seeds: hcp's N_s ancestral
// teacher steps down to t_s, then the teacher's deterministic DDIM (eta = 0) over the rest of the
// N-step chain, the teacher's own probability-flow ODE: what a perfect consistency student
// returns. NFE = N. With sampler.relabel_to, the hand-over is at the relabelled time and the
// DDIM runs over every grid step from there.
#include "hcp/policy/sampler.h"

namespace hcp::policy {

void register_hcp_ode(SamplerRegistry& registry) {
  registry.add<NoSamplerOptions>(
      "hcp_ode",
      {"hcp's N_s teacher steps, then the teacher's DDIM ODE to 0 (the ceiling)   NFE = N", false,
       SwitchPoint::after_prefix},
      [](const SamplerContext& c, const NoSamplerOptions&) {
        const std::int64_t prefix = c.prefix();
        SamplerPlan plan;
        plan.teacher_steps = c.chain_steps(0, prefix);
        const std::int64_t t = c.hand_over(plan);
        if (t < 0) return plan;  // the prefix is the whole chain
        // After a relabel: every grid step from t_c (the jump's targets, docs/method.md).
        const auto ode = plan.relabelled_from >= 0
                             ? c.ode_to_zero(t)
                             : c.chain_steps(prefix, c.chain_length() - prefix, true, 0.0);
        plan.teacher_steps.insert(plan.teacher_steps.end(), ode.begin(), ode.end());
        return plan;
      });
}

}  // namespace hcp::policy
