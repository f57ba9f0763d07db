#include "hcp/policy/policy.h"

#include <ATen/CPUGeneratorImpl.h>

namespace hcp::policy {

at::Generator make_generator(std::uint64_t seed) { return at::detail::createCPUGenerator(seed); }

}  // namespace hcp::policy
