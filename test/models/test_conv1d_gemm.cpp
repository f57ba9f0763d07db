// The GEMM convolutions (conv1d_gemm.h, skinny_gemm.h) and the packed FiLM encoders
// (packed_linear.h): equal to aten's conv1d and to separate Linears, in values and gradients;
// the auto rule's choices; checkpoints unchanged by conv_impl; the network bench's FLOP count.
#include <torch/torch.h>

#include <catch2/catch.hpp>

#include "hcp/bench/network_bench.h"
#include "hcp/core/config.h"
#include "hcp/core/error.h"
#include "hcp/core/settings_io.h"
#include "hcp/models/conditional_unet1d.h"
#include "hcp/models/conv1d_gemm.h"
#include "hcp/models/packed_linear.h"
#include "hcp/models/skinny_gemm.h"
#include "test/support/skip.h"

using hcp::models::ConvImpl;
using hcp::models::ConvPath;
namespace m = hcp::models;

namespace {

double max_rel_diff(const torch::Tensor& a, const torch::Tensor& b) {
  return ((a - b).abs().max() / b.abs().max().clamp_min(1e-12)).item<double>();
}

m::UnetSettings tiny_unet(ConvImpl impl) {
  m::UnetSettings s;
  s.down_dims = {16, 32, 64};
  s.kernel_size = 5;
  s.n_groups = 8;
  s.diffusion_step_embed_dim = 16;
  s.conv_impl = impl;
  return s;
}

}  // namespace

TEST_CASE("gemm conv1d equals aten's on every path and shape", "[conv1d_gemm]") {
  torch::NoGradGuard no_grad;
  torch::manual_seed(3);
  struct Case {
    std::int64_t batch, c_in, c_out, T, k, stride, padding;
  };
  for (const Case c : {Case{1, 64, 96, 4, 5, 1, 2}, Case{1, 33, 17, 8, 5, 1, 2}, Case{2, 40, 24, 4, 3, 1, 1},
                       Case{3, 20, 12, 7, 1, 1, 0}, Case{1, 48, 48, 8, 3, 2, 1}, Case{8, 32, 16, 16, 5, 1, 2},
                       Case{5, 7, 9, 6, 3, 2, 1}}) {
    const torch::Tensor x = torch::randn({c.batch, c.c_in, c.T});
    const torch::Tensor w = torch::randn({c.c_out, c.c_in, c.k});
    const torch::Tensor b = torch::randn({c.c_out});
    const torch::Tensor ref = torch::conv1d(x, w, b, c.stride, c.padding);
    for (const ConvImpl impl : {ConvImpl::gemm, ConvImpl::automatic, ConvImpl::aten}) {
      const torch::Tensor y = m::conv1d(x, w, b, c.stride, c.padding, impl);
      INFO("B " << c.batch << " C_in " << c.c_in << " C_out " << c.c_out << " T " << c.T << " k " << c.k
                << " stride " << c.stride << " impl " << hcp::enum_name(impl));
      REQUIRE(y.sizes() == ref.sizes());
      CHECK(y.is_contiguous());
      CHECK(max_rel_diff(y, ref) < 1e-5);
    }
    // Without a bias, too.
    CHECK(max_rel_diff(m::conv1d(x, w, {}, c.stride, c.padding, ConvImpl::gemm),
                       torch::conv1d(x, w, {}, c.stride, c.padding)) < 1e-5);
  }
}

TEST_CASE("every skinny kernel this CPU runs equals a float64 product, tails included",
          "[conv1d_gemm]") {
  std::vector<m::SkinnyKernel> kernels;
  if (m::skinny_gemm_kernel() == m::SkinnyKernel::avx512)
    kernels.push_back(m::SkinnyKernel::avx512);
  if (m::skinny_gemm_kernel() != m::SkinnyKernel::none) kernels.push_back(m::SkinnyKernel::avx2);
  if (kernels.empty()) {
    HCP_SKIP("this CPU has no AVX2: the skinny kernels are not used here");
  }
  torch::manual_seed(6);
  struct Case {
    std::int64_t M, N, K, row_begin, row_end;
  };
  // Row ranges that leave 1-3 rows after the 4-row tiles; K with and without a tail of 16 / 8;
  // every column count from 1 to 8 (a short last group of four).
  for (const Case c : {Case{64, 4, 5120, 0, 64}, Case{67, 3, 45, 0, 67}, Case{30, 8, 160, 5, 30},
                       Case{13, 1, 7, 2, 11}, Case{9, 5, 333, 0, 9}, Case{8, 6, 16, 0, 8},
                       Case{11, 7, 24, 1, 10}, Case{4, 2, 1, 0, 4}}) {
    const torch::Tensor A = torch::randn({c.M, c.K});
    const torch::Tensor Bt = torch::randn({c.N, c.K});
    const torch::Tensor bias = torch::randn({c.M});
    const torch::Tensor ref = (torch::mm(A.to(torch::kDouble), Bt.to(torch::kDouble).t()) +
                               bias.to(torch::kDouble).unsqueeze(1))
                                  .to(torch::kFloat);
    for (const m::SkinnyKernel kernel : kernels) {
      INFO("M " << c.M << " N " << c.N << " K " << c.K << " rows " << c.row_begin << ".."
                << c.row_end << " kernel " << static_cast<int>(kernel));
      torch::Tensor C = torch::full({c.M, c.N}, 12345.0f);
      m::skinny_gemm(A.data_ptr<float>(), Bt.data_ptr<float>(), bias.data_ptr<float>(),
                     C.data_ptr<float>(), c.M, c.N, c.K, c.row_begin, c.row_end, kernel);
      const auto rows = torch::indexing::Slice(c.row_begin, c.row_end);
      CHECK(max_rel_diff(C.index({rows}), ref.index({rows})) < 1e-5);
      // Rows outside the range are not written.
      CHECK((C.index({torch::indexing::Slice(0, c.row_begin)}) == 12345.0f).all().item<bool>());
      CHECK((C.index({torch::indexing::Slice(c.row_end, c.M)}) == 12345.0f).all().item<bool>());
    }
  }
}

TEST_CASE("conv1d_path: skinny only without autograd and at <= 8 columns, auto's rule", "[conv1d_gemm]") {
  const torch::Tensor w_big = torch::randn({256, 256, 5});  // 327,680 weights
  const torch::Tensor w_small = torch::randn({8, 8, 5});
  const torch::Tensor x4 = torch::randn({1, 256, 4});
  const torch::Tensor x16 = torch::randn({1, 256, 16});
  const bool skinny = m::skinny_gemm_available();
  {
    torch::NoGradGuard no_grad;
    CHECK(m::conv1d_path(x4, w_big, 1, 2, ConvImpl::aten) == ConvPath::aten);
    CHECK(m::conv1d_path(x4, w_big, 1, 2, ConvImpl::gemm) == (skinny ? ConvPath::gemm_skinny : ConvPath::gemm_blas));
    CHECK(m::conv1d_path(x4, w_big, 1, 2, ConvImpl::automatic) == (skinny ? ConvPath::gemm_skinny : ConvPath::aten));
    CHECK(m::conv1d_path(x16, w_big, 1, 2, ConvImpl::gemm) == ConvPath::gemm_blas);  // 16 columns
    CHECK(m::conv1d_path(x16, w_big, 1, 2, ConvImpl::automatic) == ConvPath::aten);
    CHECK(m::conv1d_path(torch::randn({1, 8, 4}), w_small, 1, 2, ConvImpl::automatic) == ConvPath::aten);
    const torch::Tensor pointwise = torch::randn({1024, 1024, 1});
    CHECK(m::conv1d_path(torch::randn({8, 1024, 4}), pointwise, 1, 0, ConvImpl::automatic) == ConvPath::gemm_blas);
    // Off the CPU (a meta tensor stands in for a CUDA one) auto is aten's convolution; gemm stays
    // the BLAS path through aten's ops.
    const auto meta = torch::TensorOptions().device(torch::kMeta);
    CHECK(m::conv1d_path(torch::empty({8, 1024, 4}, meta), torch::empty({1024, 1024, 1}, meta), 1,
                         0, ConvImpl::automatic) == ConvPath::aten);
    CHECK(m::conv1d_path(torch::empty({1, 256, 4}, meta), torch::empty({256, 256, 5}, meta), 1, 2,
                         ConvImpl::gemm) == ConvPath::gemm_blas);
  }
  const torch::Tensor w_grad = w_big.clone().requires_grad_(true);
  CHECK(m::conv1d_path(x4, w_grad, 1, 2, ConvImpl::gemm) == ConvPath::gemm_blas);
  CHECK(m::conv1d_path(x4, w_grad, 1, 2, ConvImpl::automatic) == ConvPath::aten);
}

TEST_CASE("gemm conv1d's gradients equal aten's", "[conv1d_gemm]") {
  torch::manual_seed(4);
  for (const std::int64_t stride : {1, 2}) {
    const torch::Tensor x0 = torch::randn({4, 12, 8});
    const torch::Tensor w0 = torch::randn({10, 12, 3});
    const torch::Tensor b0 = torch::randn({10});
    const torch::Tensor g = torch::randn_like(torch::conv1d(x0, w0, b0, stride, 1));
    std::vector<torch::Tensor> grads[2];
    for (int run = 0; run < 2; ++run) {
      torch::Tensor x = x0.clone().requires_grad_(true), w = w0.clone().requires_grad_(true),
                    b = b0.clone().requires_grad_(true);
      const torch::Tensor y = run == 0 ? torch::conv1d(x, w, b, stride, 1)
                                       : m::conv1d(x, w, b, stride, 1, ConvImpl::gemm);
      (y * g).sum().backward();
      grads[run] = {x.grad(), w.grad(), b.grad()};
    }
    for (int i = 0; i < 3; ++i) CHECK(max_rel_diff(grads[1][i], grads[0][i]) < 1e-5);
  }
}

TEST_CASE("the UNet gives aten's outputs and gradients under every conv_impl", "[conv1d_gemm][unet]") {
  std::vector<m::ConditionalUnet1D> nets;
  for (const ConvImpl impl : {ConvImpl::aten, ConvImpl::gemm, ConvImpl::automatic}) {
    torch::manual_seed(11);  // equal initial weights: conv_impl draws nothing
    nets.emplace_back(2, 6, tiny_unet(impl));
  }
  // Checkpoint compatibility: the same parameter names, shapes and values.
  const auto ref_params = nets[0]->named_parameters();
  for (std::size_t i = 1; i < nets.size(); ++i) {
    const auto params = nets[i]->named_parameters();
    REQUIRE(params.size() == ref_params.size());
    for (const auto& p : ref_params) {
      REQUIRE(params.contains(p.key()));
      CHECK(torch::equal(params[p.key()], p.value()));
    }
  }
  torch::manual_seed(12);
  for (const std::int64_t batch : {1, 3}) {
    const torch::Tensor x = torch::randn({batch, 16, 2});
    const torch::Tensor t = torch::tensor(std::vector<float>(batch, 17.0f));
    const torch::Tensor cond = torch::randn({batch, 6});
    torch::NoGradGuard no_grad;
    const torch::Tensor ref = nets[0]->forward(x, t, cond);
    for (std::size_t i = 1; i < nets.size(); ++i) CHECK(max_rel_diff(nets[i]->forward(x, t, cond), ref) < 1e-5);
  }
  const torch::Tensor x = torch::randn({4, 16, 2});
  const torch::Tensor t = torch::randint(0, 100, {4});
  const torch::Tensor cond = torch::randn({4, 6});
  std::vector<torch::Tensor> ref_grads;
  for (std::size_t i = 0; i < nets.size(); ++i) {
    nets[i]->zero_grad();
    nets[i]->forward(x, t, cond).square().mean().backward();
    std::size_t j = 0;
    for (const auto& p : nets[i]->parameters()) {
      if (i == 0) {
        ref_grads.push_back(p.grad().clone());
      } else {
        INFO("parameter " << j);
        CHECK(max_rel_diff(p.grad(), ref_grads[j]) < 1e-4);
      }
      ++j;
    }
  }
}

TEST_CASE("PackedLinear equals separate Linears and repacks after in-place updates", "[packed_linear]") {
  torch::manual_seed(5);
  torch::nn::Linear a(6, 4), b(6, 10);
  m::PackedLinear packed;
  packed.add(a);
  packed.add(b);
  CHECK(packed.offset(1) == 4);
  auto expected = [&](const torch::Tensor& x) { return torch::cat({a->forward(x), b->forward(x)}, 1); };
  for (const std::int64_t batch : {1, 5}) {
    const torch::Tensor x = torch::randn({batch, 6});
    torch::NoGradGuard no_grad;
    CHECK(max_rel_diff(packed.forward(x), expected(x)) < 1e-6);
  }
  const torch::Tensor x = torch::randn({1, 6});
  {
    torch::NoGradGuard no_grad;
    (void)packed.forward(x);
    b->weight.mul_(-2.0);  // as an optimizer step, an EMA update or a checkpoint load does
    a->bias.add_(1.0);
    CHECK(max_rel_diff(packed.forward(x), expected(x)) < 1e-6);
  }
  // Under autograd the gradient reaches every layer.
  const torch::Tensor xg = torch::randn({3, 6});
  packed.forward(xg).sum().backward();
  REQUIRE(a->weight.grad().defined());
  REQUIRE(b->weight.grad().defined());
  CHECK(torch::allclose(a->bias.grad(), torch::full({4}, 3.0f)));
  CHECK(torch::allclose(b->weight.grad(), xg.sum(0).expand({10, 6})));
}

TEST_CASE("policy.unet.conv_impl and .weights parse their names and refuse others",
          "[conv1d_gemm][bf16][settings]") {
  auto parse = [](const std::string& section) {
    const hcp::Config config = hcp::load_config_text("unet: {" + section + "}\n", "test.yaml");
    m::UnetSettings s;
    hcp::SettingsReader reader(config);
    reader.section("unet", s);
    reader.finish();
    return s;
  };
  CHECK(parse("conv_impl: auto").conv_impl == ConvImpl::automatic);
  CHECK(parse("conv_impl: aten").conv_impl == ConvImpl::aten);
  CHECK(parse("conv_impl: gemm").conv_impl == ConvImpl::gemm);
  CHECK(m::UnetSettings{}.conv_impl == ConvImpl::automatic);
  CHECK_THROWS_WITH(parse("conv_impl: fast"),
                    Catch::Contains("unet.conv_impl") && Catch::Contains("one of auto, aten, gemm"));
  CHECK(parse("weights: fp32").weights == m::WeightPrecision::fp32);
  CHECK(parse("weights: bf16").weights == m::WeightPrecision::bf16);
  CHECK(m::UnetSettings{}.weights == m::WeightPrecision::fp32);
  CHECK_THROWS_WITH(parse("weights: int8"),
                    Catch::Contains("unet.weights") && Catch::Contains("fp32, bf16"));
}

TEST_CASE("unet_forward_flops counts every convolution and linear", "[bench]") {
  // down_dims [8, 16], k 3, step embedding 4, input 2, no global cond, horizon 4, batch 1,
  // counted by hand: step encoder 256; level 0 (T 4) 2176 + 3200, downsample 768; level 1 (T 2)
  // 5376 + 6400; mid 12800; up (T 2) 4992 + 1664, upsample 1024; final (T 4) 1536 + 128.
  m::UnetSettings s;
  s.down_dims = {8, 16};
  s.kernel_size = 3;
  s.n_groups = 4;
  s.diffusion_step_embed_dim = 4;
  CHECK(hcp::bench::unet_forward_flops(s, 2, 0, 4, 1) == Approx(40320.0));
  CHECK(hcp::bench::unet_forward_flops(s, 2, 0, 4, 3) == Approx(3 * 40320.0));
}
