// The alpha/sigma alignment of the paper's Eqs. 3-5 (docs/method.md): the reference's alpha and
// sigma to 1e-12, VP <-> VE round trips, the eps -> x0 conversion in the VE domain, monotonicity,
// nearest index.
#include <torch/torch.h>

#include <algorithm>
#include <catch2/catch.hpp>
#include <cmath>

#include "hcp/core/error.h"
#include "hcp/diffusion/ddpm_scheduler.h"
#include "hcp/diffusion/sigma_schedule.h"
#include "test/diffusion/reference_schedules.h"
#include "test/support/skip.h"
#include "test/support/tensor_checks.h"

using namespace hcp::diffusion;

using hcp::test::max_abs_diff;
using hcp::test::noised;

namespace {

DdpmScheduler scheduler(const std::string& schedule, int64_t k) {
  NoiseScheduleSettings s;
  s.beta_schedule = schedule;
  s.num_train_timesteps = k;
  return DdpmScheduler(s);
}

}  // namespace

TEST_CASE("alpha and sigma match the reference for K = 80 and 100", "[diffusion][sigma][shared]") {
  const auto reference = hcp::diffusion::test::load_reference_schedules();
  if (!reference) {
    HCP_SKIP_UNLESS_CI(hcp::diffusion::test::kReferenceSkipped);
  }
  REQUIRE(reference->size() == 4);
  for (const auto& ref : *reference) {
    INFO(ref.name);
    const SigmaSchedule sigma(scheduler(ref.beta_schedule, ref.num_train_timesteps));
    REQUIRE(sigma.size() == ref.num_train_timesteps);
    REQUIRE(ref.alpha.size() == static_cast<size_t>(sigma.size()));
    REQUIRE(ref.sigma.size() == static_cast<size_t>(sigma.size()));
    for (int64_t t = 0; t < sigma.size(); ++t) {
      INFO("t = " << t);
      const auto i = static_cast<size_t>(t);
      CHECK(std::abs(sigma.alpha(t) - ref.alpha[i]) <= 1e-12);
      // Eq. 4 as printed (with its eps) is the reference's sigma; it reaches ~2000 at the top
      // cosine step: tight relative tolerance there.
      const double ac = sigma.alpha(t) * sigma.alpha(t);
      CHECK(std::abs(hcp::diffusion::sigma_from_alphas_cumprod(ac) - ref.sigma[i]) <=
            1e-9 * std::max(1.0, ref.sigma[i]));
      // The schedule's sigma drops the eps (one sigma for c_out and x_ve): equal to the
      // reference to 1e-6 relative wherever ac > 0.01.
      if (ac > 0.01) CHECK(std::abs(sigma.sigma(t) - ref.sigma[i]) <= 1e-6 * ref.sigma[i]);
      CHECK(sigma.alphas()[t].item<double>() == sigma.alpha(t));
      CHECK(sigma.sigmas()[t].item<double>() == sigma.sigma(t));
    }
  }
}

TEST_CASE("sigma is sqrt((1 - ac) / ac) and increases with t, Eq. 4 keeps its eps", "[diffusion][sigma]") {
  const DdpmScheduler ddpm = scheduler("squaredcos_cap_v2", 100);
  const SigmaSchedule sigma(ddpm);
  CHECK(SigmaSchedule::kSigmaEps == 1e-8);
  CHECK(sigma.alphas().scalar_type() == torch::kFloat64);
  CHECK(sigma.sigmas().sizes() == torch::IntArrayRef{100});
  for (int64_t t = 0; t < 100; ++t) {
    const double ac = ddpm.alpha_cumprod(t);
    CHECK(sigma.alpha(t) * sigma.alpha(t) == Approx(ac).epsilon(1e-14));
    CHECK(sigma.sigma(t) * sigma.sigma(t) * ac == Approx(1 - ac).epsilon(1e-13));
    const double eq4 = hcp::diffusion::sigma_from_alphas_cumprod(ac);
    CHECK(eq4 * eq4 * (ac + 1e-8) == Approx(1 - ac).epsilon(1e-13));
    if (t > 0) CHECK(sigma.sigma(t) > sigma.sigma(t - 1));
  }
  CHECK(sigma.sigma_min() == sigma.sigma(0));
  CHECK(sigma.sigma_max() == sigma.sigma(99));
  // Eq. 4's eps matters at the top cosine step (ac ~ 2.4e-7): 1989 there instead of ~ 2029.
  CHECK(hcp::diffusion::sigma_from_alphas_cumprod(ddpm.alpha_cumprod(99)) ==
        Approx(1988.6678880040447).epsilon(1e-12));
  CHECK(sigma.sigma_max() > 2029.0);
  CHECK_THROWS_AS(sigma.sigma(100), hcp::Error);
  CHECK_THROWS_AS(sigma.alpha(-1), hcp::Error);
  CHECK_THROWS_AS(SigmaSchedule(std::vector<double>{0.5, 0.0}), hcp::Error);
}

TEST_CASE("to_ve and to_vp are inverse, the VE variable is x0 + sigma eps", "[diffusion][sigma]") {
  torch::manual_seed(11);
  const DdpmScheduler ddpm = scheduler("squaredcos_cap_v2", 80);
  const SigmaSchedule sigma(ddpm);
  const auto x0 = torch::rand({2, 16, 2}, torch::kFloat64) * 2 - 1;
  const auto eps = torch::randn({2, 16, 2}, torch::kFloat64);
  for (int64_t t : {0, 10, 40, 70, 79}) {
    INFO("t = " << t);
    const double ac = ddpm.alpha_cumprod(t);
    const auto x_vp = ddpm.add_noise(x0, eps, torch::full({2}, t, torch::kLong));
    const auto x_ve = sigma.to_ve(x_vp, t);
    CHECK(max_abs_diff(x_ve, x_vp / std::sqrt(ac)) < 1e-9);
    CHECK(max_abs_diff(sigma.to_vp(x_ve, t), x_vp) < 1e-12);
    // Eq. 5 as eps -> x0 is exact at every t, the top of the grid included (one sigma for
    // x_ve and the conversion): the error is rounding only, relative to sigma.
    const auto x0_hat = sigma.x0_from_eps_ve(x_ve, eps, t);
    CHECK(max_abs_diff(x0_hat, x0) <= 1e-12 * std::max(1.0, sigma.sigma(t)));
    // float32 samples keep their dtype.
    const auto f32 = sigma.to_ve(x_vp.to(torch::kFloat32), t);
    CHECK(f32.scalar_type() == torch::kFloat32);
  }
  // With Eq. 4's eps in sigma the top step would return x0 + 21 eps (sigma_schedule.h): the gap
  // between the two sigmas there is what the old conversion was off by.
  const double ac_top = ddpm.alpha_cumprod(79);
  CHECK(sigma.sigma(79) - hcp::diffusion::sigma_from_alphas_cumprod(ac_top) > 20.0);
}

TEST_CASE("the per-sample forms equal the scalar ones", "[diffusion][sigma]") {
  torch::manual_seed(12);
  const SigmaSchedule sigma(scheduler("linear", 100));
  const auto x = torch::randn({3, 16, 2});
  const auto eps = torch::randn({3, 16, 2});
  const auto t = torch::tensor({0, 42, 99}, torch::kLong);
  const auto s_at = sigma.sigma_at(t, x);
  CHECK(s_at.sizes() == torch::IntArrayRef({3, 1, 1}));
  CHECK(s_at.scalar_type() == torch::kFloat32);
  const auto ve = sigma.to_ve(x, t), vp = sigma.to_vp(x, t), x0 = sigma.x0_from_eps_ve(x, eps, t);
  for (int64_t b = 0; b < 3; ++b) {
    const int64_t tb = t[b].item<int64_t>();
    CHECK(s_at[b].item<float>() == Approx(sigma.sigma(tb)).epsilon(1e-6));
    CHECK(sigma.alpha_at(t, x)[b].item<float>() == Approx(sigma.alpha(tb)).epsilon(1e-6));
    CHECK(max_abs_diff(ve[b], sigma.to_ve(x[b], tb)) < 1e-5);
    CHECK(max_abs_diff(vp[b], sigma.to_vp(x[b], tb)) < 1e-6);
    CHECK(max_abs_diff(x0[b], sigma.x0_from_eps_ve(x[b], eps[b], tb)) < 1e-5);
  }
  CHECK_THROWS_AS(sigma.sigma_at(torch::tensor({0, 1, 100}), x), hcp::Error);
  CHECK_THROWS_AS(sigma.sigma_at(torch::tensor({0, 1}), x), hcp::Error);
}

TEST_CASE("nearest_index finds the grid step of a sigma in log space", "[diffusion][sigma]") {
  const SigmaSchedule sigma(scheduler("squaredcos_cap_v2", 100));
  for (int64_t t = 0; t < 100; ++t) CHECK(sigma.nearest_index(sigma.sigma(t)) == t);
  // Slightly off the grid points, on either side of the geometric midpoint.
  const double mid = std::sqrt(sigma.sigma(40) * sigma.sigma(41));
  CHECK(sigma.nearest_index(mid * 0.999) == 40);
  CHECK(sigma.nearest_index(mid * 1.001) == 41);
  CHECK(sigma.nearest_index(sigma.sigma_min() * 0.5) == 0);
  CHECK(sigma.nearest_index(sigma.sigma_max() * 10) == 99);
  // Log space, not linear: between 64.2 (t = 98) and 1988.7 (t = 99), 300 is nearer 98.
  CHECK(sigma.nearest_index(300.0) == 98);
  CHECK_THROWS_AS(sigma.nearest_index(0.0), hcp::Error);
}
