// The affine relabel of the top of the ODE (hcp/diffusion/affine_relabel.h) against the analytic
// probability-flow ODE of a Gaussian toy, whose denoiser is exact: x0 ~ N(mu, s^2 I) gives
// D(x, sigma) = mu + s^2 / (s^2 + sigma^2) (x - mu) and the ODE's solution in the VE variable
// x(sigma) - mu = sqrt((s^2 + sigma^2) / (s^2 + sigma_t^2)) (x(sigma_t) - mu). The relabel's own
// error is (1 - sigma_c / sqrt(s^2 + sigma_c^2)) ~ s^2 / (2 sigma_c^2) of the noise: small where
// the signal-to-noise ratio is.
#include <ATen/ATen.h>

#include <catch2/catch.hpp>
#include <cmath>

#include "hcp/diffusion/affine_relabel.h"
#include "hcp/diffusion/apply_step.h"
#include "hcp/diffusion/ddpm_scheduler.h"

using namespace hcp;

namespace {

diffusion::DdpmScheduler paper_k80() {
  diffusion::NoiseScheduleSettings s;
  s.num_train_timesteps = 80;
  s.beta_schedule = "squaredcos_cap_v2";
  s.clip_sample = true;
  return diffusion::DdpmScheduler(s);
}

struct Grid {
  double alpha, sigma;
};
Grid grid_at(const diffusion::DdpmScheduler& d, std::int64_t t) {
  const double ac = d.alpha_cumprod(t);
  return {std::sqrt(ac), std::sqrt((1 - ac) / ac)};
}

}  // namespace

TEST_CASE("the relabel follows the exact ODE of a Gaussian toy where the SNR is small",
          "[diffusion][relabel]") {
  const diffusion::DdpmScheduler d = paper_k80();
  const double mu = 0.3, s = 0.1;
  const std::int64_t top = 79;
  const Grid g_top = grid_at(d, top);
  const at::Tensor z = at::randn({4096}, at::kDouble);
  const at::Tensor x_ve =
      mu + std::sqrt(s * s + g_top.sigma * g_top.sigma) * z;  // on the ODE's marginal
  const at::Tensor x_vp = g_top.alpha * x_ve;
  // The exact eps of the toy at the top: eps = (x_ve - D(x_ve)) / sigma.
  const at::Tensor denoised = mu + s * s / (s * s + g_top.sigma * g_top.sigma) * (x_ve - mu);
  const at::Tensor eps = (x_ve - denoised) / g_top.sigma;

  for (const std::int64_t t_c : {74, 65, 54}) {
    const Grid g_c = grid_at(d, t_c);
    const diffusion::AffineRelabel r = diffusion::affine_relabel(d, top, t_c);
    const at::Tensor relabelled =
        diffusion::apply_step(diffusion::relabel_step(d, r), x_vp, eps, at::Tensor());
    const at::Tensor exact =
        g_c.alpha *
        (mu + std::sqrt((s * s + g_c.sigma * g_c.sigma) / (s * s + g_top.sigma * g_top.sigma)) *
                  (x_ve - mu));
    const double error = (relabelled - exact).abs().max().item<double>();
    // The error the relabel makes by construction: alpha_c |x - mu| (sqrt(1 + s^2 / sigma_c^2) -
    // 1).
    const double predicted = (g_c.alpha * (exact / g_c.alpha - mu).abs() *
                              (std::sqrt(1 + s * s / (g_c.sigma * g_c.sigma)) - 1))
                                 .max()
                                 .item<double>();
    INFO("t_c = " << t_c << " (sigma " << g_c.sigma << "): max |relabel - exact| = " << error
                  << ", predicted " << predicted);
    CHECK(error <= 1.01 * predicted + 1e-9);
    // Per element (root mean square) at sigma_c = 10, where the 5+1 row's x_74 is: within 1e-4.
    const double rms = (relabelled - exact).pow(2).mean().sqrt().item<double>();
    if (t_c == 74) CHECK(rms <= 1e-4);
  }
}

TEST_CASE("a relabel folded into a step equals the step and then the relabel",
          "[diffusion][relabel]") {
  const diffusion::DdpmScheduler d = paper_k80();
  const diffusion::AffineRelabel r = diffusion::affine_relabel(d, 74, 54);
  const diffusion::StepCoefficients step = d.step_coefficients(75, 80);  // x_75 -> x_74, ancestral
  const at::Tensor x = at::randn({3, 8, 2}, at::kDouble), eps = at::randn({3, 8, 2}, at::kDouble),
                   noise = at::randn({3, 8, 2}, at::kDouble);
  const at::Tensor x0_hat = ((x - step.eps_scale * eps) / step.x0_divisor).clamp(-1.0, 1.0);
  const at::Tensor two_steps =
      r.x_scale * diffusion::apply_step(step, x, eps, noise) + r.mean_scale * x0_hat;
  const at::Tensor folded = diffusion::apply_step(diffusion::then_relabel(step, r), x, eps, noise);
  CHECK(at::allclose(folded, two_steps, 0.0, 1e-12));
  CHECK(folded.size(0) == 3);
  CHECK_THROWS(diffusion::affine_relabel(d, 54, 54));
  CHECK_THROWS(diffusion::affine_relabel(d, 80, 54));
}
