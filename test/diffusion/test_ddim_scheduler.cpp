// The DDIM scheduler (docs/teacher.md, Song et al. Eq. 12): one step for eta = 0 and eta = 1
// against the hand computation, set_alpha_to_one at the last step, clip_sample, and the
// deterministic ddim_step_between that the distillation uses as the teacher's ODE solver.
#include <torch/torch.h>

#include <catch2/catch.hpp>
#include <cmath>

#include "hcp/core/error.h"
#include "hcp/diffusion/ddim_scheduler.h"
#include "hcp/diffusion/ddpm_scheduler.h"
#include "test/support/tensor_checks.h"

using namespace hcp::diffusion;

using hcp::test::max_abs_diff;
using hcp::test::noised;

namespace {

NoiseScheduleSettings settings(int64_t k = 100, bool clip = true, bool alpha_to_one = true,
                               const std::string& schedule = "squaredcos_cap_v2") {
  NoiseScheduleSettings s;
  s.num_train_timesteps = k;
  s.clip_sample = clip;
  s.set_alpha_to_one = alpha_to_one;
  s.beta_schedule = schedule;
  s.timestep_spacing = "leading";  // diffusers' default: most tests here are about parity with it
  return s;
}

}  // namespace

TEST_CASE("a DDIM step with eta = 0 and eta = 1 equals the hand computation", "[diffusion][ddim]") {
  torch::manual_seed(5);
  const auto x0 = torch::rand({2, 16, 2}, torch::kFloat64) - 0.5;
  const auto eps_true = torch::randn({2, 16, 2}, torch::kFloat64);
  const auto noise = torch::randn({2, 16, 2}, torch::kFloat64);
  const DdimScheduler ddim(settings(100));
  const int64_t t = 50, n = 10, prev = 40;
  const double ac = ddim.alpha_cumprod(t), ac_prev = ddim.alpha_cumprod(prev);
  const auto x_t = noised(ac, x0, eps_true);
  // A model output that is not the true noise, so that x0_hat differs from x0 (still unclipped).
  const auto eps = eps_true + 0.01 * noise.flip(1);
  const auto x0_hat = (x_t - std::sqrt(1 - ac) * eps) / std::sqrt(ac);
  REQUIRE(x0_hat.abs().max().item<double>() < 1.0);

  // eta = 0: x_prev = sqrt(ac_prev) x0_hat + sqrt(1 - ac_prev) eps.
  const auto det = ddim.step(eps, t, x_t, n, 0.0);
  CHECK(max_abs_diff(det, std::sqrt(ac_prev) * x0_hat + std::sqrt(1 - ac_prev) * eps) < 1e-12);
  // The noise argument is ignored for eta = 0.
  CHECK(torch::equal(det, ddim.step(eps, t, x_t, n, 0.0, noise)));

  // eta = 1: sigma_t^2 = (1 - ac_prev) / (1 - ac_t) (1 - ac_t / ac_prev), Song et al. Eq. 16.
  const double sigma2 = (1 - ac_prev) / (1 - ac) * (1 - ac / ac_prev);
  CHECK(ddim.variance(t, n) == Approx(sigma2).epsilon(1e-12));
  const auto sto = ddim.step(eps, t, x_t, n, 1.0, noise);
  const auto expected = std::sqrt(ac_prev) * x0_hat + std::sqrt(1 - ac_prev - sigma2) * eps +
                        std::sqrt(sigma2) * noise;
  CHECK(max_abs_diff(sto, expected) < 1e-12);
  // eta = 1 has DDPM's posterior variance.
  CHECK(ddim.variance(t, n) == Approx(DdpmScheduler(settings(100)).variance(t, n)).epsilon(1e-12));
  // eta = 0.5 scales the standard deviation.
  const double s_half = 0.5 * std::sqrt(sigma2);
  const auto half = ddim.step(eps, t, x_t, n, 0.5, noise);
  CHECK(max_abs_diff(half, std::sqrt(ac_prev) * x0_hat +
                               std::sqrt(1 - ac_prev - s_half * s_half) * eps + s_half * noise) <
        1e-12);
  // float32 in, float32 out.
  const auto f32 = ddim.step(eps.to(torch::kFloat32), t, x_t.to(torch::kFloat32), n, 0.0);
  CHECK(f32.scalar_type() == torch::kFloat32);
  CHECK(max_abs_diff(f32, det) < 1e-5);

  CHECK_THROWS_AS(ddim.step(eps, t, x_t, n, 1.0), hcp::Error);  // eta > 0 needs noise
  CHECK_THROWS_AS(ddim.step(eps, t, x_t, 101, 0.0), hcp::Error);
}

TEST_CASE("set_alpha_to_one decides the last DDIM step", "[diffusion][ddim]") {
  torch::manual_seed(6);
  const auto x0 = torch::rand({1, 16, 2}, torch::kFloat64) - 0.5;
  const auto eps = torch::randn({1, 16, 2}, torch::kFloat64);
  const DdimScheduler one(settings(100, true, true));
  const DdimScheduler first(settings(100, true, false));
  const double ac0 = one.alpha_cumprod(0);
  CHECK(one.final_alpha_cumprod() == 1.0);
  CHECK(first.final_alpha_cumprod() == ac0);
  const auto x_0 = noised(ac0, x0, eps);
  const auto x0_hat = (x_0 - std::sqrt(1 - ac0) * eps) / std::sqrt(ac0);
  // t = 0, prev_t = -10 < 0: ac_prev = 1 gives x0_hat itself; ac_prev = ac_0 re-noises to x_0.
  const auto to_one = one.step(eps, 0, x_0, 10, 0.0);
  const auto to_first = first.step(eps, 0, x_0, 10, 0.0);
  CHECK(max_abs_diff(to_one, x0_hat) < 1e-12);
  CHECK(max_abs_diff(to_one, x0) < 1e-12);
  CHECK(max_abs_diff(to_first, std::sqrt(ac0) * x0_hat + std::sqrt(1 - ac0) * eps) < 1e-12);
  CHECK(max_abs_diff(to_one, to_first) > 1e-3);
  // Without it the last step goes from ac_0 to ac_0: the identity, up to clipping of x0_hat.
  CHECK(max_abs_diff(to_first, x_0) < 1e-12);
  const auto x_far = noised(ac0, torch::full_like(x0, 2.0), eps);  // x0_hat = 2, clipped to 1
  CHECK(max_abs_diff(first.step(eps, 0, x_far, 10, 0.0), noised(ac0, torch::ones_like(x0), eps)) <
        1e-12);
  // Either way the last step has zero DDIM variance, so eta changes nothing there.
  CHECK(one.variance(0, 10) == 0.0);
  CHECK(first.variance(0, 10) == 0.0);
  CHECK(torch::equal(one.step(eps, 0, x_0, 10, 1.0, torch::ones_like(x0)), to_one));
}

TEST_CASE("DDIM clip_sample clips x0_hat but keeps the model's eps", "[diffusion][ddim]") {
  torch::manual_seed(7);
  const auto x0 = torch::full({1, 16, 2}, -2.5, torch::kFloat64);
  const auto eps = torch::randn({1, 16, 2}, torch::kFloat64);
  const int64_t t = 30, n = 10;
  const DdimScheduler clipped(settings(100, true));
  const DdimScheduler unclipped(settings(100, false));
  const double ac = clipped.alpha_cumprod(t), ac_prev = clipped.alpha_cumprod(20);
  const auto x_t = noised(ac, x0, eps);
  const auto a = clipped.step(eps, t, x_t, n, 0.0);
  const auto b = unclipped.step(eps, t, x_t, n, 0.0);
  CHECK(max_abs_diff(a, -std::sqrt(ac_prev) + std::sqrt(1 - ac_prev) * eps) < 1e-12);
  CHECK(max_abs_diff(b, noised(ac_prev, x0, eps)) < 1e-12);
  // ddim_step_between never clips (it must stay on the ODE trajectory).
  CHECK(max_abs_diff(clipped.ddim_step_between(eps, t, 20, x_t), b) < 1e-12);
}

TEST_CASE("ddim_step_between is exact for a constant-eps trajectory", "[diffusion][ddim]") {
  torch::manual_seed(8);
  const auto x0 = torch::rand({3, 16, 2}, torch::kFloat64) * 1.8 - 0.9;
  const auto eps = torch::randn({3, 16, 2}, torch::kFloat64);
  for (const std::string schedule : {"squaredcos_cap_v2", "linear"}) {
    for (int64_t k : {80, 100}) {
      INFO(schedule << " K = " << k);
      const DdimScheduler ddim(settings(k, true, true, schedule));
      for (const auto& [t, s] :
           {std::pair<int64_t, int64_t>{k - 1, 0}, {70, 20}, {31, 30}, {k - 1, k / 2}}) {
        INFO("t = " << t << ", s = " << s);
        const auto x_t = noised(ddim.alpha_cumprod(t), x0, eps);
        const auto x_s = ddim.ddim_step_between(eps, t, s, x_t);
        CHECK(max_abs_diff(x_s, noised(ddim.alpha_cumprod(s), x0, eps)) < 1e-9);
      }
      // Composition: t -> u -> s equals t -> s (the ODE flow property).
      const auto x_t = noised(ddim.alpha_cumprod(60), x0, eps);
      const auto via =
          ddim.ddim_step_between(eps, 35, 10, ddim.ddim_step_between(eps, 60, 35, x_t));
      CHECK(max_abs_diff(via, ddim.ddim_step_between(eps, 60, 10, x_t)) < 1e-12);
    }
  }
  // float32 (away from the top cosine step, where 1/sqrt(ac) ~ 2000 amplifies float32 rounding).
  const DdimScheduler ddim(settings(100));
  const auto x_t = noised(ddim.alpha_cumprod(70), x0, eps).to(torch::kFloat32);
  const auto x_s = ddim.ddim_step_between(eps.to(torch::kFloat32), 70, 20, x_t);
  CHECK(x_s.scalar_type() == torch::kFloat32);
  CHECK(max_abs_diff(x_s, noised(ddim.alpha_cumprod(20), x0, eps)) < 1e-5);
  // s == t is the identity; s > t and out-of-range timesteps are errors.
  CHECK(torch::equal(ddim.ddim_step_between(eps.to(torch::kFloat32), 70, 70, x_t), x_t));
  CHECK_THROWS_AS(ddim.ddim_step_between(eps, 20, 70, x_t), hcp::Error);
  CHECK_THROWS_AS(ddim.ddim_step_between(eps, 100, 0, x_t), hcp::Error);
  CHECK_THROWS_AS(ddim.ddim_step_between(eps, 10, -1, x_t), hcp::Error);
}

TEST_CASE("a full DDIM chain with the true eps recovers x0", "[diffusion][ddim]") {
  torch::manual_seed(9);
  const auto x0 = torch::rand({2, 16, 2}, torch::kFloat64) - 0.5;
  const auto eps = torch::randn({2, 16, 2}, torch::kFloat64);
  const DdimScheduler ddim(settings(100));
  for (int64_t n : {10, 50, 100}) {
    const auto steps = ddim.inference_timesteps(n);
    auto x = noised(ddim.alpha_cumprod(steps.front()), x0, eps);
    for (int64_t t : steps) x = ddim.step(eps, t, x, n, 0.0);
    CHECK(max_abs_diff(x, x0) < 1e-9);
  }
}

TEST_CASE("a trailing DDIM chain starts at K - 1 and recovers x0 with the true eps", "[diffusion][ddim]") {
  torch::manual_seed(19);
  const auto x0 = torch::rand({2, 16, 2}, torch::kFloat64) - 0.5;
  const auto eps = torch::randn({2, 16, 2}, torch::kFloat64);
  NoiseScheduleSettings trailing = settings(80);
  trailing.timestep_spacing = "trailing";
  const DdimScheduler ddim(trailing);
  for (int64_t n : {30, 40, 50, 80}) {
    INFO("N = " << n);
    const auto steps = ddim.inference_timesteps(n);
    CHECK(steps.front() == 79);  // leading spacing starts N = 50 at 49 (ac = 0.30)
    auto x = noised(ddim.alpha_cumprod(steps.front()), x0, eps);
    for (int64_t t : steps) x = ddim.step(eps, t, x, n, 0.0);
    CHECK(max_abs_diff(x, x0) < 1e-9);
  }
  CHECK(DdimScheduler(settings(80)).inference_timesteps(50).front() == 49);
}

TEST_CASE("the per-sample ddim_step_between equals the scalar one", "[diffusion][ddim]") {
  torch::manual_seed(10);
  const DdimScheduler ddim(settings(80));
  const auto x_t = torch::randn({4, 16, 2});
  const auto eps = torch::randn({4, 16, 2});
  const auto t = torch::tensor({79, 50, 12, 30}, torch::kLong);
  const auto s = torch::tensor({0, 49, 12, 3}, torch::kLong);
  const auto batched = ddim.ddim_step_between(eps, t, s, x_t);
  REQUIRE(batched.sizes() == x_t.sizes());
  CHECK(batched.scalar_type() == torch::kFloat32);
  for (int64_t b = 0; b < 4; ++b) {
    const auto one = ddim.ddim_step_between(eps[b].unsqueeze(0), t[b].item<int64_t>(),
                                            s[b].item<int64_t>(), x_t[b].unsqueeze(0));
    CHECK(max_abs_diff(batched[b], one[0]) < 1e-6 * (1 + one.abs().max().item<double>()));
  }
  CHECK(torch::equal(batched[2], x_t[2]));  // s == t
  // s > t for some sample; B mismatch.
  CHECK_THROWS_AS(ddim.ddim_step_between(eps, s, t, x_t), hcp::Error);
  CHECK_THROWS_AS(ddim.ddim_step_between(eps, t.slice(0, 0, 3), s.slice(0, 0, 3), x_t), hcp::Error);
}
