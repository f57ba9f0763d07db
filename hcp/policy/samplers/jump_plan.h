// The plan every student sampler starts from: x_T, `prefix` ancestral teacher steps, then the
// jump at the context's switch time t_s (none when the prefix is the whole chain), or at
// sampler.relabel_to after the affine relabel when t_s is above it (SamplerContext::hand_over).
#pragma once

#include "hcp/policy/sampler.h"

namespace hcp::policy {

inline SamplerPlan jump_plan(const SamplerContext& c, std::int64_t prefix) {
  SamplerPlan plan;
  plan.teacher_steps = c.chain_steps(0, prefix);
  plan.jump_timestep = c.hand_over(plan);  // -1: the chain is done
  plan.clamp_output = true;
  return plan;
}

}  // namespace hcp::policy
