// A matrix product for the shape batch-1 inference gives the UNet's convolutions: many output
// channels, a long reduction (C_in x kernel) and only a few columns (B x T <= 8). OpenBLAS's sgemm
// reads the weights at about 10 GB/s on such shapes (docs/benchmarks.md); this kernel streams them
// once, at close to the memory bandwidth, with 2 x 4 register tiles of AVX2 FMAs.
//
// Torch-free on purpose: the caller (conv1d_gemm.cpp) owns layouts, threads and dispatch.
#pragma once

#include <cstdint>

namespace hcp::models {

/// True when this CPU runs the kernel (x86-64 with AVX2 and FMA). Elsewhere callers use BLAS.
bool skinny_gemm_available();

/// C[m, n] = bias[m] + sum_k A[m, k] * Bt[n, k] for rows m in [row_begin, row_end).
/// A: [M, K] row-major (the packed weights), Bt: [N, K] row-major (the im2col columns, one row per
/// output position), C: [M, N] row-major; bias may be null. Requires skinny_gemm_available().
void skinny_gemm(const float* A, const float* Bt, const float* bias, float* C, std::int64_t M,
                 std::int64_t N, std::int64_t K, std::int64_t row_begin, std::int64_t row_end);

}  // namespace hcp::models
