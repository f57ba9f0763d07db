// DP's EMA: the warm-up decay schedule (with its off-by-one) and one averaging step by hand.
#include <torch/torch.h>

#include <catch2/catch.hpp>
#include <cmath>

#include "hcp/core/error.h"
#include "hcp/models/ema.h"

using hcp::models::ema_decay;
using hcp::models::ema_update;
using hcp::models::EmaSettings;

namespace {

// A Linear plus a frozen parameter and a buffer, to see all three rules of ema_update.
struct TinyImpl : torch::nn::Module {
  explicit TinyImpl(int64_t in = 2) {
    linear = register_module("linear", torch::nn::Linear(in, 1));
    frozen = register_parameter("frozen", torch::zeros({2}), /*requires_grad=*/false);
    stats = register_buffer("stats", torch::zeros({3}));
  }
  torch::nn::Linear linear{nullptr};
  torch::Tensor frozen, stats;
};
TORCH_MODULE(Tiny);

void fill(Tiny& m, float w0, float w1, float b, float frozen, float stats) {
  torch::NoGradGuard no_grad;
  m->linear->weight.copy_(torch::tensor({{w0, w1}}));
  m->linear->bias.fill_(b);
  m->frozen.fill_(frozen);
  m->stats.fill_(stats);
}

}  // namespace

TEST_CASE("EMA decay follows DP's get_decay, off-by-one included", "[ema]") {
  const EmaSettings s;  // update_after_step 0, inv_gamma 1, power 0.75, clamp [0, 0.9999]
  // step = max(0, optimization_step - 0 - 1); 0 for step <= 0.
  CHECK(ema_decay(s, 0) == 0.0);
  CHECK(ema_decay(s, 1) == 0.0);
  CHECK(ema_decay(s, 2) == Approx(1.0 - std::pow(2.0, -0.75)));  // 0.405396
  CHECK(ema_decay(s, 2) == Approx(0.4053964).epsilon(1e-6));
  CHECK(ema_decay(s, 10) == Approx(1.0 - std::pow(10.0, -0.75)));  // 0.822172
  CHECK(ema_decay(s, 10) == Approx(0.8221720).epsilon(1e-6));
  CHECK(ema_decay(s, 1000000) == 0.9999);  // 1 - 1e6^-0.75 = 0.99996838, clamped

  EmaSettings late = s;
  late.update_after_step = 5;
  late.min_value = 0.1;
  CHECK(ema_decay(late, 6) == 0.0);  // step 0: DP returns 0 before clamping to min_value
  CHECK(ema_decay(late, 7) == Approx(1.0 - std::pow(2.0, -0.75)));
  EmaSettings gamma = s;
  gamma.inv_gamma = 2.0;
  gamma.power = 2.0 / 3.0;
  CHECK(ema_decay(gamma, 5) == Approx(1.0 - std::pow(1.0 + 4.0 / 2.0, -2.0 / 3.0)));
  gamma.min_value = 0.6;
  CHECK(ema_decay(gamma, 5) == 0.6);
}

TEST_CASE("one EMA step averages trainable parameters and copies frozen ones and buffers",
          "[ema]") {
  Tiny ema, model;
  fill(ema, 1.0f, 2.0f, 3.0f, 4.0f, 5.0f);
  fill(model, -1.0f, 0.0f, 7.0f, 9.0f, 11.0f);
  ema->linear->weight.set_requires_grad(false);  // DP freezes the averaged copy; must not matter
  ema_update(*ema, *model, 0.75);
  // ema = 0.75 * ema + 0.25 * model
  CHECK(ema->linear->weight[0][0].item<float>() == Approx(0.75 * 1 + 0.25 * -1));  // 0.5
  CHECK(ema->linear->weight[0][1].item<float>() == Approx(0.75 * 2 + 0.25 * 0));   // 1.5
  CHECK(ema->linear->bias[0].item<float>() == Approx(0.75 * 3 + 0.25 * 7));        // 4.0
  CHECK(torch::equal(ema->frozen, torch::full({2}, 9.0f)));  // frozen in the model: copied
  CHECK(torch::equal(ema->stats, torch::full({3}, 11.0f)));  // buffers: copied
  // The model is untouched.
  CHECK(model->linear->weight[0][0].item<float>() == -1.0f);

  // Decay 0 (the first two DP steps) copies.
  ema_update(*ema, *model, 0.0);
  CHECK(torch::equal(ema->linear->weight, model->linear->weight));

  Tiny copy;
  hcp::models::copy_module_state(*copy, *model);
  CHECK(torch::equal(copy->linear->bias, model->linear->bias));
  CHECK(torch::equal(copy->frozen, model->frozen));
}

TEST_CASE("EMA modules must match by name and shape", "[ema]") {
  Tiny ema(2), wider(3);
  CHECK_THROWS_AS(ema_update(*ema, *wider, 0.5), hcp::Error);
  CHECK_THROWS_WITH(ema_update(*ema, *wider, 0.5), Catch::Contains("'linear.weight'"));
  torch::nn::Linear plain(2, 1);
  CHECK_THROWS_WITH(ema_update(*ema, *plain, 0.5), Catch::Contains("'weight'"));
  // Nothing is written when the layouts differ.
  Tiny before;
  hcp::models::copy_module_state(*before, *ema);
  CHECK_THROWS(ema_update(*ema, *wider, 0.5));
  CHECK(torch::equal(ema->linear->weight, before->linear->weight));
}
