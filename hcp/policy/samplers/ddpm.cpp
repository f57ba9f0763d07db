// ddpm: the teacher's whole N-step ancestral chain (Diffusion Policy's sampler). NFE = N.
#include "hcp/policy/sampler.h"

namespace hcp::policy {

void register_ddpm(SamplerRegistry& registry) {
  registry.add<NoSamplerOptions>(
      "ddpm", {"N <= K ancestral teacher steps (Diffusion Policy)   NFE = N", false},
      [](const SamplerContext& c, const NoSamplerOptions&) {
        SamplerPlan plan;
        plan.teacher_steps = c.chain_steps(0, c.chain_length());
        return plan;
      });
}

}  // namespace hcp::policy
