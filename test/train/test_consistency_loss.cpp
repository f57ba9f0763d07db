// The pieces of the distillation loss (hcp/train/consistency_loss.h) on tiny untrained networks:
// the multi-step teacher ODE equals chained single DDIM steps, the (t, u) pairs follow the
// settings, no gradient reaches the target branch, and the distances are what they say.
#include <torch/torch.h>

#include <catch2/catch.hpp>

#include "hcp/core/error.h"
#include "hcp/experiment/experiment_settings.h"
#include "hcp/policy/obs_preprocess.h"
#include "hcp/train/consistency_loss.h"
#include "test/support/tensor_checks.h"
#include "test/support/tiny_configs.h"

using namespace hcp;

namespace {

struct Nets {
  policy::DiffusionPolicySettings policy;
  policy::DiffusionModel teacher{nullptr};
  policy::ConsistencyModel student{nullptr};
  diffusion::DdpmScheduler ddpm;
  diffusion::DdimScheduler ddim;
  diffusion::SigmaSchedule sigmas;
  torch::Tensor cond;

  explicit Nets(const policy::DiffusionPolicySettings& p)
      : policy(p), ddpm(p.noise_scheduler), ddim(p.noise_scheduler), sigmas(ddpm) {
    const policy::PolicyShape shape{{{"state", models::ObsKeyType::LowDim, {1}}}, 1};
    torch::manual_seed(5);
    teacher = policy::DiffusionModel(shape, policy);
    student = policy::ConsistencyModel(shape, policy);
    student->init_from_teacher(teacher);
    torch::NoGradGuard no_grad;
    for (auto& q : student->parameters()) q.add_(0.02 * torch::randn_like(q));
    teacher->eval();
    cond = teacher->encode({{"state", torch::randn({6, 2, 1})}});
  }
};

Nets tiny_nets() {
  return Nets(experiment::load_experiment_text(test::tiny_teacher_yaml("unused.h5"), "toy.yaml", {})
                  .settings.policy);
}

train::DistillSettings settings(const std::vector<std::string>& overrides = {}) {
  return experiment::load_experiment_text(test::tiny_teacher_yaml("unused.h5"), "toy.yaml",
                                          overrides)
      .settings.distill;
}

const auto kLong = torch::TensorOptions().dtype(torch::kLong);

}  // namespace

TEST_CASE("ode_schedule spreads at most M steps evenly over each segment", "[train][distill][loss]") {
  const torch::Tensor t = torch::tensor({19, 14, 5, 3}, kLong);
  const torch::Tensor u = torch::tensor({0, 0, 3, 2}, kLong);
  const torch::Tensor g = train::ode_schedule(t, u, 4);
  REQUIRE(g.sizes() == torch::IntArrayRef({5, 4}));
  CHECK(torch::equal(g[0], t));
  CHECK(torch::equal(g[4], u));
  // 19 - round(19 i / 4), rounding half to even: 4.75 -> 5, 9.5 -> 10, 14.25 -> 14.
  CHECK(torch::equal(g.select(1, 0), torch::tensor({19, 14, 9, 5, 0}, kLong)));
  CHECK(torch::equal(g.select(1, 3), torch::tensor({3, 3, 3, 2, 2}, kLong)));  // a 1-step segment
  CHECK((g.slice(0, 1) <= g.slice(0, 0, 4)).all().item<bool>());
  // Segments shorter than M: one step per grid point (M shrinks to the longest segment).
  const torch::Tensor fine = train::ode_schedule(torch::tensor({3, 2}, kLong), torch::tensor({0, 1}, kLong), 8);
  CHECK(torch::equal(fine.select(1, 0), torch::tensor({3, 2, 1, 0}, kLong)));
  CHECK_THROWS_AS(train::ode_schedule(u, t, 4), Error);
}

TEST_CASE("the n-step teacher ODE equals chained single DDIM steps", "[train][distill][loss]") {
  Nets n = tiny_nets();
  torch::NoGradGuard no_grad;
  const torch::Tensor x = torch::randn({6, 8, 1});
  const torch::Tensor t = torch::tensor({19, 19, 12, 7, 3, 1}, kLong);
  const torch::Tensor u = torch::tensor({0, 10, 0, 6, 0, 0}, kLong);
  for (const std::int64_t M : {1, 3, 19}) {
    INFO("at most " << M << " steps");
    const torch::Tensor got =
        train::solve_teacher_ode(n.teacher, n.ddim, n.sigmas, train::OdeSolver::ddim, x, t, u, M, n.cond);
    // Sample by sample through the scalar DDIM update over the same grid points.
    const torch::Tensor grid = train::ode_schedule(t, u, M);
    for (std::int64_t b = 0; b < 6; ++b) {
      torch::Tensor y = x.slice(0, b, b + 1);
      for (std::int64_t i = 0; i + 1 < grid.size(0); ++i) {
        const std::int64_t from = grid[i][b].item<std::int64_t>(), to = grid[i + 1][b].item<std::int64_t>();
        if (from == to) continue;
        const torch::Tensor eps = n.teacher->predict_eps(y, torch::full({1}, from, kLong), n.cond.slice(0, b, b + 1));
        y = n.ddim.ddim_step_between(eps, from, to, y);
      }
      // float32 rounding of the per-sample against the scalar coefficients, amplified by
      // 1 / sqrt(ac) near t = K - 1; a wrong grid point would differ by O(1).
      CHECK(test::max_abs_diff(got[b], y[0]) < 1e-3 * (1 + y.abs().max().item<double>()));
    }
  }
  // With one step per grid point the whole solve from 19 is the 20-step DDIM sampler's chain
  // (without clipping), as hcp_ode runs it from t_s.
  torch::Tensor y = x.slice(0, 0, 1);
  for (std::int64_t k = 19; k >= 1; --k) {
    const torch::Tensor eps = n.teacher->predict_eps(y, torch::full({1}, k, kLong), n.cond.slice(0, 0, 1));
    y = n.ddim.ddim_step_between(eps, k, k - 1, y);
  }
  const torch::Tensor full =
      train::solve_teacher_ode(n.teacher, n.ddim, n.sigmas, train::OdeSolver::ddim, x, t, u, 19, n.cond);
  CHECK(test::max_abs_diff(full[0], y[0]) < 1e-3 * (1 + y.abs().max().item<double>()));
  // Heun is a different (second-order) solver: close to DDIM on a short segment, not equal.
  const torch::Tensor heun =
      train::solve_teacher_ode(n.teacher, n.ddim, n.sigmas, train::OdeSolver::heun, x, t, u, 19, n.cond);
  CHECK(test::max_abs_diff(heun, full) > 1e-6);
  CHECK(torch::isfinite(heun).all().item<bool>());
}

TEST_CASE("the (t, u) pairs follow the settings", "[train][distill][loss]") {
  const std::int64_t K = 80, B = 200000;
  at::Generator g = policy::make_generator(7);
  SECTION("windows around the jump times, uniform remainder, u = 0 for to_zero_share") {
    const auto d = settings({"distill.window_half_width=3", "distill.window_share=0.9",
                             "distill.to_zero_share=0.25", "distill.max_gap=5"});
    const train::TimePairs p = train::sample_time_pairs(d, K, {54, 79}, B, g);
    CHECK(p.t.min().item<std::int64_t>() >= 1);
    CHECK(p.t.max().item<std::int64_t>() <= K - 1);
    const auto share = [&](const torch::Tensor& mask) { return mask.sum().item<double>() / B; };
    // 0.9 / 2 from each window (the one at 79 is clipped to 76..79) plus the uniform 0.1 there.
    const double near54 = share((p.t >= 51).logical_and(p.t <= 57));
    const double near79 = share(p.t >= 76);
    CHECK(near54 == Approx(0.45 + 0.1 * 7 / 79).margin(0.01));
    CHECK(near79 == Approx(0.45 + 0.1 * 4 / 79).margin(0.01));
    // Inside a window t is uniform: 7 values of about 1/7 each.
    const double at54 = share(p.t == 54) / near54;
    CHECK(at54 == Approx(1.0 / 7).margin(0.01));
    // u = 0 for a quarter; the rest step back 1..min(5, t - 1) grid steps, uniformly.
    const torch::Tensor zero = p.u == 0;
    CHECK(share(zero) == Approx(0.25 + 0.75 * share(p.t == 1)).margin(0.01));
    const torch::Tensor gap = (p.t - p.u).masked_select(zero.logical_not());
    CHECK(gap.min().item<std::int64_t>() == 1);
    CHECK(gap.max().item<std::int64_t>() == 5);
    CHECK((gap == 3).sum().item<double>() / gap.numel() == Approx(0.2).margin(0.01));
    CHECK((p.u.masked_select(zero.logical_not()) >= 1).all().item<bool>());
  }
  SECTION("uniform t, every pair to zero by default") {
    const auto d = settings({"distill.t_sampling=uniform"});
    CHECK(d.to_zero_share == 1.0);
    const train::TimePairs p = train::sample_time_pairs(d, K, {}, B, g);
    CHECK((p.u == 0).all().item<bool>());
    for (const std::int64_t k : {1, 40, 79}) {
      CHECK((p.t == k).sum().item<double>() / B == Approx(1.0 / 79).margin(0.002));
    }
  }
  SECTION("the same generator state gives the same pairs") {
    const auto d = settings();
    at::Generator a = policy::make_generator(3), b = policy::make_generator(3);
    const train::TimePairs x = train::sample_time_pairs(d, K, {54}, 64, a);
    const train::TimePairs y = train::sample_time_pairs(d, K, {54}, 64, b);
    CHECK(torch::equal(x.t, y.t));
    CHECK(torch::equal(x.u, y.u));
  }
}

TEST_CASE("no gradient reaches the target branch", "[train][distill][loss]") {
  Nets n = tiny_nets();
  torch::manual_seed(9);
  train::ConsistencyBatch b;
  b.x0 = torch::rand({6, 8, 1}) - 0.5;
  b.noise = torch::randn({6, 8, 1});
  b.times = {torch::tensor({19, 15, 12, 9, 6, 3}, kLong), torch::tensor({14, 13, 0, 4, 2, 1}, kLong)};
  b.teacher_cond = n.cond;
  const auto grads = [&](const train::DistillSettings& d, bool manual) {
    for (auto& p : n.student->parameters()) p.mutable_grad() = torch::Tensor();
    b.student_cond = n.student->encode({{"state", torch::ones({6, 2, 1})}});
    torch::Tensor loss;
    if (manual) {  // d(f(x_t, t), c) with c computed apart, as a constant
      const torch::Tensor x_t = n.ddpm.add_noise(b.x0, b.noise, b.times.t);
      const torch::Tensor x_u = train::solve_teacher_ode(n.teacher, n.ddim, n.sigmas, d.solver, x_t,
                                                         b.times.t, b.times.u, d.ode_steps, b.teacher_cond);
      torch::Tensor target;
      {
        torch::NoGradGuard no_grad;
        target = n.student->forward(n.sigmas.to_ve(x_u, b.times.u), b.times.u, b.student_cond);
        // At u = 0 the target is the endpoint, clamped as every jump's output is.
        target = torch::where((b.times.u == 0).view({-1, 1, 1}),
                              n.sigmas.to_ve(x_u, b.times.u).clamp(-1.0, 1.0), target);
      }
      const torch::Tensor online = n.student->forward(n.sigmas.to_ve(x_t, b.times.t), b.times.t, b.student_cond);
      loss = (train::loss_weight(d, n.sigmas, b.times.t, b.x0) * train::sample_distance(d, online, target)).mean();
    } else {
      loss = train::ConsistencyLoss(d, n.teacher, n.ddim, n.sigmas)(n.student, nullptr, b).total;
    }
    loss.backward();
    std::vector<torch::Tensor> out;
    for (auto& p : n.student->parameters()) out.push_back(p.grad().defined() ? p.grad().clone() : torch::zeros_like(p));
    return out;
  };
  const auto differ = [](const std::vector<torch::Tensor>& a, const std::vector<torch::Tensor>& c) {
    double most = 0;
    for (size_t i = 0; i < a.size(); ++i) most = std::max(most, test::max_abs_diff(a[i], c[i]));
    return most;
  };
  const auto noisier = settings({"distill.beta=0", "distill.to_zero_share=0"});
  const auto reference = grads(noisier, true);
  CHECK(differ(grads(noisier, false), reference) < 1e-6);
  double norm = 0;
  for (const auto& g : reference) norm += g.abs().sum().item<double>();
  CHECK(norm > 0);
  // Without the stop-gradient (Eq. 8 as printed) the target branch does get gradient.
  CHECK(differ(grads(settings({"distill.beta=0", "distill.ctm_gradient=both"}), false), reference) > 1e-6);
  // At u = 0 the target is the ODE endpoint itself, clamped: the loss is a regression onto it.
  SECTION("u = 0: the loss is d(f(x_t, t), endpoint), with no network on the target side") {
    const auto d = settings({"distill.beta=0"});
    b.times.u = torch::zeros({6}, kLong);
    b.student_cond = n.student->encode({{"state", torch::ones({6, 2, 1})}});
    const torch::Tensor loss = train::ConsistencyLoss(d, n.teacher, n.ddim, n.sigmas)(n.student, nullptr, b).ctm;
    const torch::Tensor x_t = n.ddpm.add_noise(b.x0, b.noise, b.times.t);
    const torch::Tensor end = train::solve_teacher_ode(n.teacher, n.ddim, n.sigmas, d.solver, x_t, b.times.t,
                                                       b.times.u, d.ode_steps, n.cond);
    const torch::Tensor jump = n.student->forward(n.sigmas.to_ve(x_t, b.times.t), b.times.t, b.student_cond);
    const torch::Tensor w = train::loss_weight(d, n.sigmas, b.times.t, b.x0);
    const torch::Tensor per_sample =
        (jump - n.sigmas.to_ve(end, b.times.u).clamp(-1.0, 1.0)).pow(2).flatten(1).mean(1);
    CHECK(loss.item<double>() == Approx((w * per_sample).mean().item<double>()).epsilon(1e-5));
  }
}

TEST_CASE("L_DSM applies only below dsm_below K, the distances and weights", "[train][distill][loss]") {
  Nets n = tiny_nets();
  train::ConsistencyBatch b;
  b.x0 = torch::rand({6, 8, 1}) - 0.5;
  b.noise = torch::randn({6, 8, 1});
  b.times = {torch::tensor({19, 15, 12, 9, 1, 3}, kLong), torch::zeros({6}, kLong)};
  b.teacher_cond = n.cond;
  b.student_cond = n.cond;
  torch::NoGradGuard no_grad;
  // K = 20, dsm_below 0.1: only t = 1 (t < 2) contributes, 1/6 of the batch mean (unweighted
  // here: the default c_out weight is checked below).
  const auto d = settings({"distill.alpha=0", "distill.weighting=none"});
  const train::ConsistencyLossTerms terms = train::ConsistencyLoss(d, n.teacher, n.ddim, n.sigmas)(n.student, nullptr, b);
  const torch::Tensor x1 = n.ddpm.add_noise(b.x0.slice(0, 4, 5), b.noise.slice(0, 4, 5), torch::ones({1}, kLong));
  const torch::Tensor j1 = n.student->forward(n.sigmas.to_ve(x1, 1), torch::ones({1}, kLong), n.cond.slice(0, 4, 5));
  CHECK(terms.dsm.item<double>() == Approx((j1 - b.x0.slice(0, 4, 5)).pow(2).mean().item<double>() / 6).epsilon(1e-5));
  CHECK(terms.ctm.item<double>() == 0.0);
  CHECK(train::ConsistencyLoss(settings({"distill.alpha=0", "distill.dsm_below=1", "distill.weighting=none"}), n.teacher, n.ddim,
                               n.sigmas)(n.student, nullptr, b).dsm.item<double>() > terms.dsm.item<double>());
  // Distances: mean squared error, and pseudo-Huber sqrt(||a - b||^2 + c^2) - c.
  const torch::Tensor a = torch::zeros({2, 4, 1}), c = torch::full({2, 4, 1}, 0.5);
  CHECK(train::sample_distance(settings(), a, c)[0].item<double>() == Approx(0.25));
  const auto huber = settings({"distill.metric=pseudo_huber", "distill.huber_c=0.1"});
  CHECK(train::sample_distance(huber, a, c)[1].item<double>() == Approx(std::sqrt(1.0 + 0.01) - 0.1));
  const auto huber_default = settings({"distill.metric=pseudo_huber"});
  const double c0 = 0.00054 * 2;  // sqrt(4 elements)
  CHECK(train::sample_distance(huber_default, a, c)[0].item<double>() == Approx(std::sqrt(1.0 + c0 * c0) - c0));
  // Weights: 1, or EDM's c_skip at the online time (1 at t = 0, small high up).
  const torch::Tensor w = train::loss_weight(settings({"distill.weighting=cout"}), n.sigmas,
                                             torch::tensor({0, 19}, kLong), a);
  CHECK(w[0].item<double>() == Approx(1.0));
  CHECK(w[1].item<double>() < 0.01);
  CHECK(train::loss_weight(settings({"distill.weighting=none"}), n.sigmas, torch::tensor({0, 19}, kLong), a)
            .sum()
            .item<double>() == 2.0);
  CHECK(settings().weighting == train::LossWeighting::cout);  // the default
}

TEST_CASE("bad distillation settings name the key", "[train][distill][loss]") {
  CHECK_THROWS_WITH(settings({"distill.ctm_gradient=u"}),
                    Catch::Contains("distill.ctm_gradient") && Catch::Contains("noisier, less_noisy, both"));
  CHECK_THROWS_WITH(settings({"distill.t_sampling=window"}), Catch::Contains("distill.t_sampling"));
  CHECK_THROWS_WITH(settings({"distill.to_zero_share=2"}), Catch::Contains("distill.to_zero_share"));
  CHECK_THROWS_WITH(train::validate_distill_settings(settings({"distill.jump_times=[0]"}), 20),
                    Catch::Contains("distill.jump_times: 0 is outside the teacher's grid [1, 20)"));
  CHECK_THROWS_WITH(train::validate_distill_settings(settings({"distill.val_times=[20]"}), 20),
                    Catch::Contains("distill.val_times"));
}
