// A matrix product for the shape batch-1 inference gives the UNet's convolutions: many output
// channels, a long reduction (C_in x kernel) and only a few columns (B x T <= 8). OpenBLAS's sgemm
// reads the weights at about 10 GB/s on such shapes (docs/benchmarks.md); this kernel streams them
// once, at close to the memory bandwidth: 4 x 4 register tiles of AVX-512 FMAs where the CPU has
// them (25 GB/s at 4 columns on the Zen 5 EPYC, its one-core read bandwidth), else 2 x 4 tiles of
// AVX2 FMAs (20 GB/s there). Four weight rows in flight keep more DRAM streams busy than two.
//
// Torch-free on purpose: the caller (conv1d_gemm.cpp) owns layouts, threads and dispatch.
#pragma once

#include <cstdint>

namespace hcp::models {

/// The instruction sets the kernel comes in, slowest first.
enum class SkinnyKernel { none, avx2, avx512 };

/// The fastest kernel this CPU runs (runtime dispatch): avx512 needs AVX-512F, avx2 AVX2 + FMA;
/// none elsewhere (non-x86), where callers use BLAS.
SkinnyKernel skinny_gemm_kernel();

/// True when this CPU runs a kernel (skinny_gemm_kernel() != none).
bool skinny_gemm_available();

/// C[m, n] = bias[m] + sum_k A[m, k] * Bt[n, k] for rows m in [row_begin, row_end).
/// A: [M, K] row-major (the packed weights), Bt: [N, K] row-major (the im2col columns, one row per
/// output position), C: [M, N] row-major; bias may be null. `kernel` (default: the fastest) must
/// be one this CPU runs and not none. The kernels sum in different orders, so their results
/// differ by float32 rounding.
void skinny_gemm(const float* A, const float* Bt, const float* bias, float* C, std::int64_t M,
                 std::int64_t N, std::int64_t K, std::int64_t row_begin, std::int64_t row_end,
                 SkinnyKernel kernel = skinny_gemm_kernel());

}  // namespace hcp::models
