// The sampler family on tiny untrained networks: NFE of every sampler, the identities that tie
// the family together (HCP with the whole prefix is the DDPM teacher, an empty chain is one jump,
// the consistency sampler is one jump from T), determinism and bad settings (CUDA:
// test_sampler_cuda.cpp).
#include <torch/torch.h>

#include <catch2/catch.hpp>

#include "hcp/core/error.h"
#include "hcp/experiment/experiment_settings.h"
#include "hcp/policy/hybrid_policy.h"
#include "hcp/policy/obs_preprocess.h"
#include "hcp/policy/samplers/ddim.h"
#include "hcp/policy/samplers/hcp_chain.h"
#include "hcp/policy/teacher_chain.h"
#include "test/support/sampler_fixture.h"
#include "test/support/tensor_checks.h"
#include "test/support/toy_dataset.h"

using namespace hcp;

using Fixture = test::SamplerFixture;

TEST_CASE("every sampler reports its NFE and the family's identities hold", "[policy][sampler]") {
  const Fixture f;
  SECTION("NFE per action sequence") {
    struct Case {
      policy::SamplerSettings s;
      int teacher, student;
    };
    auto chain = f.sampler("hcp_chain", 10, 4);
    chain.sections.set("hcp_chain", policy::HcpChainOptions{{8, 3}});
    const std::vector<Case> cases{{f.sampler("ddpm"), 20, 0},          {f.sampler("ddpm", 10), 10, 0},
                                  {f.sampler("ddim", 5), 5, 0},        {f.sampler("hcp", 0, 7), 7, 1},
                                  {f.sampler("hcp", 10, 3), 3, 1},     {f.sampler("consistency"), 0, 1},
                                  {chain, 4, 3},                       {f.sampler("hcp", 10, 10), 10, 0}};
    for (const auto& c : cases) {
      INFO(c.s.type << " N = " << c.s.num_inference_steps << " N_s = " << c.s.prefix_steps.steps);
      policy::HybridPolicy p(f.models, f.normalizer, c.s);
      CHECK(p.nfe().teacher == c.teacher);
      CHECK(p.nfe().student == c.student);
      at::Generator g = policy::make_generator(1);
      const auto out = p.predict_action(f.obs, g);
      CHECK(out.nfe == c.teacher + c.student);
      CHECK(out.action.sizes() == std::vector<int64_t>{5, 4, 1});
      CHECK(out.action_pred.sizes() == std::vector<int64_t>{5, 8, 1});
      CHECK(torch::isfinite(out.action_pred).all().item<bool>());
    }
  }
  SECTION("ddpm / ddim are the teacher's whole chain, step by step") {
    torch::NoGradGuard no_grad;
    policy::DiffusionModel teacher = f.models.teacher;
    const torch::Tensor cond = f.teacher_cond();
    const auto [ddpm, ddim] = f.schedulers();
    for (const bool use_ddim : {false, true}) {
      const std::int64_t n = use_ddim ? 5 : 20;
      at::Generator g = policy::make_generator(9);
      policy::TeacherChain chain{teacher, &ddpm, &ddim, n, use_ddim, 0.0};
      const torch::Tensor x0 =
          chain.run(policy::cpu_randn({5, 8, 1}, g, torch::kCPU), cond, 0, n, g);
      const auto s = use_ddim ? f.sampler("ddim", 5) : f.sampler("ddpm");
      CHECK(torch::equal(f.run(s, 9).action_pred, f.normalizer.unnormalize("action", x0)));
    }
  }
  SECTION("hcp with the whole chain as prefix is the DDPM teacher; with N_s < N it is not") {
    CHECK(torch::equal(f.run(f.sampler("hcp", 10, 10), 4).action_pred, f.run(f.sampler("ddpm", 10), 4).action_pred));
    CHECK(test::max_abs_diff(f.run(f.sampler("hcp", 10, 5), 4).action_pred,
                             f.run(f.sampler("ddpm", 10), 4).action_pred) > 1e-4);
  }
  SECTION("hcp_chain without re-noising steps is the single jump; with them it is not") {
    auto chain = f.sampler("hcp_chain", 0, 6);
    CHECK(torch::equal(f.run(chain, 5).action_pred, f.run(f.sampler("hcp", 0, 6), 5).action_pred));
    chain = f.chain_sampler(6, {9});
    CHECK(test::max_abs_diff(f.run(chain, 5).action_pred, f.run(f.sampler("hcp", 0, 6), 5).action_pred) > 1e-5);
  }
  SECTION("hcp_chain with gamma = 0 adds no noise after the prefix") {
    // With gamma = 0 the re-noising is the deterministic DDIM-like move, so the result cannot
    // depend on the noise drawn after the prefix: compare against gamma = 1, which does.
    const auto a = f.run(f.chain_sampler(6, {9, 4}, 0.0), 5).action_pred;
    CHECK(test::max_abs_diff(a, f.run(f.chain_sampler(6, {9, 4}, 1.0), 5).action_pred) > 1e-5);
    // By hand for gamma = 0: prefix, jump, move to tau = 9 along eps_det, jump, move to 4, jump.
    torch::NoGradGuard no_grad;
    policy::ConsistencyModel student = f.models.student;
    const auto& sig = student->sigmas();
    at::Generator g = policy::make_generator(5);
    const policy::ObsBatch normalized = policy::prepare_obs(f.obs, f.models.teacher->shape(), f.models.policy,
                                                            f.normalizer, torch::kCPU);
    const diffusion::DdpmScheduler ddpm(f.models.policy.noise_scheduler);
    policy::TeacherChain teacher{f.models.teacher, &ddpm, nullptr, 20, false, 0.0};
    torch::Tensor x = policy::cpu_randn({5, 8, 1}, g, torch::kCPU);
    policy::DiffusionModel teacher_model = f.models.teacher;
    x = teacher.run(x, teacher_model->encode(normalized), 0, 6, g);
    const torch::Tensor c = student->encode(normalized);
    const std::int64_t t_s = teacher.timestep_after(6);
    CHECK(t_s == 13);
    torch::Tensor x_ve = sig.to_ve(x, t_s);
    torch::Tensor x0 = student->jump_from_vp(x, t_s, c).clamp(-1, 1);
    std::int64_t prev = t_s;
    for (const std::int64_t tau : {9, 4}) {
      x_ve = x0 + sig.sigma(tau) * (x_ve - x0) / sig.sigma(prev);
      x0 = student->forward(x_ve, torch::full({5}, tau, torch::kInt64), c).clamp(-1, 1);
      prev = tau;
    }
    CHECK(test::max_abs_diff(a, f.normalizer.unnormalize("action", x0)) < 1e-5);
  }
  SECTION("consistency is one student jump from t = T") {
    torch::NoGradGuard no_grad;
    at::Generator g = policy::make_generator(11);
    const torch::Tensor x_T = policy::cpu_randn({5, 8, 1}, g, torch::kCPU);
    const policy::ObsBatch normalized = policy::prepare_obs(f.obs, f.models.teacher->shape(), f.models.policy,
                                                            f.normalizer, torch::kCPU);
    policy::ConsistencyModel student = f.models.student;
    const torch::Tensor x0 = student->jump_from_vp(x_T, 19, student->encode(normalized)).clamp(-1, 1);
    CHECK(torch::equal(f.run(f.sampler("consistency"), 11).action_pred, f.normalizer.unnormalize("action", x0)));
  }
  SECTION("the same seed gives the same actions, another seed others") {
    for (const std::string type : {"ddpm", "ddim", "hcp", "consistency", "hcp_chain"}) {
      auto s = f.sampler(type, 0, 5);
      if (type == "ddim") s.sections.set("ddim", policy::DdimOptions{1.0});
      if (type == "hcp_chain") s = f.chain_sampler(5, {6, 2});
      INFO(type);
      CHECK(torch::equal(f.run(s, 21).action, f.run(s, 21).action));
      CHECK(test::max_abs_diff(f.run(s, 21).action, f.run(s, 22).action) > 1e-6);
    }
  }
}

TEST_CASE("hcp_ode and hcp_denoise bracket the student at the same t_s and seeds", "[policy][sampler]") {
  const Fixture f;
  const policy::ObsBatch normalized =
      policy::prepare_obs(f.obs, f.models.teacher->shape(), f.models.policy, f.normalizer, torch::kCPU);
  policy::DiffusionModel teacher = f.models.teacher;
  const torch::Tensor cond = teacher->encode(normalized);
  const auto [ddpm, ddim] = f.schedulers();
  // The 5-step ancestral prefix of the 20-step chain, as the hcp sampler runs it.
  const auto prefix = [&](at::Generator& g) {
    torch::Tensor x = policy::cpu_randn({5, 8, 1}, g, torch::kCPU);
    policy::TeacherChain chain{teacher, &ddpm, &ddim, 20, false, 0.0};
    return chain.run(x, cond, 0, 5, g);
  };
  torch::NoGradGuard no_grad;
  SECTION("hcp_ode: the prefix, then the teacher's deterministic DDIM from t_s = 14 to 0") {
    at::Generator g = policy::make_generator(31);
    torch::Tensor x = prefix(g);
    for (std::int64_t t = 14; t >= 0; --t) {
      const torch::Tensor eps = teacher->predict_eps(x, torch::full({5}, t, torch::kLong), cond);
      policy::cpu_randn(x.sizes(), g, torch::kCPU);  // one draw per step, used or not
      x = ddim.step(eps, t, x, 20, 0.0);
    }
    CHECK(torch::equal(f.run(f.sampler("hcp_ode", 0, 5), 31).action_pred, f.normalizer.unnormalize("action", x)));
    CHECK(f.run(f.sampler("hcp_ode", 0, 5), 31).nfe == 20);
    // With the whole prefix it is the DDPM teacher; with none the 20-step DDIM.
    CHECK(torch::equal(f.run(f.sampler("hcp_ode", 0, 20), 4).action, f.run(f.sampler("ddpm"), 4).action));
    CHECK(torch::equal(f.run(f.sampler("hcp_ode", 0, 0), 4).action, f.run(f.sampler("ddim"), 4).action));
  }
  SECTION("hcp_denoise: the prefix, then the teacher's clipped x0_hat at t_s = 14") {
    at::Generator g = policy::make_generator(32);
    const torch::Tensor x = prefix(g);
    const torch::Tensor eps = teacher->predict_eps(x, torch::full({5}, 14, torch::kLong), cond);
    const torch::Tensor x0 = ddpm.predict_x0(eps, 14, x).clamp(-1.0, 1.0);
    const auto out = f.run(f.sampler("hcp_denoise", 0, 5), 32);
    CHECK(test::max_abs_diff(out.action_pred, f.normalizer.unnormalize("action", x0)) < 1e-6);
    CHECK(out.nfe == 6);
    // The same prefix noise as hcp: the two differ only in what follows t_s.
    CHECK(test::max_abs_diff(out.action_pred, f.run(f.sampler("hcp", 0, 5), 32).action_pred) > 1e-4);
  }
  SECTION("they need no student, and their plans are teacher steps only (the export replays them)") {
    policy::SamplerModels teacher_only = f.models;
    teacher_only.student = nullptr;
    CHECK_NOTHROW(policy::HybridPolicy(teacher_only, f.normalizer, f.sampler("hcp_ode", 0, 5)));
    CHECK_FALSE(policy::sampler_registry().needs_student("hcp_denoise"));
    CHECK(policy::sampler_registry().traits("hcp_ode").has_switch());
    CHECK_FALSE(policy::sampler_registry().traits("ddim").has_switch());
    const auto plan = policy::sampler_registry().create(f.models, f.sampler("hcp_denoise", 0, 5))->plan();
    CHECK(plan.jump_timestep == -1);
    REQUIRE(plan.teacher_steps.size() == 6);
    CHECK(plan.teacher_steps.back().timestep == 14);
    CHECK(plan.teacher_steps.back().x0_weight == 1.0);
    CHECK(plan.teacher_steps.back().carry_weight == 0.0);
    CHECK(policy::sampler_registry().create(f.models, f.sampler("hcp_ode", 0, 5))->plan().teacher_steps.size() == 20);
  }
}

TEST_CASE("switch_timestep gives t_s for the samplers and distillation alike", "[policy][sampler]") {
  diffusion::NoiseScheduleSettings k80;
  k80.num_train_timesteps = 80;
  policy::SamplerSettings s;
  s.type = "hcp";
  for (const auto& [prefix, t_s] : {std::pair<std::int64_t, std::int64_t>{25, 54}, {5, 74}, {0, 79}, {80, -1}}) {
    s.prefix_steps.steps = prefix;
    CHECK(policy::switch_timestep(s, k80) == t_s);
  }
  s.type = "consistency";
  CHECK(policy::switch_timestep(s, k80) == 79);
  s.type = "ddpm";
  CHECK(policy::switch_timestep(s, k80) == -1);
  // Prefix 0 with N < K: x_T is drawn at K - 1 whatever the spacing (the old distillation took
  // the chain's first timestep, 49 with leading spacing and N = 50).
  s.type = "hcp";
  s.num_inference_steps = 50;
  s.prefix_steps.steps = 0;
  k80.timestep_spacing = "leading";
  CHECK(policy::switch_timestep(s, k80) == 79);
  s.prefix_steps.steps = 1;
  CHECK(policy::switch_timestep(s, k80) == 48);
  s.prefix_steps.automatic = true;
  CHECK_THROWS_AS(policy::switch_timestep(s, k80), ConfigError);
  s.prefix_steps = {51, false};
  CHECK_THROWS_WITH(policy::switch_timestep(s, k80), Catch::Contains("sampler.prefix_steps: 51 exceeds"));
}

TEST_CASE("sampler settings the samplers cannot honour are refused", "[policy][sampler]") {
  const Fixture f;
  const auto refused = [&](const policy::SamplerSettings& s, const std::string& fragment,
                           bool with_student = true) {
    policy::SamplerModels models = f.models;
    if (!with_student) models.student = nullptr;
    INFO(s.type);
    CHECK_THROWS_AS(policy::HybridPolicy(models, f.normalizer, s), ConfigError);
    CHECK_THROWS_WITH(policy::HybridPolicy(models, f.normalizer, s), Catch::Contains(fragment));
  };
  // (no closing parenthesis: in one process with test_sampler_registry.cpp its test type is known
  // too)
  refused(f.sampler("dpm"),
          "sampler.type: unknown sampler 'dpm' (known: consistency, ddim, ddpm, hcp, "
          "hcp_chain, hcp_denoise, hcp_ode");
  refused(f.sampler("hcp", 0, 5), "needs a consistency student", false);
  refused(f.sampler("consistency"), "needs a consistency student", false);
  refused(f.sampler("ddpm", 21), "sampler.num_inference_steps: 21 exceeds the 20 training steps");
  refused(f.sampler("hcp", 10, 11), "sampler.prefix_steps: 11 exceeds the 10 steps");
  refused(f.chain_sampler(5, {4, 6}), "sampler.chain_times");
  // t_s = 14 after 5 of 20 steps: not below it
  refused(f.chain_sampler(5, {14}), "sampler.chain_times: expected grid timesteps in [0, 14)");
  policy::SamplerSettings top = f.sampler("consistency");
  top.relabel_to = 19;  // K - 1: nothing above it to relabel from
  refused(top, "sampler.relabel_to: 19 is not -1 (off) or a grid index in [0, 18]");
  // A well-formed observation is required, as for the teacher.
  policy::HybridPolicy p(f.models, f.normalizer, f.sampler("hcp", 0, 5));
  at::Generator g = policy::make_generator(0);
  CHECK_THROWS_AS(p.predict_action({{"state", torch::zeros({5, 3, 1})}}, g), Error);
}

TEST_CASE("sampler.relabel_to moves the jump down the ODE's ray and declares it",
          "[policy][sampler]") {
  const Fixture f;  // K = 20
  const auto plan = [&](policy::SamplerSettings s, std::int64_t relabel_to) {
    s.relabel_to = relabel_to;
    return policy::sampler_registry().create(f.models, s)->plan();
  };
  // hcp after 5 steps (t_s = 14) relabelled to 10: the same five teacher steps, the last one
  // carrying the relabel, and the jump at 10; no extra NFE.
  const policy::SamplerPlan hcp = plan(f.sampler("hcp", 0, 5), 10);
  CHECK(hcp.jump_timestep == 10);
  CHECK(hcp.relabelled_from == 14);
  CHECK(hcp.jump_times() == std::vector<std::int64_t>{10});
  CHECK(hcp.nfe().total() == 6);
  CHECK(hcp.teacher_steps.back().timestep == 15);
  // consistency relabelled: one teacher step at t = 19 gives the ray's mean, then the jump.
  const policy::SamplerPlan top = plan(f.sampler("consistency"), 10);
  CHECK(top.nfe().teacher == 1);
  CHECK(top.nfe().student == 1);
  CHECK(top.teacher_steps.front().timestep == 19);
  CHECK(top.jump_timestep == 10);
  // At or below the relabel's time, nothing changes.
  const policy::SamplerPlan low = plan(f.sampler("hcp", 0, 10), 12);
  CHECK(low.jump_timestep == 9);
  CHECK(low.relabelled_from == -1);
  // The ceiling follows the relabel, then the teacher's DDIM over every grid step from 10.
  const policy::SamplerPlan ode = plan(f.sampler("hcp_ode", 0, 5), 10);
  CHECK(ode.teacher_steps.size() == 5 + 11);
  CHECK(ode.teacher_steps[5].timestep == 10);
  // The chain declares each of its jumps.
  policy::SamplerSettings chain = f.chain_sampler(5, {6, 3});
  CHECK(plan(chain, 10).jump_times() == std::vector<std::int64_t>{10, 6, 3});
  // Plans need no networks: what the pipeline asks for the jump times.
  CHECK(policy::sampler_plan(chain, f.models.policy).jump_times() ==
        std::vector<std::int64_t>{14, 6, 3});
}
