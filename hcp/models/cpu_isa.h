// The instruction set hcp's own kernels target on this CPU (skinny_gemm.h, mish.h, bf16_weights.h)
// and the one `conv_impl: auto` chooses its rule for (conv1d_gemm.h). Torch-free, in the kernels'
// library (torch_ops.h).
#pragma once

namespace hcp::models {

/// `avx512`: AVX-512F with AVX2 and FMA; `avx2`: AVX2 and FMA; `none`: neither (scalar kernels).
enum class CpuIsa { none, avx2, avx512 };

/// This CPU's, detected once. The environment variable HCP_MAX_CPU_ISA (none | avx2 | avx512)
/// caps it: with OpenBLAS's OPENBLAS_CORETYPE, oneDNN's ONEDNN_MAX_CPU_ISA and LibTorch's
/// ATEN_CPU_CAPABILITY, an AVX-512 machine then runs the kernels an AVX2 one would
/// (docs/benchmarks.md). Throws std::invalid_argument, once per call, for any other value.
CpuIsa cpu_isa();

const char* cpu_isa_name(CpuIsa isa);

}  // namespace hcp::models
