// conv_impl auto's rule (conv_rule.h) shape by shape and per instruction set, the UNet's layer list
// it is applied to (unet_layers.h), and the CPU instruction set hcp's kernels take (cpu_isa.h).
#include <torch/torch.h>

#include <algorithm>
#include <catch2/catch.hpp>
#include <map>
#include <tuple>

#include "hcp/models/conditional_unet1d.h"
#include "hcp/models/conv1d_gemm.h"
#include "hcp/models/conv_rule.h"
#include "hcp/models/cpu_isa.h"
#include "hcp/models/skinny_gemm.h"
#include "hcp/models/unet_layers.h"

namespace conv_rule_test {

namespace m = hcp::models;
using m::ConvPath;
using m::CpuIsa;

// A conv1d call: batch, C_in -> C_out, kernel k at length T (stride 1, padding k / 2).
m::ConvShape shape(std::int64_t batch, std::int64_t c_in, std::int64_t c_out, std::int64_t k,
                   std::int64_t T, std::int64_t stride = 1) {
  return {batch, c_in, c_out, k, stride, k == 1 ? 0 : (stride == 2 ? 1 : k / 2), T};
}

TEST_CASE("auto under autograd: BLAS on DP's large layers, aten's convolution elsewhere",
          "[conv_rule]") {
  for (const CpuIsa isa : {CpuIsa::avx512, CpuIsa::avx2, CpuIsa::none}) {
    INFO(m::cpu_isa_name(isa));
    // DP's 1024-channel level at T = 4 (measured 2.8-3.5 x faster through BLAS).
    CHECK(m::auto_conv_path(shape(64, 1024, 1024, 5, 4), true, false, isa) == ConvPath::gemm_blas);
    CHECK(m::auto_conv_path(shape(64, 2048, 512, 5, 4), true, false, isa) == ConvPath::gemm_blas);
    CHECK(m::auto_conv_path(shape(64, 512, 1024, 1, 4), true, false, isa) == ConvPath::gemm_blas);
    CHECK(m::auto_conv_path(shape(64, 512, 512, 3, 8, 2), true, false, isa) == ConvPath::gemm_blas);
    // Small layers at T >= 8 stay aten's on every CPU.
    CHECK(m::auto_conv_path(shape(64, 64, 64, 5, 8), true, false, isa) == ConvPath::aten);
    CHECK(m::auto_conv_path(shape(64, 256, 64, 5, 8), true, false, isa) == ConvPath::aten);
    // Autograd never takes the skinny kernel, whatever the caller says of the tensors.
    CHECK(m::auto_conv_path(shape(1, 1024, 1024, 5, 4), true, true, isa) == ConvPath::gemm_blas);
  }
  // AVX-512: oneDNN keeps the 256-channel level, the 1024 -> 256 layer at T = 8 and the small
  // UNets' T = 4 layers. AVX2: BLAS takes them.
  for (const auto& s : {shape(64, 256, 256, 5, 16), shape(256, 1024, 256, 5, 8),
                        shape(64, 128, 128, 5, 4), shape(64, 2, 32, 5, 16)}) {
    INFO(s.c_in << " -> " << s.c_out << " at T " << s.length);
    CHECK(m::auto_conv_path(s, true, false, CpuIsa::avx512) == ConvPath::aten);
    CHECK(m::auto_conv_path(s, true, false, CpuIsa::avx2) == ConvPath::gemm_blas);
  }
}

TEST_CASE("auto for inference: skinny at <= 8 columns, BLAS on large and small layers",
          "[conv_rule]") {
  const CpuIsa isa = CpuIsa::avx512;
  CHECK(m::auto_conv_path(shape(1, 1024, 1024, 5, 4), false, true, isa) == ConvPath::gemm_skinny);
  CHECK(m::auto_conv_path(shape(1, 32, 64, 5, 8), false, true, isa) == ConvPath::gemm_skinny);
  // The first layers (2 action channels: depth 2-10) and tiny weights keep aten's direct loop.
  CHECK(m::auto_conv_path(shape(1, 2, 32, 5, 16), false, true, isa) == ConvPath::aten);
  CHECK(m::auto_conv_path(shape(1, 8, 8, 5, 4), false, true, isa) == ConvPath::aten);
  // Without a skinny kernel (no AVX2, or tensors it cannot take): BLAS on the large layers.
  CHECK(m::auto_conv_path(shape(1, 1024, 1024, 5, 4), false, true, CpuIsa::none) ==
        ConvPath::gemm_blas);
  CHECK(m::auto_conv_path(shape(1, 1024, 1024, 5, 4), false, false, isa) == ConvPath::gemm_blas);
  // Batch 8: BLAS for the large layers up to 32 columns and for the small layers (the quickstart
  // UNet's, <= 2^17 weights at 32-128 columns); aten's for the mid-sized ones.
  CHECK(m::auto_conv_path(shape(8, 1024, 1024, 5, 4), false, true, isa) == ConvPath::gemm_blas);
  CHECK(m::auto_conv_path(shape(8, 64, 64, 5, 8), false, true, isa) == ConvPath::gemm_blas);
  CHECK(m::auto_conv_path(shape(8, 128, 128, 5, 16), false, true, isa) == ConvPath::gemm_blas);
  CHECK(m::auto_conv_path(shape(16, 128, 128, 5, 16), false, true, isa) == ConvPath::aten);
  CHECK(m::auto_conv_path(shape(8, 256, 256, 5, 16), false, true, isa) == ConvPath::aten);
  CHECK(m::auto_conv_path(shape(8, 1024, 1024, 1, 4), false, true, isa) == ConvPath::gemm_blas);
  // Batch 1 at 16 columns: the small layers stay aten's.
  CHECK(m::auto_conv_path(shape(1, 64, 64, 5, 16), false, true, isa) == ConvPath::aten);
  // AVX2: BLAS also at T_out <= 4 and on strided layers; the skinny kernel still comes first.
  for (const CpuIsa other : {CpuIsa::avx2, CpuIsa::none}) {
    CHECK(m::auto_conv_path(shape(8, 128, 256, 5, 4), false, true, other) == ConvPath::gemm_blas);
    CHECK(m::auto_conv_path(shape(8, 256, 256, 3, 16, 2), false, true, other) ==
          ConvPath::gemm_blas);
    CHECK(m::auto_conv_path(shape(8, 256, 256, 5, 16), false, true, other) == ConvPath::aten);
  }
  CHECK(m::auto_conv_path(shape(8, 128, 256, 5, 4), false, true, isa) == ConvPath::aten);
  CHECK(m::auto_conv_path(shape(1, 128, 256, 5, 4), false, true, CpuIsa::avx2) ==
        ConvPath::gemm_skinny);
}

TEST_CASE("conv1d_path applies auto's rule to tensors on this CPU", "[conv_rule][conv1d_gemm]") {
  const CpuIsa isa = m::cpu_isa();
  const bool skinny = m::skinny_gemm_available();
  for (const auto& [c_in, c_out, k, T] : {std::tuple<int, int, int, int>{2, 32, 5, 16},
                                          {32, 64, 5, 8},
                                          {256, 256, 5, 16},
                                          {512, 1024, 5, 4}}) {
    for (const std::int64_t batch : {1, 8}) {
      for (const bool grad : {false, true}) {
        INFO(c_in << " -> " << c_out << " k " << k << " T " << T << " batch " << batch
                  << (grad ? " training" : " inference"));
        const torch::Tensor x = torch::randn({batch, c_in, T});
        const torch::Tensor w = torch::randn({c_out, c_in, k}).requires_grad_(grad);
        const m::ConvShape s = shape(batch, c_in, c_out, k, T);
        const ConvPath want = m::auto_conv_path(s, grad, skinny && !grad && s.columns() <= 8, isa);
        CHECK(m::conv1d_path(x, w, 1, k / 2, m::ConvImpl::automatic) == want);
      }
    }
  }
}

TEST_CASE("unet_conv_layers lists every convolution weight of the UNet", "[conv_rule]") {
  m::UnetSettings s;
  s.down_dims = {32, 64, 128};
  const m::ConditionalUnet1D unet(2, 8, s);
  // The multiset of 3-d weight shapes ([C_out, C_in, k]; a transposed convolution's is
  // [C_in, C_out, k]) equals the layer list's.
  std::map<std::vector<std::int64_t>, int> from_module, from_list;
  for (const auto& p : unet->named_parameters()) {
    if (p.value().dim() == 3) ++from_module[p.value().sizes().vec()];
  }
  const auto layers = m::unet_conv_layers(s, 2, 16);
  for (const auto& l : layers) ++from_list[{l.c_out, l.c_in, l.kernel}];
  CHECK(from_module == from_list);
  // Lengths: 16 at the top, halved by each downsample, doubled by each upsample, 16 at the end.
  CHECK(layers.front().length == 16);
  CHECK(std::find_if(layers.begin(), layers.end(), [](const auto& l) {
          return l.where == "mid0.conv0";
        })->length == 4);
  CHECK(layers.back().where == "final.proj");
  CHECK(layers.back().length == 16);
  CHECK(m::unet_conv_shapes(s, 2, 16, 8).size() ==
        static_cast<std::size_t>(std::count_if(layers.begin(), layers.end(),
                                               [](const auto& l) { return !l.aten_only; })));
}

TEST_CASE("the kernels line of a run's log counts auto's choices", "[conv_rule]") {
  m::UnetSettings s;  // DP's [256, 512, 1024]
  const std::string training = m::describe_unet_kernels(s, 2, 16, 64, true);
  CHECK_THAT(training, Catch::StartsWith("conv_impl auto, training at batch 64 on "));
  const std::size_t n = m::unet_conv_shapes(s, 2, 16, 64).size();
  CHECK_THAT(training, Catch::Contains(" BLAS, ") &&
                           Catch::Contains(" aten of " + std::to_string(n) + " convolutions"));
  // DP's UNet under autograd on AVX-512: the 1024-channel level, the 2048 -> 512 layers and the
  // 512-channel downsample take BLAS.
  CHECK(m::describe_auto_kernels(m::unet_conv_shapes(s, 2, 16, 64), true, CpuIsa::avx512) ==
        "training at batch 64 on avx512: 12 BLAS, 20 aten of 32 convolutions");
  CHECK(m::describe_auto_kernels(m::unet_conv_shapes(s, 2, 16, 1), false, CpuIsa::avx512) ==
        "inference at batch 1 on avx512: 26 skinny, 6 aten of 32 convolutions");
  s.conv_impl = m::ConvImpl::aten;
  CHECK_THAT(m::describe_unet_kernels(s, 2, 16, 1, false), Catch::StartsWith("conv_impl aten"));
}

TEST_CASE("cpu_isa names", "[conv_rule]") {
  CHECK(std::string(m::cpu_isa_name(CpuIsa::avx512)) == "avx512");
  CHECK(std::string(m::cpu_isa_name(CpuIsa::avx2)) == "avx2");
  CHECK(std::string(m::cpu_isa_name(CpuIsa::none)) == "none");
  // The skinny kernel follows the instruction set.
  CHECK(m::skinny_gemm_available() == (m::cpu_isa() != CpuIsa::none));
}

}  // namespace conv_rule_test
