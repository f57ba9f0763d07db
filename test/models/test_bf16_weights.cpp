// bfloat16 weights for inference (policy.unet.weights: bf16; conv_impl.h, bf16_weights.h,
// skinny_gemm.h): the rounding, the bf16 skinny kernels against a float64 product on the same
// rounded weights, the copy table's reuse and refresh, the paths conv1d takes, the UNet and the
// packed FiLM product close to fp32 where bf16 applies and identical where it does not, and the
// refusal under autograd (the settings key: test_conv1d_gemm.cpp).
#include <torch/torch.h>

#include <catch2/catch.hpp>
#include <cmath>
#include <cstring>
#include <limits>

#include "hcp/core/config.h"
#include "hcp/core/error.h"
#include "hcp/core/settings_io.h"
#include "hcp/models/bf16_weights.h"
#include "hcp/models/conditional_unet1d.h"
#include "hcp/models/conv1d_gemm.h"
#include "hcp/models/packed_linear.h"
#include "hcp/models/skinny_gemm.h"
#include "test/support/skip.h"

using hcp::models::ConvImpl;
using hcp::models::ConvPath;
using hcp::models::WeightPrecision;
namespace m = hcp::models;

namespace bf16_test {

std::uint16_t bf16_of(float x) {
  std::uint16_t h = 0;
  m::to_bfloat16(&x, &h, 1);
  return h;
}

std::uint32_t bits_of(float x) {
  std::uint32_t b;
  std::memcpy(&b, &x, sizeof b);
  return b;
}

// The float32 tensor every entry of which is `t` rounded to bfloat16.
torch::Tensor rounded(const torch::Tensor& t) {
  const torch::Tensor c = t.contiguous();
  torch::Tensor out = torch::empty_like(c);
  std::vector<std::uint16_t> h(static_cast<std::size_t>(c.numel()));
  m::to_bfloat16(c.data_ptr<float>(), h.data(), c.numel());
  for (std::int64_t i = 0; i < c.numel(); ++i) out.data_ptr<float>()[i] = m::from_bfloat16(h[i]);
  return out;
}

double max_rel_diff(const torch::Tensor& a, const torch::Tensor& b) {
  return ((a - b).abs().max() / b.abs().max().clamp_min(1e-12)).item<double>();
}

m::UnetSettings small_unet() {
  m::UnetSettings s;
  s.down_dims = {32, 64, 128};
  s.kernel_size = 5;
  s.n_groups = 8;
  s.diffusion_step_embed_dim = 16;
  return s;
}

}  // namespace bf16_test

TEST_CASE("to_bfloat16 rounds to nearest even and keeps infinities and NaNs", "[bf16]") {
  CHECK(bf16_test::bf16_of(1.0f) == 0x3f80);
  CHECK(m::from_bfloat16(0x3f80) == 1.0f);
  CHECK(bf16_test::bf16_of(1.0f + std::ldexp(1.0f, -8)) == 0x3f80);  // a tie: to the even 1.0
  CHECK(bf16_test::bf16_of(1.0f + 3 * std::ldexp(1.0f, -8)) ==
        0x3f82);  // a tie: to the even 1 + 2^-6
  CHECK(bf16_test::bf16_of(1.0f + 3 * std::ldexp(1.0f, -9)) == 0x3f81);  // above half: up
  CHECK(bf16_test::bf16_of(-2.5f) == 0xc020);
  CHECK(bf16_test::bf16_of(std::numeric_limits<float>::infinity()) == 0x7f80);
  CHECK(bf16_test::bf16_of(-std::numeric_limits<float>::infinity()) == 0xff80);
  CHECK(bf16_test::bf16_of(std::numeric_limits<float>::max()) == 0x7f80);  // past the largest bf16
  const std::uint16_t nan = bf16_test::bf16_of(std::numeric_limits<float>::quiet_NaN());
  CHECK(std::isnan(m::from_bfloat16(nan)));
  float signalling;
  const std::uint32_t snan_bits = 0x7f800001u;  // only a low payload bit: truncation gives inf
  std::memcpy(&signalling, &snan_bits, sizeof signalling);
  CHECK(std::isnan(m::from_bfloat16(bf16_test::bf16_of(signalling))));
  // Every bf16 value comes back exactly.
  for (const float x : {0.0f, -0.0f, 3.140625f, 1e-30f, -65280.0f}) {
    const float r = m::from_bfloat16(bf16_test::bf16_of(x));
    CHECK(bf16_test::bits_of(m::from_bfloat16(bf16_test::bf16_of(r))) == bf16_test::bits_of(r));
  }
  // The rounding error is at most 2^-8 relative (half a unit of the 7 stored mantissa bits).
  const torch::Tensor x = torch::randn({10000}) * 100;
  CHECK(((bf16_test::rounded(x) - x).abs() / x.abs()).max().item<double>() <=
        std::ldexp(1.0, -8) * 1.0001);
}

TEST_CASE("every bf16 skinny kernel equals a float64 product on the rounded weights", "[bf16]") {
  std::vector<m::SkinnyKernel> kernels{m::SkinnyKernel::none};  // the portable loop, everywhere
  if (m::skinny_gemm_kernel() == m::SkinnyKernel::avx512)
    kernels.push_back(m::SkinnyKernel::avx512);
  if (m::skinny_gemm_kernel() != m::SkinnyKernel::none) kernels.push_back(m::SkinnyKernel::avx2);
  torch::manual_seed(8);
  struct Case {
    std::int64_t M, N, K, row_begin, row_end;
  };
  // Tails of 32 / 16 / 8 in K, 1-3 rows after the 4-row tiles, 1 to 16 columns.
  for (const Case c : {Case{64, 4, 5120, 0, 64}, Case{67, 3, 45, 0, 67}, Case{30, 8, 160, 5, 30},
                       Case{13, 1, 7, 2, 11}, Case{9, 5, 333, 0, 9}, Case{8, 16, 17, 0, 8},
                       Case{11, 7, 31, 1, 10}, Case{4, 2, 1, 0, 4}, Case{6, 12, 1280, 0, 6}}) {
    const torch::Tensor A = torch::randn({c.M, c.K});
    std::vector<std::uint16_t> A16(static_cast<std::size_t>(c.M * c.K));
    m::to_bfloat16(A.data_ptr<float>(), A16.data(), A.numel());
    const torch::Tensor Bt = torch::randn({c.N, c.K});
    const torch::Tensor bias = torch::randn({c.M});
    const torch::Tensor ref =
        (torch::mm(bf16_test::rounded(A).to(torch::kDouble), Bt.to(torch::kDouble).t()) +
         bias.to(torch::kDouble).unsqueeze(1))
            .to(torch::kFloat);
    for (const m::SkinnyKernel kernel : kernels) {
      INFO("M " << c.M << " N " << c.N << " K " << c.K << " kernel " << static_cast<int>(kernel));
      torch::Tensor C = torch::full({c.M, c.N}, 12345.0f);
      m::skinny_gemm_bf16(A16.data(), Bt.data_ptr<float>(), bias.data_ptr<float>(),
                          C.data_ptr<float>(), c.M, c.N, c.K, c.row_begin, c.row_end, kernel);
      const auto rows = torch::indexing::Slice(c.row_begin, c.row_end);
      CHECK(bf16_test::max_rel_diff(C.index({rows}), ref.index({rows})) < 1e-5);
      CHECK((C.index({torch::indexing::Slice(0, c.row_begin)}) == 12345.0f).all().item<bool>());
      CHECK((C.index({torch::indexing::Slice(c.row_end, c.M)}) == 12345.0f).all().item<bool>());
    }
  }
}

TEST_CASE("bfloat16_copy is made once per weight and remade after an in-place update", "[bf16]") {
  torch::Tensor w = torch::randn({64, 40});
  const at::Tensor first = m::bfloat16_copy(w);
  CHECK(first.scalar_type() == torch::kBFloat16);
  CHECK(first.sizes() == w.sizes());
  CHECK(torch::equal(first.to(torch::kFloat), bf16_test::rounded(w)));
  CHECK(m::bfloat16_copy(w).data_ptr() == first.data_ptr());  // reused
  {
    torch::NoGradGuard no_grad;
    w.mul_(-3.0);  // an optimizer step, an EMA update or a checkpoint load
  }
  const at::Tensor second = m::bfloat16_copy(w);
  CHECK(torch::equal(second.to(torch::kFloat), bf16_test::rounded(w)));
  // The copies of freed weights leave the table when the next copy is made.
  const std::int64_t before = m::bfloat16_copies();
  for (int i = 0; i < 20; ++i) (void)m::bfloat16_copy(torch::randn({8, 8}));
  CHECK(m::bfloat16_copies() <= before + 1);
}

TEST_CASE("conv1d with bf16 weights: the skinny kernel on the rounded weights, else fp32's path",
          "[bf16][conv1d_gemm]") {
  torch::NoGradGuard no_grad;
  torch::manual_seed(9);
  const torch::Tensor w = torch::randn({256, 256, 5});  // 327,680 weights
  const torch::Tensor b = torch::randn({256});
  const bool skinny = m::skinny_gemm_available();
  for (const std::int64_t T : {4, 16, 64}) {  // 4 and 16 columns: bf16's kernel; 64: BLAS or aten
    INFO("T " << T);
    const torch::Tensor x = torch::randn({1, 256, T});
    const ConvPath path = m::conv1d_path(x, w, 1, 2, ConvImpl::automatic, WeightPrecision::bf16);
    const bool bf16 = skinny && T <= m::kSkinnyMaxColumnsBf16;
    CHECK(path ==
          (bf16 ? ConvPath::gemm_skinny_bf16 : m::conv1d_path(x, w, 1, 2, ConvImpl::automatic)));
    const torch::Tensor y = m::conv1d(x, w, b, 1, 2, ConvImpl::automatic, WeightPrecision::bf16);
    const torch::Tensor fp32 = m::conv1d(x, w, b, 1, 2, ConvImpl::automatic);
    if (bf16) {
      // The product of the rounded weights, and within their rounding of the fp32 result.
      CHECK(bf16_test::max_rel_diff(y, torch::conv1d(x, bf16_test::rounded(w), b, 1, 2)) < 1e-5);
      CHECK(bf16_test::max_rel_diff(y, fp32) > 0.0);
      CHECK(bf16_test::max_rel_diff(y, fp32) < 1e-2);
    } else {
      CHECK(torch::equal(y, fp32));
    }
  }
  // aten keeps aten's convolution; small layers keep auto's choice.
  const torch::Tensor x4 = torch::randn({1, 256, 4});
  CHECK(m::conv1d_path(x4, w, 1, 2, ConvImpl::aten, WeightPrecision::bf16) == ConvPath::aten);
  const torch::Tensor w_small = torch::randn({8, 8, 5});
  CHECK(m::conv1d_path(torch::randn({1, 8, 4}), w_small, 1, 2, ConvImpl::automatic,
                       WeightPrecision::bf16) == ConvPath::aten);
}

TEST_CASE("the UNet with bf16 weights: close to fp32 at batch 1, identical where no kernel streams",
          "[bf16][unet]") {
  if (!m::skinny_gemm_available()) {
    HCP_SKIP("this CPU has no AVX2: the skinny kernels, and with them bf16 weights, are not used");
  }
  torch::manual_seed(10);
  m::UnetSettings s = bf16_test::small_unet();
  m::ConditionalUnet1D unet(2, 8, s);
  unet->eval();
  torch::NoGradGuard no_grad;
  const torch::Tensor t = torch::full({1}, 7.0);
  for (const std::int64_t batch : {1, 64}) {
    INFO("batch " << batch);
    const torch::Tensor x = torch::randn({batch, 16, 2});
    const torch::Tensor cond = torch::randn({batch, 8});
    unet->set_weight_precision(WeightPrecision::fp32);
    const torch::Tensor fp32 = unet->forward(x, t, cond);
    unet->set_weight_precision(WeightPrecision::bf16);
    CHECK(unet->settings().weights == WeightPrecision::bf16);
    const torch::Tensor bf16 = unet->forward(x, t, cond);
    if (batch == 1) {
      CHECK(bf16_test::max_rel_diff(bf16, fp32) > 0.0);
      CHECK(bf16_test::max_rel_diff(bf16, fp32) < 2e-2);
    } else {
      CHECK(torch::equal(bf16, fp32));  // 64 x 16 columns: float32 kernels throughout
    }
  }
}

TEST_CASE("bf16 weights are for inference: a forward under autograd is refused", "[bf16][unet]") {
  m::UnetSettings s = bf16_test::small_unet();
  s.weights = WeightPrecision::bf16;
  m::ConditionalUnet1D unet(2, 8, s);
  const torch::Tensor x = torch::randn({2, 16, 2});
  CHECK_THROWS_AS(unet->forward(x, torch::full({2}, 3.0), torch::randn({2, 8})), hcp::ConfigError);
  CHECK_THROWS_WITH(unet->forward(x, torch::full({2}, 3.0), torch::randn({2, 8})),
                    Catch::Contains("policy.unet.weights: bf16 is for inference only"));
  // aten's kernels read fp32 weights only.
  s.conv_impl = ConvImpl::aten;
  CHECK_THROWS_WITH(m::ConditionalUnet1D(2, 8, s),
                    Catch::Contains("policy.unet.weights: bf16 needs conv_impl auto or gemm"));
}

TEST_CASE("PackedLinear with bf16 weights: the rounded product up to 8 rows, fp32's beyond",
          "[bf16][packed_linear]") {
  torch::manual_seed(11);
  torch::nn::Linear a(40, 24), b(40, 56);
  m::PackedLinear packed;
  packed.add(a);
  packed.add(b);
  packed.set_weights(WeightPrecision::bf16);
  torch::NoGradGuard no_grad;
  auto rounded_product = [&](const torch::Tensor& x) {
    return torch::cat({torch::addmm(a->bias, x, bf16_test::rounded(a->weight).t()),
                       torch::addmm(b->bias, x, bf16_test::rounded(b->weight).t())},
                      1);
  };
  for (const std::int64_t rows : {1, 3, 8, 9}) {
    INFO("rows " << rows);
    const torch::Tensor x = torch::randn({rows, 40});
    const torch::Tensor y = packed.forward(x);
    REQUIRE(y.sizes() == torch::IntArrayRef({rows, 80}));
    if (m::skinny_gemm_available() && rows <= m::kSkinnyMaxColumns) {
      CHECK(bf16_test::max_rel_diff(y, rounded_product(x)) < 1e-5);
    } else {
      CHECK(bf16_test::max_rel_diff(y, torch::cat({a->forward(x), b->forward(x)}, 1)) < 1e-6);
    }
  }
}
