// `runtime.numerics: native | portable` (docs/reproducibility.md): whether a run's floats may
// follow this CPU's fastest kernels, or are pinned to what every x86-64 CPU with AVX2 and FMA
// computes alike, so that the same seed gives the same weights and the same table on any of them.
//
// Portable pins, before the process does any work:
//   - ATen's CPU capability      ATEN_CPU_CAPABILITY=avx2  (its vectorized ops and Sleef's maths)
//   - OpenBLAS's core type       OPENBLAS_CORETYPE=Haswell (its GEMM kernels and blocking)
//   - hcp's own kernels          HCP_MAX_CPU_ISA=avx2      (skinny GEMM tiles, fused Mish, and
//                                                           conv_impl auto's rule: conv_rule.h)
//   - one intra-op thread per worker: gradient shards and side-by-side evaluations still use
//     every core, but no reduction is ever split by the thread count;
//   - LibTorch's oneDNN convolutions off (their blocking follows the CPU's caches).
// OpenBLAS reads its variable when it loads, so the `hcp` binary sets what is missing and
// re-executes itself once (allow_numerics_reexec); a value already in the environment is never
// overridden (some machines need OPENBLAS_CORETYPE or OPENBLAS_L2_SIZE for an old OpenBLAS to
// run at all): it is kept, and named in one warning line where it gives other floats
// (portable_value_agrees). OPENBLAS_L2_SIZE does not change the Haswell kernels' results.
#pragma once

#include <string>
#include <vector>

namespace hcp {

enum class Numerics { native, portable };

const char* numerics_name(Numerics mode);

/// What apply_numerics found and set, for logs, config headers and reports.
struct NumericsState {
  Numerics mode = Numerics::native;
  std::string cpu_flags;        ///< the CPU's SIMD flags that matter here, e.g. "avx2 fma avx512f"
  std::string openblas_core;    ///< OpenBLAS's core type now in use ("" when not OpenBLAS)
  std::string aten_capability;  ///< ATen's CPU capability now in use: default | avx2 | avx512
  /// Variables found in the environment with another value than portable's, kept as found,
  /// e.g. "OPENBLAS_CORETYPE=Zen (portable: Haswell)".
  std::vector<std::string> kept;
  /// One line: "portable (ATen avx2, OpenBLAS Haswell, hcp avx2, 1 intra-op thread per worker)".
  std::string describe() const;
};

/// The environment variables portable numerics sets, with their values.
struct NumericsVariable {
  const char* name;
  const char* value;
};
const std::vector<NumericsVariable>& portable_variables();

/// Whether `value`, found in the environment for one of portable_variables(), gives portable's
/// floats: its own value (any case), or OPENBLAS_CORETYPE=Zen, whose kernels are Haswell's.
bool portable_value_agrees(const std::string& name, const std::string& value);

/// Lets apply_numerics re-execute this program (argv as given to main) when portable numerics
/// needs variables that are read at load time. Only the `hcp` binary calls it.
void allow_numerics_reexec(int argc, char** argv);

/// Applies `mode` to this process. Portable: throws ConfigError naming the missing flag on a CPU
/// without AVX2 or FMA; sets the missing variables and re-executes the program (never returns
/// then); without allow_numerics_reexec throws ConfigError listing the variables to set. Turns
/// oneDNN off and pins intra-op threads (portable_numerics()). Native undoes the pin only.
NumericsState apply_numerics(Numerics mode);

/// Whether this process runs under portable numerics (after apply_numerics).
bool portable_numerics();

/// The state now, without applying anything.
NumericsState numerics_state();

/// This CPU's SIMD flags that decide kernels (sse4_2 avx avx2 fma f16c avx512f avx512bw avx512vl
/// avx512_bf16 ...), those present, in that order.
std::string cpu_simd_flags();

/// Of AVX2 and FMA, those absent from a flag list like cpu_simd_flags()'s: "" when both are
/// there, else e.g. "fma" or "avx2 and fma".
std::string missing_portable_flags(const std::string& flags);

}  // namespace hcp
