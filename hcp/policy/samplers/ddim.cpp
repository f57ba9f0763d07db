#include "hcp/policy/samplers/ddim.h"

#include "hcp/policy/sampler.h"

namespace hcp::policy {

void register_ddim(SamplerRegistry& registry) {
  registry.add<DdimOptions>("ddim", {"N teacher DDIM steps with eta   NFE = N", false},
                            [](const SamplerContext& c, const DdimOptions& o) {
                              SamplerPlan plan;
                              plan.teacher_steps = c.chain_steps(0, c.chain_length(), true, o.eta);
                              return plan;
                            });
}

}  // namespace hcp::policy
