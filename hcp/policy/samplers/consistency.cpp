// consistency: one student jump from t = T, the Consistency-Policy baseline (Prasad et al. 2024).
// NFE = 1.
#include "hcp/policy/samplers/jump_plan.h"

namespace hcp::policy {

void register_consistency(SamplerRegistry& registry) {
  registry.add<NoSamplerOptions>(
      "consistency",
      {"one student jump from t = T (the Consistency-Policy baseline)   NFE = 1", true,
       SwitchPoint::top},
      [](const SamplerContext& c, const NoSamplerOptions&) { return jump_plan(c, 0); });
}

}  // namespace hcp::policy
