// A matrix product for the shape batch-1 inference gives the UNet's convolutions: many output
// channels, a long reduction (C_in x kernel) and only a few columns (B x T <= 8). OpenBLAS's sgemm
// reads the weights at about 10 GB/s on such shapes (docs/benchmarks.md); this kernel streams them
// once, at close to the memory bandwidth: 4 x 4 register tiles of AVX-512 FMAs where the CPU has
// them (25 GB/s at 4 columns on the Zen 5 EPYC, its one-core read bandwidth), else 2 x 4 tiles of
// AVX2 FMAs (20 GB/s there). Four weight rows in flight keep more DRAM streams busy than two.
//
// skinny_gemm_bf16 is the same product with bfloat16 weights. Batch-1 inference is bound by the
// bytes of weights it reads, not by arithmetic, so halving those bytes is the point: the weights
// are widened to float32 in registers and the sums stay float32. A 1024 x 5120 product at 4
// columns took 0.84 ms instead of 1.6 on a Zen 4 EPYC (about the same GB/s, half the bytes).
//
// Torch-free on purpose: the caller (conv1d_gemm.cpp) owns layouts, threads and dispatch.
#pragma once

#include <cstdint>
#include <cstring>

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

/// dst[i] = src[i] rounded to bfloat16 (the high 16 bits of a float32), to nearest, ties to even;
/// infinities stay infinite, NaNs stay NaN (quiet), finite values past the largest bfloat16 become
/// infinite. Scalar: it runs once per weight load.
void to_bfloat16(const float* src, std::uint16_t* dst, std::int64_t n);

/// The float32 a bfloat16 stands for (exact: its low 16 bits are zero).
inline float from_bfloat16(std::uint16_t h) {
  const std::uint32_t bits = static_cast<std::uint32_t>(h) << 16;
  float f;
  std::memcpy(&f, &bits, sizeof f);
  return f;
}

/// skinny_gemm with bfloat16 weights: A is [M, K] row-major bfloat16 (to_bfloat16 of the float32
/// weights), everything else float32 and as in skinny_gemm. Half the weight bytes are streamed;
/// products and sums are float32, so the results differ from skinny_gemm's on the float32 weights
/// by the weights' rounding alone (at most 2^-8 relative per weight: bfloat16 keeps 8 significant
/// bits), plus float32 rounding; they sum in skinny_gemm's order, so on bfloat16-exact weights the
/// two agreed bit for bit in the tests.
/// Unlike skinny_gemm, kernel may be none: a portable scalar loop, for CPUs without AVX2 (and the
/// only kernel off x86), correct but about 13 times slower than the AVX-512 one.
void skinny_gemm_bf16(const std::uint16_t* A, const float* Bt, const float* bias, float* C,
                      std::int64_t M, std::int64_t N, std::int64_t K, std::int64_t row_begin,
                      std::int64_t row_end, SkinnyKernel kernel = skinny_gemm_kernel());

}  // namespace hcp::models
