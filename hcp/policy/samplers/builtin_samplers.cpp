// The built-in sampler types: one file each in this folder (`<name>.cpp` defines
// `void register_<name>(SamplerRegistry&)`), one line each in the list below
// (docs/architecture.md, "How to add a sampler").
#include "hcp/policy/sampler.h"

#define HCP_BUILTIN_SAMPLERS(X) \
  X(ddpm)                       \
  X(ddim)                       \
  X(hcp)                        \
  X(consistency)                \
  X(hcp_chain)                  \
  X(hcp_ode)                    \
  X(hcp_denoise)

namespace hcp::policy {

#define HCP_DECLARE_SAMPLER(name) void register_##name(SamplerRegistry& registry);
HCP_BUILTIN_SAMPLERS(HCP_DECLARE_SAMPLER)
#undef HCP_DECLARE_SAMPLER

void register_builtin_samplers(SamplerRegistry& registry) {
#define HCP_REGISTER_SAMPLER(name) register_##name(registry);
  HCP_BUILTIN_SAMPLERS(HCP_REGISTER_SAMPLER)
#undef HCP_REGISTER_SAMPLER
}

}  // namespace hcp::policy
