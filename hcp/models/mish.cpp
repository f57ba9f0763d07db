#include "hcp/models/mish.h"

#include <ATen/Parallel.h>

#include <cstdint>

#include "hcp/models/cpu_isa.h"

#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
#include <immintrin.h>
#define HCP_MISH_X86 1
#endif

namespace hcp::models {
namespace {

constexpr std::int64_t kGrain = 32768;  // elements per parallel chunk

#ifdef HCP_MISH_X86
// e^x for x clamped to [-87, 20]: x = k ln2 + f with |f| <= ln2 / 2; e^f by Cephes' degree-6
// polynomial (ln2 split in two for an exact f); 2^k written into the exponent bits.
__attribute__((target("avx2,fma"))) inline __m256 exp_clamped(__m256 x) {
  x = _mm256_max_ps(_mm256_min_ps(x, _mm256_set1_ps(20.0f)), _mm256_set1_ps(-87.0f));
  const __m256 k = _mm256_round_ps(_mm256_mul_ps(x, _mm256_set1_ps(1.44269504088896341f)),
                                   _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC);
  __m256 f = _mm256_fnmadd_ps(k, _mm256_set1_ps(0.693359375f), x);
  f = _mm256_fnmadd_ps(k, _mm256_set1_ps(-2.12194440e-4f), f);
  __m256 p = _mm256_set1_ps(1.9875691500e-4f);
  p = _mm256_fmadd_ps(p, f, _mm256_set1_ps(1.3981999507e-3f));
  p = _mm256_fmadd_ps(p, f, _mm256_set1_ps(8.3334519073e-3f));
  p = _mm256_fmadd_ps(p, f, _mm256_set1_ps(4.1665795894e-2f));
  p = _mm256_fmadd_ps(p, f, _mm256_set1_ps(1.6666665459e-1f));
  p = _mm256_fmadd_ps(p, f, _mm256_set1_ps(5.0000001201e-1f));
  p = _mm256_fmadd_ps(_mm256_mul_ps(p, f), f, _mm256_add_ps(f, _mm256_set1_ps(1.0f)));
  const __m256i exponent =
      _mm256_slli_epi32(_mm256_add_epi32(_mm256_cvtps_epi32(k), _mm256_set1_epi32(127)), 23);
  return _mm256_mul_ps(p, _mm256_castsi256_ps(exponent));
}

// Mish of 8 lanes.
__attribute__((target("avx2,fma"))) inline __m256 mish8(__m256 v) {
  const __m256 two = _mm256_set1_ps(2.0f);
  const __m256 n = exp_clamped(v);
  const __m256 w = _mm256_mul_ps(n, _mm256_add_ps(n, two));
  const __m256 m = _mm256_div_ps(_mm256_mul_ps(v, w), _mm256_add_ps(w, two));
  return _mm256_blendv_ps(m, v, _mm256_cmp_ps(v, _mm256_set1_ps(20.0f), _CMP_GT_OQ));
}

// g dMish/dx of 8 lanes: (w + 4 x n (1 + n) / d) / d.
__attribute__((target("avx2,fma"))) inline __m256 mish_grad8(__m256 v, __m256 g) {
  const __m256 one = _mm256_set1_ps(1.0f), two = _mm256_set1_ps(2.0f);
  const __m256 n = exp_clamped(v);
  const __m256 w = _mm256_mul_ps(n, _mm256_add_ps(n, two));
  const __m256 r = _mm256_div_ps(one, _mm256_add_ps(w, two));  // 1 / d
  const __m256 x4n1n = _mm256_mul_ps(_mm256_mul_ps(_mm256_set1_ps(4.0f), v),
                                     _mm256_mul_ps(n, _mm256_add_ps(one, n)));
  const __m256 grad = _mm256_mul_ps(r, _mm256_fmadd_ps(x4n1n, r, w));
  return _mm256_mul_ps(
      g, _mm256_blendv_ps(grad, one, _mm256_cmp_ps(v, _mm256_set1_ps(20.0f), _CMP_GT_OQ)));
}

// The last count < 8 elements go through the same lanes (zero-padded), so every element's
// result is the same wherever it sits in the tensor.
__attribute__((target("avx2,fma"))) inline __m256 load_tail(const float* p, std::int64_t count) {
  float buffer[8] = {0, 0, 0, 0, 0, 0, 0, 0};
  for (std::int64_t i = 0; i < count; ++i) buffer[i] = p[i];
  return _mm256_loadu_ps(buffer);
}

__attribute__((target("avx2,fma"))) inline void store_tail(float* p, __m256 v, std::int64_t count) {
  float buffer[8];
  _mm256_storeu_ps(buffer, v);
  for (std::int64_t i = 0; i < count; ++i) p[i] = buffer[i];
}

__attribute__((target("avx2,fma"))) void mish_forward_avx2(const float* x, float* y,
                                                           std::int64_t begin, std::int64_t end) {
  std::int64_t i = begin;
  for (; i + 8 <= end; i += 8) _mm256_storeu_ps(y + i, mish8(_mm256_loadu_ps(x + i)));
  if (i < end) store_tail(y + i, mish8(load_tail(x + i, end - i)), end - i);
}

__attribute__((target("avx2,fma"))) void mish_backward_avx2(const float* x, const float* g,
                                                            float* out, std::int64_t begin,
                                                            std::int64_t end) {
  std::int64_t i = begin;
  for (; i + 8 <= end; i += 8) {
    _mm256_storeu_ps(out + i, mish_grad8(_mm256_loadu_ps(x + i), _mm256_loadu_ps(g + i)));
  }
  if (i < end) {
    store_tail(out + i, mish_grad8(load_tail(x + i, end - i), load_tail(g + i, end - i)), end - i);
  }
}
#endif

bool takes_fused_path(const torch::Tensor& x) {
  return fused_mish_available() && x.device().is_cpu() && x.scalar_type() == torch::kFloat32;
}

torch::Tensor mish_forward(const torch::Tensor& x_in) {
  const torch::Tensor x = x_in.contiguous();
  torch::Tensor y = torch::empty_like(x, at::MemoryFormat::Contiguous);
#ifdef HCP_MISH_X86
  const float* src = x.data_ptr<float>();
  float* dst = y.data_ptr<float>();
  at::parallel_for(0, x.numel(), kGrain, [&](std::int64_t begin, std::int64_t end) {
    mish_forward_avx2(src, dst, begin, end);
  });
#endif
  return y;
}

class MishFunction : public torch::autograd::Function<MishFunction> {
 public:
  static torch::Tensor forward(torch::autograd::AutogradContext* ctx, const torch::Tensor& x) {
    ctx->save_for_backward({x});
    return mish_forward(x);
  }

  static torch::autograd::tensor_list backward(torch::autograd::AutogradContext* ctx,
                                               torch::autograd::tensor_list grads) {
    const torch::Tensor x = ctx->get_saved_variables()[0].contiguous();
    const torch::Tensor g = grads[0].contiguous();
    torch::Tensor out = torch::empty_like(x, at::MemoryFormat::Contiguous);
#ifdef HCP_MISH_X86
    const float* xs = x.data_ptr<float>();
    const float* gs = g.data_ptr<float>();
    float* dst = out.data_ptr<float>();
    at::parallel_for(0, x.numel(), kGrain, [&](std::int64_t begin, std::int64_t end) {
      mish_backward_avx2(xs, gs, dst, begin, end);
    });
#endif
    return {out};
  }
};

}  // namespace

bool fused_mish_available() {
#ifdef HCP_MISH_X86
  return cpu_isa() != CpuIsa::none;
#else
  return false;
#endif
}

torch::Tensor mish(const torch::Tensor& x) {
  if (!takes_fused_path(x)) return torch::mish(x);
  if (torch::GradMode::is_enabled() && x.requires_grad()) return MishFunction::apply(x);
  return mish_forward(x);
}

torch::Tensor mish(const torch::Tensor& x, ConvImpl impl) {
  return impl == ConvImpl::aten ? torch::mish(x) : models::mish(x);
}

}  // namespace hcp::models
