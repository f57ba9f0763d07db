// ConditionalUnet1D: DP's exact parameter counts, shapes, timestep / conditioning dependence,
// FiLM vs bias-only conditioning, the sinusoidal embedding, and per-child parameter tables.
#include <torch/torch.h>

#include <catch2/catch.hpp>
#include <cmath>

#include "hcp/core/error.h"
#include "hcp/models/conditional_unet1d.h"
#include "hcp/models/parameter_count.h"
#include "hcp/models/parameter_table.h"

using namespace hcp::models;

namespace {

UnetSettings small_settings() {
  UnetSettings s;
  s.down_dims = {64, 128, 256};
  s.diffusion_step_embed_dim = 32;
  return s;
}

}  // namespace

TEST_CASE("the low-dim Push-T UNet has DP's 65,783,298 parameters", "[unet]") {
  // input 2, global cond 40 (To = 2 x 20 keypoint features), step embed 256, [256, 512, 1024].
  const UnetSettings s;  // the defaults are this configuration
  ConditionalUnet1D unet(2, 40, s);
  CHECK(count_parameters(*unet) == 65783298);

  const auto rows = count_parameters_by_child(*unet);
  REQUIRE(rows.size() == 6);
  CHECK(rows[0].component == "diffusion_step_encoder");
  // Linear(256, 1024) + Linear(1024, 256)
  CHECK(rows[0].parameters == 256 * 1024 + 1024 + 1024 * 256 + 256);
  CHECK(rows[1].component == "down_modules");
  CHECK(rows[2].component == "mid_modules");
  CHECK(rows[3].component == "up_modules");
  CHECK(rows[4].component == "final_conv");
  // final: Conv1dBlock(256 -> 256, k 5) with GroupNorm, then Conv1d(256 -> 2, 1)
  CHECK(rows[4].parameters == (256 * 256 * 5 + 256) + 2 * 256 + (2 * 256 + 2));
  CHECK(rows[5].component == "total");
  CHECK(rows[5].parameters == 65783298);
  int64_t sum = 0;
  for (size_t i = 0; i + 1 < rows.size(); ++i) sum += rows[i].parameters;
  CHECK(sum == 65783298);
  const std::string table = hcp::models::format_parameter_table(rows);
  CHECK_THAT(table, Catch::Contains("65,783,298"));
  CHECK_THAT(table, Catch::StartsWith("component"));

  // Deeper rows still sum to the total.
  const auto deep = count_parameters_by_child(*unet, 2);
  CHECK(deep.size() > rows.size());
  CHECK(deep.back().parameters == 65783298);
  int64_t deep_sum = 0;
  for (size_t i = 0; i + 1 < deep.size(); ++i) deep_sum += deep[i].parameters;
  CHECK(deep_sum == 65783298);
  CHECK(deep[0].component == "diffusion_step_encoder.1");  // .0 (embedding) and .2 (Mish): none
  CHECK(deep[1].component == "diffusion_step_encoder.3");
  CHECK(deep[2].component == "down_modules.0");
}

TEST_CASE("the image Push-T UNet has DP's 251,511,938 parameters", "[unet]") {
  UnetSettings s;
  s.down_dims = {512, 1024, 2048};
  s.diffusion_step_embed_dim = 128;
  ConditionalUnet1D unet(2, 132, s);  // ~1 GB of float32; constructed once, no forward pass
  CHECK(count_parameters(*unet) == 251511938);
}

TEST_CASE("parameter names follow DP's state dict", "[unet]") {
  ConditionalUnet1D unet(2, 10, small_settings());
  const auto params = unet->named_parameters();
  REQUIRE(params.find("down_modules.0.0.blocks.0.block.0.weight") != nullptr);
  CHECK(params["down_modules.0.0.blocks.0.block.0.weight"].sizes() ==
        torch::IntArrayRef({64, 2, 5}));
  CHECK(params.find("down_modules.0.0.residual_conv.weight") != nullptr);  // 2 -> 64
  CHECK(params.find("down_modules.0.1.residual_conv.weight") == nullptr);  // 64 -> 64: identity
  CHECK(params.find("down_modules.0.2.conv.weight") != nullptr);           // Downsample1d
  CHECK(params.find("down_modules.2.2.conv.weight") == nullptr);           // none on the last
  CHECK(params["down_modules.0.0.cond_encoder.1.weight"].sizes() ==
        torch::IntArrayRef({128, 32 + 10}));                               // FiLM: 2C x cond
  CHECK(params.find("mid_modules.1.blocks.1.block.1.weight") != nullptr);  // GroupNorm
  CHECK(params["up_modules.0.0.blocks.0.block.0.weight"].sizes() ==
        torch::IntArrayRef({128, 512, 5}));                     // cat(x, skip)
  CHECK(params.find("up_modules.1.2.conv.weight") != nullptr);  // every up samples
  CHECK(params["final_conv.1.weight"].sizes() == torch::IntArrayRef({2, 64, 1}));
  CHECK(params.find("diffusion_step_encoder.3.weight") != nullptr);
}

TEST_CASE("forward keeps [B, T, Da] for horizons 16 and 8, integer and real timesteps", "[unet]") {
  torch::manual_seed(0);
  ConditionalUnet1D unet(2, 10, small_settings());
  unet->eval();
  torch::NoGradGuard no_grad;
  const auto cond = torch::randn({3, 10});

  const auto x16 = torch::randn({3, 16, 2});
  const auto out16 = unet->forward(x16, torch::tensor({1, 50, 99}, torch::kLong), cond);
  CHECK(out16.sizes() == torch::IntArrayRef({3, 16, 2}));
  CHECK(out16.scalar_type() == torch::kFloat32);
  CHECK(torch::isfinite(out16).all().item<bool>());

  const auto x8 = torch::randn({3, 8, 2});
  const auto out8 = unet->forward(x8, torch::tensor(12.37), cond);  // 0-d, non-integer
  CHECK(out8.sizes() == torch::IntArrayRef({3, 8, 2}));

  // A 0-d timestep is the same as that value repeated over the batch; int64 and float agree.
  const auto a = unet->forward(x16, torch::tensor(7, torch::kLong), cond);
  const auto b = unet->forward(x16, torch::full({3}, 7.0), cond);
  CHECK(torch::allclose(a, b));

  // A horizon the U-Net cannot halve twice is rejected.
  CHECK_THROWS_AS(unet->forward(torch::randn({3, 10, 2}), torch::tensor(1.0), cond), hcp::Error);
  // Wrong conditioning width.
  CHECK_THROWS_AS(unet->forward(x16, torch::tensor(1.0), torch::randn({3, 9})), hcp::Error);
}

TEST_CASE("the output depends on the timestep and on the conditioning", "[unet]") {
  torch::manual_seed(1);
  ConditionalUnet1D unet(2, 10, small_settings());
  torch::NoGradGuard no_grad;
  const auto x = torch::randn({3, 16, 2});
  const auto cond = torch::randn({3, 10});
  const auto base = unet->forward(x, torch::full({3}, 10.0), cond);
  const auto other_t = unet->forward(x, torch::full({3}, 10.5), cond);
  const auto other_c = unet->forward(x, torch::full({3}, 10.0), cond + 0.1);
  CHECK((base - other_t).abs().max().item<float>() > 1e-5);
  CHECK((base - other_c).abs().max().item<float>() > 1e-5);
  // Per sample: changing only sample 1's conditioning leaves samples 0 and 2 alone.
  auto cond1 = cond.clone();
  cond1[1] += 1.0;
  const auto per = unet->forward(x, torch::full({3}, 10.0), cond1);
  CHECK(torch::allclose(per[0], base[0], 1e-5, 1e-6));
  CHECK(torch::allclose(per[2], base[2], 1e-5, 1e-6));
  CHECK_FALSE(torch::allclose(per[1], base[1], 1e-5, 1e-6));
}

TEST_CASE("a UNet without global conditioning takes an undefined tensor", "[unet]") {
  ConditionalUnet1D unet(3, 0, small_settings());
  torch::NoGradGuard no_grad;
  const auto out = unet->forward(torch::randn({2, 16, 3}), torch::tensor(3.0), torch::Tensor());
  CHECK(out.sizes() == torch::IntArrayRef({2, 16, 3}));
}

TEST_CASE("FiLM scale adds C * (cond_dim + 1) parameters per residual block", "[unet]") {
  UnetSettings film = small_settings();
  UnetSettings bias_only = small_settings();
  bias_only.cond_predict_scale = false;
  ConditionalUnet1D a(2, 10, film), b(2, 10, bias_only);
  // Output channels C of the residual blocks, two per level:
  //   down 64, 128, 256; mid 256; up 128, 64  -> sum C = 2 * (64 + 128 + 256 + 256 + 128 + 64)
  // Each cond_encoder Linear(cond_dim, 2C) instead of Linear(cond_dim, C) adds C * cond_dim
  // weights and C biases; cond_dim = step embed 32 + global cond 10.
  const int64_t sum_c = 2 * (64 + 128 + 256 + 256 + 128 + 64);
  CHECK(count_parameters(*a) - count_parameters(*b) == sum_c * (32 + 10 + 1));
  torch::NoGradGuard no_grad;
  CHECK(b->forward(torch::randn({1, 16, 2}), torch::tensor(1.0), torch::randn({1, 10})).sizes() ==
        torch::IntArrayRef({1, 16, 2}));
}

TEST_CASE("SinusoidalPosEmb is DP's cat(sin, cos) with freq_i = exp(-i ln(1e4) / (half - 1))",
          "[unet]") {
  SinusoidalPosEmb emb(8);
  const auto out = emb->forward(torch::tensor({0.0, 2.5}, torch::kFloat32));
  REQUIRE(out.sizes() == torch::IntArrayRef({2, 8}));
  for (int i = 0; i < 4; ++i) {
    const double freq = std::exp(-i * std::log(10000.0) / 3.0);
    CHECK(out[0][i].item<float>() == Approx(0.0).margin(1e-7));
    CHECK(out[0][4 + i].item<float>() == Approx(1.0));
    CHECK(out[1][i].item<float>() == Approx(std::sin(2.5 * freq)).margin(1e-6));
    CHECK(out[1][4 + i].item<float>() == Approx(std::cos(2.5 * freq)).margin(1e-6));
  }
}

TEST_CASE("bad UNet settings are configuration errors", "[unet]") {
  UnetSettings s = small_settings();
  s.down_dims = {60, 128};  // not a multiple of n_groups = 8
  CHECK_THROWS_AS(ConditionalUnet1D(2, 10, s), hcp::ConfigError);
  s.down_dims = {};
  CHECK_THROWS_AS(ConditionalUnet1D(2, 10, s), hcp::ConfigError);
  s = small_settings();
  s.kernel_size = 4;
  CHECK_THROWS_WITH(ConditionalUnet1D(2, 10, s), Catch::Contains("kernel_size must be odd"));
}
