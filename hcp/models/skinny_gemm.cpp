#include "hcp/models/skinny_gemm.h"

#include <algorithm>
#include <cstring>

#include "hcp/models/cpu_isa.h"

#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
#include <immintrin.h>
#define HCP_SKINNY_X86 1
#endif

namespace hcp::models {

void to_bfloat16(const float* src, std::uint16_t* dst, std::int64_t n) {
  for (std::int64_t i = 0; i < n; ++i) {
    std::uint32_t bits;
    std::memcpy(&bits, src + i, sizeof bits);
    if ((bits & 0x7fffffffu) > 0x7f800000u) {
      // Plain truncation could clear every payload bit left and turn a NaN into an infinity;
      // setting the quiet bit keeps it a NaN.
      dst[i] = static_cast<std::uint16_t>((bits >> 16) | 0x0040u);
    } else {
      // Adding 0x7fff rounds the 16 dropped bits to nearest, the kept low bit breaks ties to even;
      // a carry out of the mantissa bumps the exponent, up to infinity, as rounding should.
      dst[i] = static_cast<std::uint16_t>((bits + 0x7fffu + ((bits >> 16) & 1u)) >> 16);
    }
  }
}

namespace {

// Rows [begin, end) of skinny_gemm_bf16, one at a time, eight columns per pass over the row so that
// each weight is read once: the portable kernel and the odd last row of the vector ones.
void rows_bf16_scalar(const std::uint16_t* A, const float* Bt, const float* bias, float* C,
                      std::int64_t N, std::int64_t K, std::int64_t begin, std::int64_t end) {
  for (std::int64_t m = begin; m < end; ++m) {
    const std::uint16_t* a = A + m * K;
    for (std::int64_t n = 0; n < N; n += 8) {
      const std::int64_t width = std::min<std::int64_t>(8, N - n);
      float s[8] = {};
      for (std::int64_t k = 0; k < K; ++k) {
        const float x = from_bfloat16(a[k]);
        for (std::int64_t j = 0; j < width; ++j) s[j] += x * Bt[(n + j) * K + k];
      }
      const float bias_m = bias ? bias[m] : 0.0f;
      for (std::int64_t j = 0; j < width; ++j) C[m * N + n + j] = s[j] + bias_m;
    }
  }
}

}  // namespace

#ifdef HCP_SKINNY_X86
namespace {

constexpr std::int64_t kPrefetchFloats = 512;
// The same 2 KB ahead in bfloat16 weights, which take half the bytes per k.
constexpr std::int64_t kPrefetchBf16 = 1024;

__attribute__((target("avx2,fma"))) inline float horizontal_sum(__m256 v) {
  __m128 s = _mm_add_ps(_mm256_castps256_ps128(v), _mm256_extractf128_ps(v, 1));
  s = _mm_add_ps(s, _mm_movehl_ps(s, s));
  s = _mm_add_ss(s, _mm_shuffle_ps(s, s, 0x55));
  return _mm_cvtss_f32(s);
}

// 8 weights at p as float32: loaded, or for bfloat16 zero-extended to 32 bits and moved to the
// high half.
__attribute__((target("avx2,fma"))) inline __m256 load8(const float* p) {
  return _mm256_loadu_ps(p);
}
__attribute__((target("avx2,fma"))) inline __m256 load8(const std::uint16_t* p) {
  const __m128i h = _mm_loadu_si128(reinterpret_cast<const __m128i*>(p));
  return _mm256_castsi256_ps(_mm256_slli_epi32(_mm256_cvtepu16_epi32(h), 16));
}
inline float weight(const float* p) { return *p; }
inline float weight(const std::uint16_t* p) { return from_bfloat16(*p); }

// Rows a0, a1 (float32 or bfloat16 weights W) against up to four columns b[0..3] (duplicates pad
// a short last group); writes out[0..3] for a0 and out[4..7] for a1.
template <class W>
__attribute__((target("avx2,fma"))) void tile_2x4(const W* a0, const W* a1, const float* const b[4],
                                                  std::int64_t K, float out[8]) {
  // The weights stream from DRAM once: prefetching 2 KB ahead took a 1024 x 5120 float32 product
  // from 11 to 17 GB/s on the EPYC (the hardware prefetcher alone does not keep up). One
  // prefetch per 64-byte line; near a row's end, the same row of the next 2-row group.
  constexpr std::int64_t line = 64 / sizeof(W), distance = 2048 / sizeof(W);
  __m256 c00 = _mm256_setzero_ps(), c01 = c00, c02 = c00, c03 = c00;
  __m256 c10 = c00, c11 = c00, c12 = c00, c13 = c00;
  std::int64_t k = 0;
  for (; k + 8 <= K; k += 8) {
    if (k % line == 0) {
      const std::int64_t ahead = k + distance < K ? k + distance : k + distance + K;
      _mm_prefetch(reinterpret_cast<const char*>(a0 + ahead), _MM_HINT_T0);
      _mm_prefetch(reinterpret_cast<const char*>(a1 + ahead), _MM_HINT_T0);
    }
    const __m256 x0 = load8(a0 + k);
    const __m256 x1 = load8(a1 + k);
    __m256 y = _mm256_loadu_ps(b[0] + k);
    c00 = _mm256_fmadd_ps(x0, y, c00);
    c10 = _mm256_fmadd_ps(x1, y, c10);
    y = _mm256_loadu_ps(b[1] + k);
    c01 = _mm256_fmadd_ps(x0, y, c01);
    c11 = _mm256_fmadd_ps(x1, y, c11);
    y = _mm256_loadu_ps(b[2] + k);
    c02 = _mm256_fmadd_ps(x0, y, c02);
    c12 = _mm256_fmadd_ps(x1, y, c12);
    y = _mm256_loadu_ps(b[3] + k);
    c03 = _mm256_fmadd_ps(x0, y, c03);
    c13 = _mm256_fmadd_ps(x1, y, c13);
  }
  out[0] = horizontal_sum(c00);
  out[1] = horizontal_sum(c01);
  out[2] = horizontal_sum(c02);
  out[3] = horizontal_sum(c03);
  out[4] = horizontal_sum(c10);
  out[5] = horizontal_sum(c11);
  out[6] = horizontal_sum(c12);
  out[7] = horizontal_sum(c13);
  for (; k < K; ++k) {
    const float x0 = weight(a0 + k), x1 = weight(a1 + k);
    for (int j = 0; j < 4; ++j) {
      out[j] += x0 * b[j][k];
      out[4 + j] += x1 * b[j][k];
    }
  }
}

// GCC 12's own AVX-512 headers leave a register "uninitialised" in their masked intrinsics
// (_mm512_reduce_add_ps and friends start from _mm512_undefined_ps), and -Wuninitialized says so.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wuninitialized"
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#endif

// Rows a, a + K, a + 2K, a + 3K against four columns b[0..3] (duplicates pad a short last group);
// writes out[4 r + j] for row r and column j. One 64-byte line of each row per iteration, each
// row prefetched 2 KB ahead; the K % 16 tail through masked loads.
__attribute__((target("avx512f"))) void tile_4x4(const float* a, std::int64_t K,
                                                 const float* const b[4], float out[16]) {
  __m512 c[4][4];
  for (auto& row : c) {
    for (__m512& v : row) v = _mm512_setzero_ps();
  }
  const float* rows[4] = {a, a + K, a + 2 * K, a + 3 * K};
  std::int64_t k = 0;
  for (; k + 16 <= K; k += 16) {
    __m512 x[4];
    // Near a row's end, the same row of the next 4-row group (as tile_4x4_bf16).
    const std::int64_t ahead =
        k + kPrefetchFloats < K ? k + kPrefetchFloats : k + kPrefetchFloats + 3 * K;
#pragma GCC unroll 4
    for (int r = 0; r < 4; ++r) {
      _mm_prefetch(reinterpret_cast<const char*>(rows[r] + ahead), _MM_HINT_T0);
      x[r] = _mm512_loadu_ps(rows[r] + k);
    }
#pragma GCC unroll 4
    for (int j = 0; j < 4; ++j) {
      const __m512 y = _mm512_loadu_ps(b[j] + k);
#pragma GCC unroll 4
      for (int r = 0; r < 4; ++r) c[r][j] = _mm512_fmadd_ps(x[r], y, c[r][j]);
    }
  }
  if (k < K) {
    const __mmask16 mask = static_cast<__mmask16>((1u << (K - k)) - 1u);
    __m512 x[4];
    for (int r = 0; r < 4; ++r) x[r] = _mm512_maskz_loadu_ps(mask, rows[r] + k);
    for (int j = 0; j < 4; ++j) {
      const __m512 y = _mm512_maskz_loadu_ps(mask, b[j] + k);
      for (int r = 0; r < 4; ++r) c[r][j] = _mm512_fmadd_ps(x[r], y, c[r][j]);
    }
  }
  for (int r = 0; r < 4; ++r) {
    for (int j = 0; j < 4; ++j) out[4 * r + j] = _mm512_reduce_add_ps(c[r][j]);
  }
}

// 16 bfloat16 at p widened to float32 with AVX-512F alone (a masked 16-bit load would need
// AVX512BW): zero-extended to 32 bits, then moved to the high half.
__attribute__((target("avx512f"))) inline __m512 widen_bf16x16(const std::uint16_t* p) {
  const __m256i h = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(p));
  return _mm512_castsi512_ps(_mm512_slli_epi32(_mm512_cvtepu16_epi32(h), 16));
}

// tile_4x4 on bfloat16 rows, 32 k per step: one 64-byte line of each row, prefetched 2 KB ahead
// (1 and 4 KB measured the same; 16 k per step with every other step prefetching, no faster). The
// loops are unrolled by pragma because at -O2 GCC 12 kept the 16 accumulators in memory, which
// halved the speed (-O3, the Release build, unrolls them anyway). On a Zen 4 EPYC a 1024 x 5120
// product at 4 columns took 0.84 ms against tile_4x4's 1.6 ms: 12.5 GB/s of bfloat16 against
// 13 GB/s of float32, both near that core's 18 GB/s of plain reads.
__attribute__((target("avx512f"))) void tile_4x4(const std::uint16_t* a, std::int64_t K,
                                                 const float* const b[4], float out[16]) {
  __m512 c[4][4];
#pragma GCC unroll 4
  for (auto& row : c) {
#pragma GCC unroll 4
    for (__m512& v : row) v = _mm512_setzero_ps();
  }
  const std::uint16_t* rows[4] = {a, a + K, a + 2 * K, a + 3 * K};
  std::int64_t k = 0;
  for (; k + 32 <= K; k += 32) {
    __m512 x[4][2];
    // Near a row's end, prefetch the start of the same row of the next 4-row group (3 K further):
    // past its end a row runs into the next row of this group, which is already streaming.
    const std::int64_t ahead =
        k + kPrefetchBf16 < K ? k + kPrefetchBf16 : k + kPrefetchBf16 + 3 * K;
#pragma GCC unroll 4
    for (int r = 0; r < 4; ++r) {
      _mm_prefetch(reinterpret_cast<const char*>(rows[r] + ahead), _MM_HINT_T0);
      x[r][0] = widen_bf16x16(rows[r] + k);
      x[r][1] = widen_bf16x16(rows[r] + k + 16);
    }
#pragma GCC unroll 2
    for (int h = 0; h < 2; ++h) {
#pragma GCC unroll 4
      for (int j = 0; j < 4; ++j) {
        const __m512 y = _mm512_loadu_ps(b[j] + k + 16 * h);
#pragma GCC unroll 4
        for (int r = 0; r < 4; ++r) c[r][j] = _mm512_fmadd_ps(x[r][h], y, c[r][j]);
      }
    }
  }
  // The last K % 32 weights: 16 at a time, then the last K % 16 of each row copied out,
  // zero-padded, so that no load reads past a row (the masked column loads zero the padding's
  // products).
  for (; k < K; k += 16) {
    const std::int64_t width = std::min<std::int64_t>(16, K - k);
    const __mmask16 mask = static_cast<__mmask16>((1u << width) - 1u);
    __m512 x[4];
#pragma GCC unroll 4
    for (int r = 0; r < 4; ++r) {
      if (width == 16) {
        x[r] = widen_bf16x16(rows[r] + k);
      } else {
        std::uint16_t tail[16] = {};
        for (std::int64_t i = 0; i < width; ++i) tail[i] = rows[r][k + i];
        x[r] = widen_bf16x16(tail);
      }
    }
#pragma GCC unroll 4
    for (int j = 0; j < 4; ++j) {
      const __m512 y = _mm512_maskz_loadu_ps(mask, b[j] + k);
#pragma GCC unroll 4
      for (int r = 0; r < 4; ++r) c[r][j] = _mm512_fmadd_ps(x[r], y, c[r][j]);
    }
  }
#pragma GCC unroll 4
  for (int r = 0; r < 4; ++r) {
#pragma GCC unroll 4
    for (int j = 0; j < 4; ++j) out[4 * r + j] = _mm512_reduce_add_ps(c[r][j]);
  }
}

#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic pop
#endif

// The group of up to four columns from n: b[] points at them, the last repeated to fill four;
// width = how many are real.
void column_group(const float* Bt, std::int64_t N, std::int64_t K, std::int64_t n,
                  const float* b[4], std::int64_t& width) {
  width = std::min<std::int64_t>(4, N - n);
  for (std::int64_t j = 0; j < 4; ++j) b[j] = Bt + (n + std::min(j, width - 1)) * K;
}

}  // namespace

SkinnyKernel skinny_gemm_kernel() {
  switch (cpu_isa()) {
    case CpuIsa::avx512:
      return SkinnyKernel::avx512;
    case CpuIsa::avx2:
      return SkinnyKernel::avx2;
    case CpuIsa::none:
      break;
  }
  return SkinnyKernel::none;
}

bool skinny_gemm_available() { return skinny_gemm_kernel() != SkinnyKernel::none; }

namespace {

// Rows [row_begin, row_end) of C for weights W (float32 or bfloat16): 4-row AVX-512 tiles where
// the kernel is avx512, then 2-row AVX2 tiles, then an odd last row.
template <class W>
void skinny_rows(const W* A, const float* Bt, const float* bias, float* C, std::int64_t N,
                 std::int64_t K, std::int64_t row_begin, std::int64_t row_end,
                 SkinnyKernel kernel) {
  std::int64_t m = row_begin;
  const float* b[4];
  std::int64_t width = 0;
  if (kernel == SkinnyKernel::avx512) {
    float tile[16];
    for (; m + 4 <= row_end; m += 4) {
      for (std::int64_t n = 0; n < N; n += 4) {
        column_group(Bt, N, K, n, b, width);
        tile_4x4(A + m * K, K, b, tile);
        for (std::int64_t r = 0; r < 4; ++r) {
          const float bias_r = bias ? bias[m + r] : 0.0f;
          for (std::int64_t j = 0; j < width; ++j)
            C[(m + r) * N + n + j] = tile[4 * r + j] + bias_r;
        }
      }
    }
  }
  float tile[8];
  for (; m + 2 <= row_end; m += 2) {  // AVX2, or the last rows of the AVX-512 kernel
    const W* a0 = A + m * K;
    const W* a1 = a0 + K;
    for (std::int64_t n = 0; n < N; n += 4) {
      column_group(Bt, N, K, n, b, width);
      tile_2x4(a0, a1, b, K, tile);
      const float bias0 = bias ? bias[m] : 0.0f, bias1 = bias ? bias[m + 1] : 0.0f;
      for (std::int64_t j = 0; j < width; ++j) {
        C[m * N + n + j] = tile[j] + bias0;
        C[(m + 1) * N + n + j] = tile[4 + j] + bias1;
      }
    }
  }
  for (; m < row_end; ++m) {  // an odd last row
    for (std::int64_t n = 0; n < N; ++n) {
      float s = 0.0f;
      for (std::int64_t k = 0; k < K; ++k) s += weight(A + m * K + k) * Bt[n * K + k];
      C[m * N + n] = s + (bias ? bias[m] : 0.0f);
    }
  }
}

}  // namespace

void skinny_gemm(const float* A, const float* Bt, const float* bias, float* C, std::int64_t M,
                 std::int64_t N, std::int64_t K, std::int64_t row_begin, std::int64_t row_end,
                 SkinnyKernel kernel) {
  (void)M;
  skinny_rows(A, Bt, bias, C, N, K, row_begin, row_end, kernel);
}

void skinny_gemm_bf16(const std::uint16_t* A, const float* Bt, const float* bias, float* C,
                      std::int64_t M, std::int64_t N, std::int64_t K, std::int64_t row_begin,
                      std::int64_t row_end, SkinnyKernel kernel) {
  (void)M;
  if (kernel == SkinnyKernel::none) {
    rows_bf16_scalar(A, Bt, bias, C, N, K, row_begin, row_end);
    return;
  }
  skinny_rows(A, Bt, bias, C, N, K, row_begin, row_end, kernel);
}

#else

SkinnyKernel skinny_gemm_kernel() { return SkinnyKernel::none; }

bool skinny_gemm_available() { return false; }

void skinny_gemm(const float*, const float*, const float*, float*, std::int64_t, std::int64_t,
                 std::int64_t, std::int64_t, std::int64_t, SkinnyKernel) {}

void skinny_gemm_bf16(const std::uint16_t* A, const float* Bt, const float* bias, float* C,
                      std::int64_t, std::int64_t N, std::int64_t K, std::int64_t row_begin,
                      std::int64_t row_end, SkinnyKernel) {
  rows_bf16_scalar(A, Bt, bias, C, N, K, row_begin, row_end);
}

#endif

}  // namespace hcp::models
