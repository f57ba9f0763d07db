// The DDPM scheduler (docs/teacher.md): inference timesteps, the float64 tables, add_noise, and one
// reverse step against hand computations from the formulas (K = 100, N = 100 and N = 10),
// clip_sample, and no noise at t = 0.
#include <torch/torch.h>

#include <catch2/catch.hpp>
#include <cmath>

#include "hcp/core/error.h"
#include "hcp/diffusion/ddpm_scheduler.h"
#include "test/support/tensor_checks.h"

using hcp::diffusion::DdpmScheduler;
using hcp::diffusion::NoiseScheduleSettings;

using hcp::test::max_abs_diff;
using hcp::test::noised;

namespace {

NoiseScheduleSettings cosine(int64_t k = 100, bool clip = true, const char* spacing = "leading") {
  NoiseScheduleSettings s;
  s.num_train_timesteps = k;
  s.clip_sample = clip;
  s.timestep_spacing = spacing;
  return s;
}

}  // namespace

TEST_CASE("trailing inference timesteps start at K - 1 (diffusers' trailing)", "[diffusion][ddpm]") {
  CHECK(NoiseScheduleSettings().timestep_spacing == "trailing");  // the default
  const DdpmScheduler ddpm(cosine(100, true, "trailing"));
  CHECK(ddpm.inference_timesteps(10) ==
        std::vector<int64_t>{99, 89, 79, 69, 59, 49, 39, 29, 19, 9});
  // K = 80, N = 50: np.round(np.arange(80, 0, -1.6)) - 1 = 79, 77, 76, 74, 73, 71, ...
  const DdpmScheduler k80(cosine(80, true, "trailing"));
  const auto fifty = k80.inference_timesteps(50);
  REQUIRE(fifty.size() == 50);
  CHECK(std::vector<int64_t>(fifty.begin(), fifty.begin() + 6) ==
        std::vector<int64_t>{79, 77, 76, 74, 73, 71});
  CHECK(fifty.back() == 1);  // round(1.6) - 1
  for (size_t i = 1; i < fifty.size(); ++i) CHECK(fifty[i] < fifty[i - 1]);
  // prev is the next timestep of the list (K / N is not an integer), -1 after the last.
  CHECK(k80.prev_timestep(79, 50) == 77);
  CHECK(k80.prev_timestep(77, 50) == 76);
  CHECK(k80.prev_timestep(1, 50) == -1);
  CHECK_THROWS_AS(k80.prev_timestep(78, 50), hcp::Error);
  CHECK_THROWS_AS(k80.prev_timestep(0, 50), hcp::Error);
  // N = K: the same as leading.
  CHECK(k80.inference_timesteps(80) == DdpmScheduler(cosine(80)).inference_timesteps(80));
  // The last step of a trailing chain ending at t > 0 adds no noise (prev = -1, ac_prev = 1).
  const auto forty = k80.inference_timesteps(40);
  CHECK(forty.front() == 79);
  CHECK(forty.back() == 1);
  CHECK_FALSE(k80.step_coefficients(1, 40).add_noise);
  CHECK(k80.step_coefficients(3, 40).add_noise);
}

TEST_CASE("leading inference timesteps follow diffusers' default set_timesteps", "[diffusion][ddpm]") {
  const DdpmScheduler ddpm(cosine(100));
  CHECK(ddpm.inference_timesteps(10) ==
        std::vector<int64_t>{90, 80, 70, 60, 50, 40, 30, 20, 10, 0});
  const auto all = ddpm.inference_timesteps(100);
  REQUIRE(all.size() == 100);
  CHECK(all.front() == 99);
  CHECK(all.back() == 0);
  // K / N is an integer division: N = 30 steps by 3 from 87.
  const auto thirty = ddpm.inference_timesteps(30);
  REQUIRE(thirty.size() == 30);
  CHECK(thirty.front() == 87);
  CHECK(thirty[1] == 84);
  CHECK(ddpm.prev_timestep(50, 10) == 40);
  CHECK(ddpm.inference_timesteps(1) == std::vector<int64_t>{0});
  CHECK_THROWS_AS(ddpm.inference_timesteps(101), hcp::Error);
  CHECK_THROWS_AS(ddpm.inference_timesteps(0), hcp::Error);
  CHECK_THROWS_WITH(DdpmScheduler(cosine(80)).inference_timesteps(100), Catch::Contains("80"));
}

TEST_CASE("the tables are [K] float64 tensors equal to the plain tables", "[diffusion][ddpm]") {
  const DdpmScheduler ddpm(cosine(80));
  CHECK(ddpm.num_train_timesteps() == 80);
  REQUIRE(ddpm.betas().sizes() == torch::IntArrayRef{80});
  REQUIRE(ddpm.alphas_cumprod().sizes() == torch::IntArrayRef{80});
  CHECK(ddpm.betas().scalar_type() == torch::kFloat64);
  CHECK(ddpm.alphas_cumprod().scalar_type() == torch::kFloat64);
  for (int64_t t = 0; t < 80; ++t) {
    CHECK(ddpm.betas()[t].item<double>() == ddpm.tables().betas[static_cast<size_t>(t)]);
    CHECK(ddpm.alphas_cumprod()[t].item<double>() == ddpm.alpha_cumprod(t));
  }
  CHECK(ddpm.alpha_cumprod(-1) == 1.0);
  CHECK_THROWS_AS(ddpm.alpha_cumprod(80), hcp::Error);
  CHECK(DdpmScheduler().num_train_timesteps() == 100);  // DP's default
  NoiseScheduleSettings bad;
  bad.beta_schedule = "quadratic";
  CHECK_THROWS_AS(DdpmScheduler(bad), hcp::ConfigError);
}

TEST_CASE("add_noise applies sqrt(ac_t) and sqrt(1 - ac_t) per sample", "[diffusion][ddpm]") {
  const DdpmScheduler ddpm(cosine(100));
  torch::manual_seed(1);
  const auto x0 = torch::rand({3, 16, 2}) * 2 - 1;
  const auto noise = torch::randn({3, 16, 2});
  const auto t = torch::tensor({0, 57, 99}, torch::kLong);
  const auto x_t = ddpm.add_noise(x0, noise, t);
  CHECK(x_t.sizes() == x0.sizes());
  CHECK(x_t.scalar_type() == torch::kFloat32);
  for (int64_t b = 0; b < 3; ++b) {
    const double ac = ddpm.alpha_cumprod(t[b].item<int64_t>());
    const auto expected = noised(ac, x0[b].to(torch::kFloat64), noise[b].to(torch::kFloat64));
    CHECK(max_abs_diff(x_t[b], expected) < 1e-6);
  }
  CHECK_THROWS_AS(ddpm.add_noise(x0, noise, torch::tensor({0, 1, 100})), hcp::Error);
  CHECK_THROWS_AS(ddpm.add_noise(x0, noise, torch::tensor({0, 1})), hcp::Error);
}

TEST_CASE("the posterior variance is beta tilde, with N = K it uses the table's beta_t",
          "[diffusion][ddpm]") {
  const DdpmScheduler ddpm(cosine(100));
  for (int64_t t : {1, 30, 99}) {
    const double ac = ddpm.alpha_cumprod(t), ac_prev = ddpm.alpha_cumprod(t - 1);
    const double beta = ddpm.tables().betas[static_cast<size_t>(t)];
    CHECK(ddpm.variance(t, 100) == Approx((1 - ac_prev) / (1 - ac) * beta).epsilon(1e-12));
  }
  // Strided: beta_t = 1 - ac_t / ac_{t-10}.
  const double ac = ddpm.alpha_cumprod(50), ac_prev = ddpm.alpha_cumprod(40);
  CHECK(ddpm.variance(50, 10) ==
        Approx((1 - ac_prev) / (1 - ac) * (1 - ac / ac_prev)).epsilon(1e-12));
  CHECK(ddpm.variance(0, 100) == 1e-20);  // 0 clamped, as diffusers
}

TEST_CASE("one DDPM step equals the hand computation (N = 100 and N = 10)", "[diffusion][ddpm]") {
  torch::manual_seed(2);
  const auto x0 = (torch::rand({2, 16, 2}, torch::kFloat64) - 0.5);  // inside [-1, 1]
  const auto eps = torch::randn({2, 16, 2}, torch::kFloat64);
  const auto noise = torch::randn({2, 16, 2}, torch::kFloat64);
  for (const bool clip : {true, false}) {
    const DdpmScheduler ddpm(cosine(100, clip));
    for (const auto& [n, prev] : {std::pair<int64_t, int64_t>{100, 49}, {10, 40}}) {
      INFO("N = " << n << ", clip = " << clip);
      const int64_t t = 50;
      REQUIRE(ddpm.prev_timestep(t, n) == prev);
      const double ac = ddpm.alpha_cumprod(t), ac_prev = ddpm.alpha_cumprod(prev);
      const double alpha = ac / ac_prev, beta = 1 - alpha;
      const auto x_t = noised(ac, x0, eps);
      // x0_hat is inside [-1, 1], so clipping is inactive and the posterior mean equals Ho et
      // al.'s Eq. 11 form (1 / sqrt(alpha_t)) (x_t - beta_t / sqrt(1 - ac_t) eps) of the strided
      // chain; the variance is beta tilde.
      const auto mean = (x_t - beta / std::sqrt(1 - ac) * eps) / std::sqrt(alpha);
      const double var = (1 - ac_prev) / (1 - ac) * beta;
      const auto expected = mean + std::sqrt(var) * noise;

      const auto out64 = ddpm.step(eps, t, x_t, n, noise);
      CHECK(out64.scalar_type() == torch::kFloat64);
      CHECK(max_abs_diff(out64, expected) < 1e-12);
      // float32 samples: same result up to float32 rounding, dtype kept.
      const auto out32 = ddpm.step(eps.to(torch::kFloat32), t, x_t.to(torch::kFloat32), n,
                                   noise.to(torch::kFloat32));
      CHECK(out32.scalar_type() == torch::kFloat32);
      CHECK(max_abs_diff(out32, expected) < 1e-5);
    }
  }
}

TEST_CASE("clip_sample clips x0_hat to [-1, 1] before the posterior mean", "[diffusion][ddpm]") {
  torch::manual_seed(3);
  const auto x0 = torch::full({1, 16, 2}, 3.0, torch::kFloat64);  // far outside [-1, 1]
  const auto eps = torch::randn({1, 16, 2}, torch::kFloat64);
  const auto noise = torch::randn({1, 16, 2}, torch::kFloat64);
  const int64_t t = 20, n = 10, prev = 10;
  const DdpmScheduler clipped(cosine(100, true));
  const DdpmScheduler unclipped(cosine(100, false));
  const double ac = clipped.alpha_cumprod(t), ac_prev = clipped.alpha_cumprod(prev);
  const double beta = 1 - ac / ac_prev;
  const double std_dev = std::sqrt((1 - ac_prev) / (1 - ac) * beta);
  const auto x_t = noised(ac, x0, eps);
  const auto posterior = [&](const torch::Tensor& x0_hat) {
    return std::sqrt(ac_prev) * beta / (1 - ac) * x0_hat +
           std::sqrt(ac / ac_prev) * (1 - ac_prev) / (1 - ac) * x_t + std_dev * noise;
  };
  const auto with_clip = clipped.step(eps, t, x_t, n, noise);
  const auto without = unclipped.step(eps, t, x_t, n, noise);
  CHECK(max_abs_diff(with_clip, posterior(torch::ones_like(x0))) < 1e-12);
  CHECK(max_abs_diff(without, posterior(x0)) < 1e-12);
  CHECK(max_abs_diff(with_clip, without) > 0.1);
  CHECK(max_abs_diff(clipped.predict_x0(eps, t, x_t), x0) < 1e-12);
}

TEST_CASE("no noise is added at t = 0", "[diffusion][ddpm]") {
  torch::manual_seed(4);
  const auto x0 = torch::rand({2, 16, 2}) - 0.5;
  const auto eps = torch::randn({2, 16, 2});
  const auto big_noise = torch::full({2, 16, 2}, 100.0f);
  for (int64_t n : {100, 10}) {
    const DdpmScheduler ddpm(cosine(100, true));
    const auto x_0 = ddpm.add_noise(x0, eps, torch::zeros({2}, torch::kLong));
    const auto out = ddpm.step(eps, 0, x_0, n, big_noise);
    // prev_t < 0: ac_prev = 1, so the posterior mean is x0_hat itself.
    CHECK(max_abs_diff(out, ddpm.predict_x0(eps, 0, x_0)) < 1e-6);
    CHECK(max_abs_diff(out, x0) < 1e-5);
    CHECK(torch::equal(out, ddpm.step(eps, 0, x_0, n, torch::Tensor())));
  }
  // For t > 0 the noise matters and is required.
  const DdpmScheduler ddpm(cosine(100));
  const auto x_t = ddpm.add_noise(x0, eps, torch::full({2}, 10, torch::kLong));
  const auto zero = torch::zeros_like(x_t);
  const auto diff = ddpm.step(eps, 10, x_t, 10, big_noise) - ddpm.step(eps, 10, x_t, 10, zero);
  CHECK(diff.mean().item<double>() == Approx(100.0 * std::sqrt(ddpm.variance(10, 10))));
  CHECK_THROWS_AS(ddpm.step(eps, 10, x_t, 10, torch::Tensor()), hcp::Error);
  CHECK_THROWS_AS(ddpm.step(eps, 100, x_t, 10, zero), hcp::Error);
  CHECK_THROWS_AS(ddpm.step(eps, 10, x_t, 101, zero), hcp::Error);
}
