// The distillation's targets (hcp/train/teacher_trajectories.h): a trajectory's endpoint is the
// ceiling's map -- exactly what the hcp_ode sampler returns from the same x_t and seeds -- and a
// trajectory starts where the sampler that jumps starts its jump (the same x_{t_s}, relabel
// included); the pairs drawn from the cache are states of their trajectories at the drawn times.
#include <torch/torch.h>

#include <catch2/catch.hpp>

#include "hcp/diffusion/ddpm_scheduler.h"
#include "hcp/train/distill_settings.h"
#include "hcp/train/teacher_trajectories.h"
#include "test/support/sampler_fixture.h"

using namespace hcp;

namespace {

// The state a sampler's jump starts from (after its teacher steps), for seed `seed`.
torch::Tensor jump_input(const test::SamplerFixture& f, const policy::SamplerSettings& s,
                         std::uint64_t seed) {
  const auto sampler = policy::sampler_registry().create(f.models, s);
  at::Generator g = policy::make_generator(seed);
  torch::Tensor seen;
  policy::SamplerConditioning c;
  c.teacher = f.teacher_cond();
  torch::NoGradGuard no_grad;
  policy::ConsistencyModel student = f.models.student;
  c.student = student->encode(policy::prepare_obs(f.obs, f.models.teacher->shape(), f.models.policy,
                                                  f.normalizer, torch::kCPU));
  sampler->run(c, 5, sampler->draws_from(g, 5), [&](std::size_t i, const torch::Tensor& x) {
    if (i == sampler->plan().teacher_steps.size()) seen = x;
  });
  return seen;
}

}  // namespace

TEST_CASE("a trajectory's endpoint is the hcp_ode ceiling from the same x_t and seeds",
          "[train][trajectories]") {
  const test::SamplerFixture f;  // K = 20
  policy::SamplerSettings relabelled = f.sampler("hcp", 0, 2);
  relabelled.relabel_to = 12;
  for (const policy::SamplerSettings& s :
       {f.sampler("hcp", 0, 5), f.sampler("consistency"), relabelled}) {
    policy::SamplerSettings ceiling = s;
    ceiling.type = "hcp_ode";
    const policy::SamplerPlan plan = policy::sampler_plan(s, f.models.policy);
    INFO(s.type << ", prefix " << s.prefix_steps.steps << ", relabel_to " << s.relabel_to
                << ": jump from t = " << plan.jump_timestep);
    policy::SamplerModels teacher_only = f.models;
    teacher_only.student = policy::ConsistencyModel(nullptr);
    const policy::Sampler twin(teacher_only,
                               train::ode_twin(plan, f.models.policy.noise_scheduler));
    at::Generator g = policy::make_generator(17);
    torch::NoGradGuard no_grad;
    const train::TrajectoryBatch run = train::run_trajectories(
        twin, plan.jump_timestep, f.teacher_cond(), 5, twin.draws_from(g, 5));
    REQUIRE(run.states.sizes() == torch::IntArrayRef({5, plan.jump_timestep + 1, 8, 1}));

    // Where the sampler's jump starts: the trajectory's state at t_s.
    if (s.type != "consistency") {
      CHECK(torch::allclose(run.states.select(1, plan.jump_timestep), jump_input(f, s, 17), 0.0,
                            1e-6));
    }
    // hcp_ode of the same settings (for the consistency row: the one from x_{K-1}, DDIM over
    // every grid step) returns the endpoint, with the sampler's own executor and generator.
    if (s.type != "consistency") {
      const auto ode = policy::sampler_registry().create(teacher_only, ceiling);
      at::Generator g2 = policy::make_generator(17);
      policy::SamplerConditioning c;
      c.teacher = f.teacher_cond();
      CHECK(torch::allclose(run.endpoint, ode->sample(c, 5, g2), 0.0, 1e-6));
    }
    // The ceiling's map from any state of the trajectory ends at the same endpoint.
    for (const std::int64_t t : {plan.jump_timestep, plan.jump_timestep / 2, std::int64_t{1}}) {
      const torch::Tensor end = train::teacher_ode_endpoint(
          f.models.teacher, f.models.policy, run.states.select(1, t), t, f.teacher_cond());
      CHECK(torch::allclose(end, run.endpoint, 0.0, 1e-5));
    }
    CHECK(run.endpoint.abs().max().item<double>() <= 1.0);
  }
}

TEST_CASE("the cache's pairs are states of their trajectories at the drawn times",
          "[train][trajectories]") {
  const test::SamplerFixture f;  // K = 20
  // One episode of random states: the conditions the trajectories are drawn for.
  data::Episode episode;
  episode.obs["state"] = torch::randn({40, 1});
  episode.actions = torch::randn({40, 1});
  data::SequenceSettings seq;
  seq.horizon = 8;
  seq.n_obs_steps = 2;
  seq.n_action_steps = 4;
  const data::SequenceSampler windows({episode}, {}, seq);
  policy::PolicyShape shape{{{"state", models::ObsKeyType::LowDim, {1}}}, 1};

  policy::SamplerPlan hcp = policy::sampler_plan(f.sampler("hcp_chain", 0, 5), f.models.policy);
  hcp.chain_times = {6};  // a second jump, trained too
  const std::vector<train::TrajectorySource> sources = {
      {hcp, "hcp from 14, then 6"},
      {policy::sampler_plan(f.sampler("hcp", 0, 10), f.models.policy), "hcp from 9"}};
  const train::TeacherTrajectories cache({10, 4, 3, torch::kCPU}, windows, shape, f.models.policy,
                                         f.normalizer, f.models.teacher, sources);
  REQUIRE(cache.size() == 10);
  CHECK(cache.nfe_per_trajectory() == Approx(20.0));  // K NFE each: prefix + ODE

  train::DistillSettings d;
  d.to_zero_share = 0.5;
  d.window_half_width = 2;
  at::Generator g = policy::make_generator(5);
  const train::TrajectoryPairs pairs = cache.draw(d, 256, g);
  REQUIRE(pairs.windows.size() == 256);
  const auto t = pairs.t.accessor<std::int64_t, 1>();
  const auto u = pairs.u.accessor<std::int64_t, 1>();
  int in_window = 0, at_zero = 0;
  for (int i = 0; i < 256; ++i) {
    CHECK(t[i] >= 1);
    CHECK(t[i] <= 14);
    CHECK(u[i] < t[i]);
    CHECK(u[i] >= 0);
    const bool windowed =
        (t[i] >= 12 && t[i] <= 14) || (t[i] >= 4 && t[i] <= 6) || (t[i] >= 7 && t[i] <= 9);
    in_window += windowed ? 1 : 0;
    at_zero += u[i] == 0 ? 1 : 0;
  }
  CHECK(in_window >= 0.85 * 256);  // window_share 0.9
  CHECK(at_zero >= 0.35 * 256);
  CHECK(at_zero <= 0.65 * 256);
  // x_t is the ceiling's map's input: its endpoint is the pair's target.
  const torch::Tensor cond = [&] {
    torch::NoGradGuard no_grad;
    const data::SequenceBatch b = windows.batch(pairs.windows);
    policy::DiffusionModel teacher = f.models.teacher;
    return teacher->encode(policy::prepare_obs(policy::to_policy_obs(b.obs, shape), shape,
                                               f.models.policy, f.normalizer, torch::kCPU));
  }();
  for (int i = 0; i < 8; ++i) {
    const torch::Tensor end = train::teacher_ode_endpoint(
        f.models.teacher, f.models.policy, pairs.x_t.narrow(0, i, 1), t[i], cond.narrow(0, i, 1));
    CHECK(torch::allclose(end, pairs.endpoint.narrow(0, i, 1), 0.0, 1e-5));
  }
}
