#include "hcp/models/cpu_isa.h"

#include <cstdlib>
#include <stdexcept>
#include <string>

namespace hcp::models {
namespace {

CpuIsa detected() {
#if defined(__x86_64__) || defined(__i386__)
  if (!__builtin_cpu_supports("avx2") || !__builtin_cpu_supports("fma")) return CpuIsa::none;
  return __builtin_cpu_supports("avx512f") ? CpuIsa::avx512 : CpuIsa::avx2;
#else
  return CpuIsa::none;
#endif
}

// The cap of HCP_MAX_CPU_ISA; avx512 (no cap) when unset.
CpuIsa cap() {
  const char* env = std::getenv("HCP_MAX_CPU_ISA");
  if (env == nullptr || *env == '\0') return CpuIsa::avx512;
  const std::string v(env);
  for (const CpuIsa isa : {CpuIsa::none, CpuIsa::avx2, CpuIsa::avx512}) {
    if (v == cpu_isa_name(isa)) return isa;
  }
  throw std::invalid_argument("HCP_MAX_CPU_ISA: expected none, avx2 or avx512, got '" + v + "'");
}

}  // namespace

CpuIsa cpu_isa() {
  static const CpuIsa isa = [] {
    const CpuIsa d = detected(), c = cap();
    return static_cast<int>(c) < static_cast<int>(d) ? c : d;
  }();
  return isa;
}

const char* cpu_isa_name(CpuIsa isa) {
  static constexpr const char* names[] = {"none", "avx2", "avx512"};  // CpuIsa's order
  return names[static_cast<int>(isa)];
}

}  // namespace hcp::models
