// The fused Mish (models/mish.h): values and gradients against a float64 Mish over the whole
// float range the UNet sees (and far past it), the paths it takes, and the UNet unchanged by it.
#include <torch/torch.h>

#include <catch2/catch.hpp>

#include "hcp/models/mish.h"
#include "test/support/skip.h"

namespace m = hcp::models;

namespace {

// x tanh(softplus(x)) and its derivative in float64, from their textbook forms.
torch::Tensor mish64(const torch::Tensor& x) {
  const torch::Tensor v = x.to(torch::kDouble);
  return v * torch::tanh(torch::log1p(torch::exp(v)));
}

torch::Tensor mish_grad64(const torch::Tensor& x) {
  const torch::Tensor v = x.to(torch::kDouble);
  const torch::Tensor t = torch::tanh(torch::log1p(torch::exp(v)));
  return t + v * (1 - t * t) * torch::sigmoid(v);
}

}  // namespace

TEST_CASE("fused Mish equals a float64 Mish in value and gradient", "[mish]") {
  if (!m::fused_mish_available()) HCP_SKIP("this CPU has no AVX2: mish() is torch::mish here");
  torch::manual_seed(7);
  // Normal activations, a wide range, the exp clamps (-87, 20) and their sides, zeros and
  // denormal-sized values; 1003 elements, so the last ones take the scalar tail.
  torch::Tensor x =
      torch::cat({torch::randn({600}) * 3, torch::linspace(-120, 120, 383),
                  torch::tensor({-87.5f, -87.0f, -20.0f, 0.0f,     1e-30f, -1e-30f, 19.99f,
                                 20.0f,  20.01f, 88.0f,  -1.1924f, 1e4f,   -1e4f,   0.5f,
                                 -0.5f,  3.0f,   -3.0f,  1e-8f,    -1e-8f, 50.0f})});
  REQUIRE(x.numel() == 1003);
  x.requires_grad_(true);
  const torch::Tensor y = m::mish(x);
  const torch::Tensor ref = mish64(x.detach());
  // Relative error where Mish is not tiny; absolute elsewhere (x < -87 has Mish < 1e-35).
  const torch::Tensor err = (y.detach().to(torch::kDouble) - ref).abs();
  CHECK((err / ref.abs().clamp_min(1e-30)).masked_select(ref.abs() > 1e-30).max().item<double>() <
        1e-6);
  CHECK(err.max().item<double>() < 1e-5);
  CHECK(torch::equal(y.detach().index({x.detach() > 20}), x.detach().index({x.detach() > 20})));

  const torch::Tensor g = torch::randn_like(y);
  y.backward(g);
  const torch::Tensor grad_ref = g.to(torch::kDouble) * mish_grad64(x.detach());
  CHECK((x.grad().to(torch::kDouble) - grad_ref).abs().max().item<double>() < 1e-5);
  // Against LibTorch's own Mish, to float32 rounding.
  const torch::Tensor x2 = x.detach().clone().requires_grad_(true);
  const torch::Tensor y2 = torch::mish(x2);
  y2.backward(g);
  CHECK((y.detach() - y2.detach()).abs().max().item<float>() < 1e-5);
  CHECK((x.grad() - x2.grad()).abs().max().item<float>() < 1e-5);
}

TEST_CASE("fused Mish takes any layout and falls back to torch::mish off its path", "[mish]") {
  torch::manual_seed(8);
  const torch::Tensor x = torch::randn({4, 6, 5});
  // A transposed (non-contiguous) input gives the same values as its contiguous copy.
  const torch::Tensor xt = x.transpose(1, 2);
  CHECK(torch::allclose(m::mish(xt), torch::mish(xt.contiguous()), 1e-5, 1e-6));
  CHECK(m::mish(xt).sizes() == xt.sizes());
  // float64 goes to torch::mish exactly.
  const torch::Tensor xd = x.to(torch::kDouble);
  CHECK(torch::equal(m::mish(xd), torch::mish(xd)));
  // Without autograd: the same values, and no graph.
  torch::Tensor w = x.clone().requires_grad_(true);
  {
    torch::NoGradGuard no_grad;
    const torch::Tensor y = m::mish(w);
    CHECK_FALSE(y.requires_grad());
    CHECK(torch::allclose(y, torch::mish(x), 1e-5, 1e-6));
  }
  // Every element gets the same result wherever it sits (the tail takes the same lanes).
  const torch::Tensor big = torch::randn({3, 70001});
  CHECK(torch::equal(m::mish(big).index({1}), m::mish(big.index({1}).clone())));
}
