// The vectorized rollout runner's bookkeeping on a tiny fake task: the To-step history (padded
// with the first observation), Ta actions per chunk, refilling slots, step limits, records,
// determinism, and the worker pool under it.
#include <torch/torch.h>

#include <atomic>
#include <catch2/catch.hpp>
#include <numeric>
#include <set>
#include <stdexcept>

#include "hcp/core/error.h"
#include "hcp/core/seeding.h"
#include "hcp/core/worker_pool.h"
#include "hcp/eval/rollout_runner.h"
#include "hcp/policy/policy.h"

namespace {

using hcp::task::Observation;

// A point on a line: obs "pos" = [x], action [dx] moves it; done (success) once x >= goal.
// The goal is fixed, or drawn from the reset seed (3..9).
class LineEnv : public hcp::task::Env {
 public:
  explicit LineEnv(int fixed_goal = 0) : fixed_goal_(fixed_goal) {}
  std::string name() const override { return "line"; }
  std::vector<hcp::task::ArraySpec> observation_spec() const override {
    return {{"pos", {1}, {}, {}}};
  }
  hcp::task::ArraySpec action_spec() const override { return {"action", {1}, {}, {}}; }
  int max_steps() const override { return 50; }
  Observation reset(std::uint64_t seed) override {
    goal_ = fixed_goal_ > 0 ? fixed_goal_ : 3 + static_cast<int>(seed % 7);
    x_ = 0.0F;
    trace_ = {{0.0, 0.0}};
    return obs();
  }
  hcp::task::StepResult step(const std::vector<float>& action) override {
    REQUIRE(action.size() == 1);
    x_ += action[0];
    trace_.push_back({x_, 0.0});
    hcp::task::StepResult r;
    r.obs = obs();
    r.reward = 1.0;
    r.success = x_ >= static_cast<float>(goal_) - 1e-4F;
    r.done = r.success;
    r.info["goal"] = goal_;
    return r;
  }
  hcp::task::Image render() const override { return {1, 1, {0, 0, 0}}; }
  hcp::task::Path2 trace() const override { return trace_; }
  hcp::task::Image render_paths(const std::vector<hcp::task::Path2>&, const std::vector<int>&,
                                int) const override {
    return {};
  }

 private:
  Observation obs() const { return {{"pos", {{1}, {x_}}}}; }
  int fixed_goal_;
  int goal_ = 0;
  float x_ = 0.0F;
  hcp::task::Path2 trace_;
};

// Returns Ta actions of `step` for every batch element and remembers what it was given.
class FakePolicy : public hcp::policy::Policy {
 public:
  FakePolicy(int ta, float step, bool noisy = false) : ta_(ta), step_(step), noisy_(noisy) {}
  hcp::policy::PolicyOutput predict_action(const hcp::policy::ObsBatch& obs,
                                           at::Generator& generator) override {
    const torch::Tensor pos = obs.at("pos");
    calls.push_back(pos.clone());
    const std::int64_t B = pos.size(0);
    torch::Tensor a = torch::full({B, ta_, 1}, step_);
    if (noisy_) a = a + 0.5 * torch::rand({B, ta_, 1}, generator);
    hcp::policy::PolicyOutput out;
    out.action = a;
    out.action_pred = a;
    out.nfe = 3;
    return out;
  }
  std::vector<torch::Tensor> calls;  // obs["pos"] of each call, [B, To, 1]

 private:
  int ta_;
  float step_;
  bool noisy_;
};

// Mode = number of steps modulo 3 (a deterministic function of the observations).
class StepsLabeller : public hcp::task::ModeLabeller {
 public:
  int num_modes() const override { return 3; }
  hcp::task::ModeLabel label(const std::vector<Observation>& observations) const override {
    hcp::task::ModeLabel l;
    l.mode = static_cast<int>((observations.size() - 1) % 3);
    return l;
  }
};

}  // namespace

TEST_CASE("rollout runner: history, chunks and records of one episode", "[eval][rollout]") {
  FakePolicy policy(/*ta=*/4, /*step=*/1.0F);
  hcp::eval::RolloutTask task;
  task.make_env = [] { return std::make_unique<LineEnv>(7); };
  StepsLabeller labeller;
  task.labeller = &labeller;
  hcp::eval::RolloutSettings settings;
  settings.episodes = 1;
  settings.num_envs = 4;
  settings.seed = 5;
  const hcp::eval::RolloutResult result =
      hcp::eval::run_rollouts(task, policy, {/*To=*/2, /*Ta=*/3}, settings);

  REQUIRE(result.episodes.size() == 1);
  const hcp::eval::EpisodeRecord& e = result.episodes[0];
  CHECK(e.success);
  CHECK_FALSE(e.timed_out);
  CHECK(e.steps == 7);         // goal 7, one unit per step
  CHECK(e.policy_calls == 3);  // ceil(7 / Ta = 3): only Ta of the 4 actions run
  CHECK(e.nfe == 9);
  CHECK(e.actions.size() == 7);
  CHECK(e.observations.size() == 8);  // before each step and the final one
  CHECK(e.call_latency_ms.size() == 3);
  CHECK(e.trace.size() == 8);
  CHECK(e.mode.mode == 7 % 3);
  CHECK(e.reward == Approx(7.0));
  CHECK(e.seed == hcp::derive_seed(5, "episode.0"));
  CHECK(e.last_info.at("goal") == 7.0);
  REQUIRE(policy.calls.size() == 3);
  // Call 1: the first observation fills both history slots; call 2 sees the observations after
  // steps 2 and 3; call 3 those after steps 5 and 6.
  const std::vector<std::vector<float>> expected{{0, 0}, {2, 3}, {5, 6}};
  for (std::size_t c = 0; c < 3; ++c) {
    const torch::Tensor h = policy.calls[c];
    REQUIRE(h.sizes() == torch::IntArrayRef({1, 2, 1}));
    CHECK(h[0][0][0].item<float>() == expected[c][0]);
    CHECK(h[0][1][0].item<float>() == expected[c][1]);
  }
  CHECK(result.call_batch == std::vector<int>{1, 1, 1});
}

TEST_CASE("rollout runner: slots refill, every episode once, step limit, determinism",
          "[eval][rollout]") {
  hcp::eval::RolloutTask task;
  task.make_env = [] { return std::make_unique<LineEnv>(); };
  std::atomic<int> reported{0};
  task.on_episode = [&](int done, int total) {
    CHECK(total == 9);
    reported = done;
  };
  hcp::eval::RolloutSettings settings;
  settings.episodes = 9;
  settings.num_envs = 4;
  settings.threads = 3;
  settings.seed = 11;

  SECTION("all episodes, each with its own seed and length") {
    FakePolicy policy(2, 1.0F);
    const auto result = hcp::eval::run_rollouts(task, policy, {1, 2}, settings);
    REQUIRE(result.episodes.size() == 9);
    CHECK(reported == 9);
    int total_steps = 0;
    for (int i = 0; i < 9; ++i) {
      const auto& e = result.episodes[static_cast<std::size_t>(i)];
      CHECK(e.index == i);
      const std::uint64_t seed = hcp::derive_seed(11, "episode." + std::to_string(i));
      CHECK(e.seed == seed);
      CHECK(e.success);
      CHECK(e.steps == 3 + static_cast<int>(seed % 7));
      CHECK(e.policy_calls == (e.steps + 1) / 2);
      total_steps += e.steps;
    }
    // Every batched call served at most num_envs envs; the first one all four; together they
    // made every episode's decisions.
    CHECK(result.call_batch.front() == 4);
    int decisions = 0;
    for (const int b : result.call_batch) {
      CHECK(b >= 1);
      CHECK(b <= 4);
      decisions += b;
    }
    int calls = 0;
    for (const auto& e : result.episodes) calls += e.policy_calls;
    CHECK(decisions == calls);
    CHECK(result.call_latency_ms.size() == result.call_batch.size());
    CHECK(total_steps > 9 * 3);
  }

  SECTION("the step limit ends an episode as timed out") {
    FakePolicy policy(2, 0.1F);  // too slow to reach any goal within 5 steps
    settings.max_steps = 5;
    const auto result = hcp::eval::run_rollouts(task, policy, {2, 2}, settings);
    for (const auto& e : result.episodes) {
      CHECK(e.steps == 5);
      CHECK(e.timed_out);
      CHECK_FALSE(e.success);
    }
  }

  SECTION("the same seed gives the same actions; another seed does not") {
    auto actions_of = [&](std::uint64_t seed) {
      FakePolicy policy(3, 0.5F, /*noisy=*/true);
      settings.seed = seed;
      const auto result = hcp::eval::run_rollouts(task, policy, {2, 3}, settings);
      std::vector<float> all;
      for (const auto& e : result.episodes) {
        for (const auto& a : e.actions) all.push_back(a[0]);
      }
      return all;
    };
    const auto a = actions_of(3);
    CHECK(a == actions_of(3));
    CHECK(a != actions_of(4));
  }

  SECTION("a policy that returns the wrong batch is refused") {
    class Broken : public hcp::policy::Policy {
     public:
      hcp::policy::PolicyOutput predict_action(const hcp::policy::ObsBatch&,
                                               at::Generator&) override {
        hcp::policy::PolicyOutput out;
        out.action = torch::zeros({1, 2, 1});
        return out;
      }
    } broken;
    CHECK_THROWS_WITH(hcp::eval::run_rollouts(task, broken, {1, 2}, settings),
                      Catch::Contains("expected [B, Ta, Da]"));
  }
}

TEST_CASE("worker pool: runs every item once, rethrows the first error", "[eval][rollout]") {
  for (const int threads : {1, 2, 4}) {
    hcp::WorkerPool pool(threads);
    for (int round = 0; round < 20; ++round) {
      std::vector<int> hits(37, 0);
      pool.parallel_for(hits.size(), [&](std::size_t i) { hits[i] += 1; });
      CHECK(std::accumulate(hits.begin(), hits.end(), 0) == 37);
      CHECK(*std::min_element(hits.begin(), hits.end()) == 1);
    }
    std::atomic<int> ran{0};
    CHECK_THROWS_WITH(pool.parallel_for(10,
                                        [&](std::size_t i) {
                                          ++ran;
                                          if (i == 3) throw std::runtime_error("item 3 failed");
                                        }),
                      "item 3 failed");
    CHECK(ran == 10);
  }
}
