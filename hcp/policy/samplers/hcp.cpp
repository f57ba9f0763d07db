// hcp: N_s ancestral teacher steps down to t_s, then one student jump x0 = g(x_{t_s}, t_s, c)
// (the paper's Eq. 1). NFE = N_s + 1; with N_s = N the whole chain ran and there is no jump.
#include "hcp/policy/samplers/jump_plan.h"

namespace hcp::policy {

void register_hcp(SamplerRegistry& registry) {
  registry.add<NoSamplerOptions>(
      "hcp",
      {"N_s ancestral teacher steps to t_s, then one student jump (Eq. 1)   NFE = N_s + 1", true,
       SwitchPoint::after_prefix},
      [](const SamplerContext& c, const NoSamplerOptions&) { return jump_plan(c, c.prefix()); });
}

}  // namespace hcp::policy
